//! Criterion benchmark of `gamma_exact` on the paper's weights (fig5-k50,
//! fig6-k10) beside the polynomial synthesis of the same designs, so that
//! the two medians can be compared in one run.

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use hinf::design::Design;
use hinf::exact::gamma_exact;
use hinf::synthesis::synthesize;

fn load(name: &str) -> Design {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../designs/{name}.toml"));
    Design::load(&path).expect("design file")
}

fn bench(c: &mut Criterion) {
    for name in ["fig5-k50", "fig6-k10"] {
        let design = load(name);
        c.bench_function(&format!("gamma_exact/{name}"), |b| {
            b.iter(|| gamma_exact(black_box(&design.problem)).expect("gamma_exact"))
        });
        c.bench_function(&format!("synthesize/{name}"), |b| {
            b.iter(|| synthesize(black_box(&design.problem)).expect("synthesis"))
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
