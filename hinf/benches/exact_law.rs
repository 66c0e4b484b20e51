//! One step of the deployed exact dead-time law (fig5-k50's weights, `deploy::exact_law`)
//! beside one step of the deployed Smith predictor (smith-robust), in f32, f64 and Q31, on
//! controller-core's runtime types sized to each set (no padding sections).
//!
//! `cargo bench -p hinf --bench exact_law`: criterion's medians per sample (throughput in
//! elements, `target/criterion/exact_vs_smith/…`), then the two laws timed alternately in one
//! process (41 rounds, the order flipping each round, so the shared machine's load hits both
//! alike) with the medians per sample and the median ratio exact/Smith.

use std::hint::black_box;
use std::path::Path;
use std::time::{Duration, Instant};

use controller_core::controller::{Options, SmithPredictor, SmithState};
use controller_core::finite_memory::{ExactLaw, ExactState};
use controller_core::kernel::{F32, F64, Q31};
use controller_core::{CoefficientSet, NumberFormat};
use criterion::{Criterion, Throughput, criterion_group};
use hinf::deploy::exact_law;
use hinf::design::Design;
use hinf::exact::structure::exact_controller;

/// Samples per timed block.
const BLOCK: usize = 1024;
/// The exact law of fig5-k50 at ts = 0.05 s: M of order 7 and R of order 8 (4 sections
/// each), 61 FIR taps, N = 60: a delay line of 64.
const NF: usize = 4;
const NR: usize = 4;
const XD: usize = 64;
/// smith-robust: 2 controller sections, 1 model section, 70 samples of model delay.
const NC: usize = 2;
const NM: usize = 1;
const SD: usize = 128;
/// Rounds of the alternating comparison (odd: the median is a sample).
const ROUNDS: usize = 41;
/// Blocks timed per law and round.
const BLOCKS: usize = 100;

fn load(name: &str) -> Design {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../designs/{name}.toml"));
    Design::load(&path).expect("design file")
}

fn sets() -> (CoefficientSet, CoefficientSet) {
    let d = load("fig5-k50");
    let k = exact_controller(&d.problem).expect("exact controller").1;
    let exact = exact_law::generate(&d, &k).expect("exact law").set;
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../designs/smith-robust.toml");
    let smith = hinf::deploy::generate(&path).expect("smith set").set;
    (exact, smith)
}

fn with(set: &CoefficientSet, format: NumberFormat) -> CoefficientSet {
    let mut s = set.clone();
    s.format = format;
    s
}

/// (r, y): a slow square wave and a noisy measurement near it.
fn inputs() -> Vec<(f64, f64)> {
    let mut seed = 0x1234_5678_9ABC_DEF0u64;
    (0..BLOCK)
        .map(|k| {
            seed = seed
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            let noise = (seed >> 40) as f64 / (1u64 << 24) as f64 - 0.5;
            let r = if (k / 256) % 2 == 0 { 1.0 } else { -1.0 };
            (r, 0.9 * r + 0.1 * noise)
        })
        .collect()
}

/// One block of a law: a closure stepping it over the inputs.
type Block<'a> = Box<dyn FnMut() -> f64 + 'a>;

macro_rules! blocks {
    ($k:ty, $t:ty, $exact:expr, $smith:expr, $xs:expr) => {{
        let e = ExactLaw::<$k, NF, NR>::new($exact).expect("exact law fits");
        let mut es = ExactState::<$k, NF, NR, XD>::new(&e).expect("exact state");
        let s = SmithPredictor::<$k, NC, NM>::new($smith, Options::default()).expect("smith fits");
        let mut ss = SmithState::<$k, NC, NM, 0, SD>::new(&s).expect("smith state");
        let xs: Vec<($t, $t)> = $xs.iter().map(|&(r, y)| (r as $t, y as $t)).collect();
        let xs2 = xs.clone();
        let exact: Block = Box::new(move || {
            xs.iter().fold(0.0, |a, &(r, y)| {
                a + f64::from(e.step(&mut es, black_box(r), black_box(y)))
            })
        });
        let smith: Block = Box::new(move || {
            xs2.iter().fold(0.0, |a, &(r, y)| {
                a + f64::from(s.step(&mut ss, black_box(r), black_box(y)))
            })
        });
        (exact, smith)
    }};
}

fn all_blocks<'a>() -> Vec<(&'static str, Block<'a>, Block<'a>)> {
    let (exact, smith) = sets();
    let xs = inputs();
    let (e32, s32) = blocks!(
        F32,
        f32,
        &with(&exact, NumberFormat::F32),
        &with(&smith, NumberFormat::F32),
        xs
    );
    let (e64, s64) = blocks!(
        F64,
        f64,
        &with(&exact, NumberFormat::F64),
        &with(&smith, NumberFormat::F64),
        xs
    );
    let (eq, sq) = blocks!(
        Q31,
        f32,
        &with(&exact, NumberFormat::Q31),
        &with(&smith, NumberFormat::Q31),
        xs
    );
    vec![("f32", e32, s32), ("f64", e64, s64), ("q31", eq, sq)]
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("exact_vs_smith");
    g.throughput(Throughput::Elements(BLOCK as u64));
    for (name, mut e, mut s) in all_blocks() {
        g.bench_function(format!("exact_{name}"), |b| b.iter(&mut e));
        g.bench_function(format!("smith_{name}"), |b| b.iter(&mut s));
    }
    g.finish();
}

fn config() -> Criterion {
    Criterion::default()
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
        .sample_size(30)
}

/// Nanoseconds per sample of `BLOCKS` blocks of `f`.
fn time(f: &mut Block) -> f64 {
    let start = Instant::now();
    let mut keep = 0.0;
    for _ in 0..BLOCKS {
        keep += f();
    }
    black_box(keep);
    start.elapsed().as_nanos() as f64 / (BLOCKS * BLOCK) as f64
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn ratios() {
    println!("alternating medians, ns per sample (exact, Smith), {ROUNDS} rounds:");
    for (name, mut e, mut s) in all_blocks() {
        let (mut a, mut b, mut r) = (Vec::new(), Vec::new(), Vec::new());
        for round in 0..ROUNDS {
            let (ta, tb) = if round % 2 == 0 {
                let ta = time(&mut e);
                (ta, time(&mut s))
            } else {
                let tb = time(&mut s);
                (time(&mut e), tb)
            };
            a.push(ta);
            b.push(tb);
            r.push(ta / tb);
        }
        println!(
            "{name}: exact {:7.2} ns  smith {:7.2} ns  ratio {:.2}",
            median(a),
            median(b),
            median(r)
        );
    }
}

criterion_group! { name = benches; config = config(); targets = bench }

/// criterion's group, then (unless a filter excludes it) the alternating ratio table.
fn main() {
    let filter: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with('-'))
        .collect();
    if filter.iter().all(|f| f != "ratio") {
        benches();
        Criterion::default().configure_from_args().final_summary();
    }
    if filter.is_empty() || filter.iter().any(|f| f == "ratio") {
        ratios();
    }
}
