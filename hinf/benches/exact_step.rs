//! Criterion benchmark of the exact loop's continuous step response
//! (`exact_step` of fig5-exact, its default `[sim]`: 60 s at h = 1 ms, Π's
//! window 3001 samples) beside the RK4 simulation of the rational design
//! fig5-k50 at the same settings, so the two medians compare in one run;
//! and the stepper at the coarsest step it picks (h = T/200).

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use hinf::analysis::exact_step::{
    DistributedLoop, MIN_STEPS_PER_WINDOW, exact_step, simulate_distributed,
};
use hinf::analysis::simulate::{SimOptions, simulate};
use hinf::design::Design;
use hinf::synthesis::designed::exact_synthesis;
use hinf::synthesis::synthesize;

fn load(name: &str) -> Design {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../designs/{name}.toml"));
    Design::load(&path).expect("design file")
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("step");
    g.sample_size(10);
    let exact = load("fig5-exact");
    let e = exact_synthesis(&exact.problem).expect("exact design");
    g.bench_function("exact_step/fig5-exact", |b| {
        b.iter(|| exact_step(black_box(&e), &exact.sim).expect("exact_step"))
    });
    let spec = DistributedLoop::of_exact(&e).expect("loop");
    let o = SimOptions::from(&exact.sim);
    let coarse = e.controller.delay / MIN_STEPS_PER_WINDOW as f64;
    g.bench_function("exact_step_coarse/fig5-exact", |b| {
        b.iter(|| simulate_distributed(black_box(&spec), &o, coarse).expect("coarse"))
    });
    let poly = load("fig5-k50");
    let syn = synthesize(&poly.problem).expect("synthesis");
    g.bench_function("rk4_simulate/fig5-k50", |b| {
        b.iter(|| simulate(black_box(&syn), &poly.sim).expect("simulate"))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
