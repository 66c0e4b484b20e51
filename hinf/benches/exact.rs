//! Criterion benchmark of the exact dead-time theory on the paper's weights
//! (fig5-k50, fig6-k10): `gamma_exact` beside the polynomial synthesis of
//! the same designs (so the two medians can be compared in one run), the
//! optimal controller in its structure (`exact_controller`: γ and the
//! structure), and the exact Nyquist test of its loop (`loop_count`).

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use hinf::design::Design;
use hinf::exact::nyquist::loop_count;
use hinf::exact::{gamma_exact, structure::exact_controller};
use hinf::model::rational::Rational;
use hinf::synthesis::synthesize;

fn load(name: &str) -> Design {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../designs/{name}.toml"));
    Design::load(&path).expect("design file")
}

fn bench(c: &mut Criterion) {
    for name in ["fig5-k50", "fig6-k10"] {
        let design = load(name);
        let problem = &design.problem;
        c.bench_function(&format!("gamma_exact/{name}"), |b| {
            b.iter(|| gamma_exact(black_box(problem)).expect("gamma_exact"))
        });
        c.bench_function(&format!("synthesize/{name}"), |b| {
            b.iter(|| synthesize(black_box(problem)).expect("synthesis"))
        });
        c.bench_function(&format!("exact_controller/{name}"), |b| {
            b.iter(|| exact_controller(black_box(problem)).expect("exact_controller"))
        });
        let (_, k) = exact_controller(problem).expect("exact_controller");
        let g0 = Rational::new(problem.plant.num.clone(), problem.plant.den.clone());
        c.bench_function(&format!("loop_count/{name}"), |b| {
            b.iter(|| {
                loop_count(black_box(&k), black_box(&g0), problem.plant.delay).expect("loop_count")
            })
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
