//! Limits and bounds.
#[test]
fn tmp_print() {
    for name in [
        "fig5-k50",
        "fig6-k10",
        "fig5-k100",
        "fig6-k5",
        "fig6-k20",
        "fig5-k70",
    ] {
        let g = hinf::exact::gamma_exact(&crate::common::load(name).problem).unwrap();
        println!("{name}: {:.12} {:?}", g.value, g);
    }
}
