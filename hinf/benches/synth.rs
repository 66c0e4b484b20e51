//! Criterion benchmark of `synthesize` on the paper's designs (i) k = 50 and
//! (ii) k = 10 (goal: under 50 µs each, certificates included), and of the
//! true cost `analyze` adds (its supremum on the real plant; the Nyquist
//! test `analyze` runs anyway is left out), the Smith design included.

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use hinf::analysis::true_cost::supremum;
use hinf::design::Design;
use hinf::synthesis::synthesize;

fn load(name: &str) -> Design {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../designs/{name}.toml"));
    Design::load(&path).expect("design file")
}

fn bench(c: &mut Criterion) {
    for name in ["fig5-k50", "fig6-k10"] {
        let design = load(name);
        c.bench_function(&format!("synthesize/{name}"), |b| {
            b.iter(|| synthesize(black_box(&design.problem)).expect("synthesis"))
        });
    }
    for name in ["fig5-k50", "fig6-k10", "smith-k0.5"] {
        let syn = synthesize(&load(name).problem).expect("synthesis");
        c.bench_function(&format!("true_cost/{name}"), |b| {
            b.iter(|| supremum(black_box(&syn)).expect("true cost"))
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
