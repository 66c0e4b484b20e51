//! One `step` of the Smith design and of the plain controller in f32, f64 and Q31, the section
//! kernels alone, the state-space form, and idsp's biquad cascade as the baseline.
//!
//! `cargo bench -p controller-core --bench step`. Each benchmark runs a block of
//! `BLOCK` samples; criterion reports the time per sample (throughput in elements). The
//! medians are in `target/criterion/<group>/<name>/new/estimates.json`.
//!
//! The design: the fixture law of tests/common (Tustin of 0.157 (s+1)(s+2)/(s(s²+3.15s+2.46))
//! at ts = 0.05 s: a biquad and the integrator) with a third controller section (Tustin of
//! 1/(s/20 + 1)², a roll-off), the ZOH model of 2/((s+1)(s+2)) (one section) and a 60-sample
//! delay: 3 controller sections + 1 model section + the tracking lag + the delay line.

use std::hint::black_box;
use std::time::Duration;

use controller_core::coefficients::*;
use controller_core::controller::{
    Controller, ControllerState, Options, SmithPredictor, SmithState,
};
use controller_core::float::{Biquad, Df1, Df2t};
use controller_core::kernel::{F32, F64, Q31};
use controller_core::q31::{self, Q31Section, Q31State};
use controller_core::state_space::StateSpace;
use criterion::{Criterion, Throughput, criterion_group};
use dsp_fixedpoint::Q32;
use dsp_process::SplitProcess;
use idsp::iir::{Biquad as IdspBiquad, Cascade as IdspCascade, DirectForm, DirectForm1Dither};

const TS: f64 = 0.05;
const BLOCK: usize = 1024;
/// Sections in the Smith step's cascades (3 controller + 1 model): the idsp baseline runs as many.
const SECTIONS: usize = 4;
const FRAC: u8 = 29;

fn tustin(n: [f64; 3], d: [f64; 3]) -> Section {
    let k = 2.0 / TS;
    let p = |c: [f64; 3]| {
        [
            c[0] * k * k + c[1] * k + c[2],
            -2.0 * c[0] * k * k + 2.0 * c[2],
            c[0] * k * k - c[1] * k + c[2],
        ]
    };
    let (nb, da) = (p(n), p(d));
    Section::new(
        nb[0] / da[0],
        nb[1] / da[0],
        nb[2] / da[0],
        da[1] / da[0],
        da[2] / da[0],
    )
}

fn zoh_model() -> Section {
    let (e1, e2) = ((-TS).exp(), (-2.0 * TS).exp());
    Section::new(
        0.0,
        2.0 * (1.0 - e1) - (1.0 - e2),
        (1.0 - e2) * e1 - 2.0 * (1.0 - e1) * e2,
        -(e1 + e2),
        e1 * e2,
    )
}

fn q(x: f64) -> i32 {
    (x * f64::from(1u32 << FRAC)).round() as i32
}

fn qs(s: &Section, g: f64) -> SectionQ31 {
    let a1 = q(s.a1);
    let a2 = if s.is_integrator() {
        -((1 << FRAC) + a1)
    } else {
        q(s.a2)
    };
    SectionQ31 {
        b0: q(g * s.b0),
        b1: q(g * s.b1),
        b2: q(g * s.b2),
        a1,
        a2,
    }
}

fn design() -> CoefficientSet {
    let controller = [
        tustin([0.0, 0.0, 1.0], [1.0 / 400.0, 2.0 / 20.0, 1.0]),
        tustin([1.0, 3.0, 2.0], [1.0, 3.15, 2.46]),
        Section::new(TS / 2.0, TS / 2.0, 0.0, -1.0, 0.0),
    ];
    let gain = 0.157;
    let model = zoh_model();
    CoefficientSet {
        exact: None,
        version: FORMAT_VERSION,
        design_hash: 0,
        plant_identity: 0,
        ts: TS,
        format: NumberFormat::Q31,
        controller: Cascade::from_array(gain, controller),
        smith: Some(SmithModel {
            model: Cascade::from_array(1.0, [model]),
            delay_samples: 60,
            delayed_model: None,
        }),
        u_min: -10.0,
        u_max: 10.0,
        q31: Some(Q31Tables {
            exact: None,
            coeff_frac_bits: FRAC,
            input_full_scale: 16.0,
            output_full_scale: 16.0,
            controller: heapless::Vec::from_array([
                qs(&controller[0], 1.0),
                qs(&controller[1], 1.0),
                qs(&controller[2], gain),
            ]),
            model: heapless::Vec::from_array([qs(&model, 1.0)]),
            delayed_model: None,
        }),
    }
}

/// A test signal pair (r, y): a slow square wave and a noisy measurement near it.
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

fn smith(c: &mut Criterion) {
    let set = design();
    let xs = inputs();
    let xs32: Vec<(f32, f32)> = xs.iter().map(|&(r, y)| (r as f32, y as f32)).collect();
    let scale = 2_147_483_648.0 / 16.0;
    let xsq: Vec<(i32, i32)> = xs
        .iter()
        .map(|&(r, y)| ((r * scale) as i32, (y * scale) as i32))
        .collect();
    let o = Options::default();
    let mut g = c.benchmark_group("smith_step");
    g.throughput(Throughput::Elements(BLOCK as u64));

    let c32 = SmithPredictor::<F32, 3, 1>::new(&set, o).unwrap();
    let mut s32 = SmithState::<F32, 3, 1, 0, 64>::new(&c32).unwrap();
    g.bench_function("f32", |b| {
        b.iter(|| {
            xs32.iter().fold(0.0, |a, &(r, y)| {
                a + c32.step(&mut s32, black_box(r), black_box(y))
            })
        })
    });
    let c64 = SmithPredictor::<F64, 3, 1>::new(&set, o).unwrap();
    let mut s64 = SmithState::<F64, 3, 1, 0, 64>::new(&c64).unwrap();
    g.bench_function("f64", |b| {
        b.iter(|| {
            xs.iter().fold(0.0, |a, &(r, y)| {
                a + c64.step(&mut s64, black_box(r), black_box(y))
            })
        })
    });
    let cq = SmithPredictor::<Q31, 3, 1>::new(&set, o).unwrap();
    let mut sq = SmithState::<Q31, 3, 1, 0, 64>::new(&cq).unwrap();
    g.bench_function("q31_signal", |b| {
        b.iter(|| {
            xsq.iter().fold(0i32, |a, &(r, y)| {
                a ^ cq.step_signal(&mut sq, black_box(r), black_box(y))
            })
        })
    });
    g.bench_function("q31_physical", |b| {
        b.iter(|| {
            xs32.iter().fold(0.0, |a, &(r, y)| {
                a + cq.step(&mut sq, black_box(r), black_box(y))
            })
        })
    });
    // The baseline in the same group: idsp's Q32 DF1 with error feedback over the Smith step's
    // four sections (3 controller + 1 model), on the same r − y stream. Open loop, each sample
    // independent of the last output, so the CPU overlaps consecutive samples; the Smith step
    // cannot (u[k] feeds ŷ[k+1] feeds e[k+1]).
    let smith_secs = smith_sections(&set);
    let idspq = idsp_q32(&smith_secs);
    let mut iqst: [DirectForm1Dither; SECTIONS] = Default::default();
    let xsd: Vec<i32> = xsq.iter().map(|&(r, y)| r.saturating_sub(y)).collect();
    g.bench_function("idsp_q32_df1_ef_4_sections", |b| {
        b.iter(|| {
            xsd.iter().fold(0i32, |a, &x| {
                a ^ idspq
                    .iter()
                    .zip(iqst.iter_mut())
                    .fold(black_box(x), |x, (c, s)| c.process(s, x))
            })
        })
    });
    // The same four idsp sections closed into a loop as the Smith step is (the cascade's
    // input is r − y minus its own last output): latency-bound like the Smith step.
    let mut iqst: [DirectForm1Dither; SECTIONS] = Default::default();
    let mut last = 0i32;
    g.bench_function("idsp_q32_df1_ef_4_sections_loop", |b| {
        b.iter(|| {
            xsd.iter().fold(0i32, |a, &x| {
                let e = black_box(x).wrapping_sub(last >> 4);
                last = idspq
                    .iter()
                    .zip(iqst.iter_mut())
                    .fold(e, |x, (c, s)| c.process(s, x));
                a ^ last
            })
        })
    });
    g.finish();

    let mut g = c.benchmark_group("plain_step");
    g.throughput(Throughput::Elements(BLOCK as u64));
    let p32 = Controller::<F32, 3>::new(&set, o).unwrap();
    let mut ps32 = ControllerState::new(&p32);
    g.bench_function("f32", |b| {
        b.iter(|| {
            xs32.iter().fold(0.0, |a, &(r, y)| {
                a + p32.step(&mut ps32, black_box(r), black_box(y))
            })
        })
    });
    let p64 = Controller::<F64, 3>::new(&set, o).unwrap();
    let mut ps64 = ControllerState::new(&p64);
    g.bench_function("f64", |b| {
        b.iter(|| {
            xs.iter().fold(0.0, |a, &(r, y)| {
                a + p64.step(&mut ps64, black_box(r), black_box(y))
            })
        })
    });
    let pq = Controller::<Q31, 3>::new(&set, o).unwrap();
    let mut psq = ControllerState::new(&pq);
    g.bench_function("q31_signal", |b| {
        b.iter(|| {
            xsq.iter().fold(0i32, |a, &(r, y)| {
                a ^ pq.step_signal(&mut psq, black_box(r), black_box(y))
            })
        })
    });
    g.finish();
}

/// The four sections of the Smith step as a plain cascade, ours and idsp's.
fn cascades(c: &mut Criterion) {
    let set = design();
    let mut secs: Vec<Section> = set.controller.sections.to_vec();
    secs.push(Section::new(0.5, 0.3, 0.1, -1.2, 0.5));
    let xs: Vec<f32> = inputs().iter().map(|&(r, y)| (r - y) as f32).collect();
    let xsq: Vec<i32> = xs.iter().map(|&x| (f64::from(x) * 2e9) as i32).collect();
    let mut g = c.benchmark_group("cascade_4_sections");
    g.throughput(Throughput::Elements(BLOCK as u64));

    let ours: [Biquad<f32>; SECTIONS] =
        core::array::from_fn(|i| Biquad::from_section(&secs[i], 1.0));
    let mut st = [Df1::<f32>::default(); SECTIONS];
    g.bench_function("ours_f32_df1", |b| {
        b.iter(|| {
            xs.iter().fold(0.0, |a, &x| {
                a + ours
                    .iter()
                    .zip(st.iter_mut())
                    .fold(black_box(x), |x, (c, s)| c.update(s, x))
            })
        })
    });
    let mut st2 = [Df2t::<f32>::default(); SECTIONS];
    g.bench_function("ours_f32_df2t", |b| {
        b.iter(|| {
            xs.iter().fold(0.0, |a, &x| {
                a + ours
                    .iter()
                    .zip(st2.iter_mut())
                    .fold(black_box(x), |x, (c, s)| c.update_df2t(s, x))
            })
        })
    });
    let ours64: [Biquad<f64>; SECTIONS] =
        core::array::from_fn(|i| Biquad::from_section(&secs[i], 1.0));
    let mut st64 = [Df1::<f64>::default(); SECTIONS];
    g.bench_function("ours_f64_df1", |b| {
        b.iter(|| {
            xs.iter().fold(0.0, |a, &x| {
                a + ours64
                    .iter()
                    .zip(st64.iter_mut())
                    .fold(black_box(f64::from(x)), |x, (c, s)| c.update(s, x))
            })
        })
    });
    let oursq: [Q31Section; SECTIONS] =
        core::array::from_fn(|i| Q31Section::new(&qs(&secs[i], 1.0), u32::from(FRAC)));
    let mut stq = [Q31State::default(); SECTIONS];
    // The cascade as the controller runs it: shift fixed at compile time, shared histories.
    g.bench_function("ours_q31_df1_ef_sat_fixed", |b| {
        b.iter(|| {
            xsq.iter().fold(0i32, |a, &x| {
                a ^ q31::cascade_fixed::<SECTIONS, { FRAC as u32 }>(&oursq, &mut stq, black_box(x))
            })
        })
    });
    let mut stq = [Q31State::default(); SECTIONS];
    // Section by section with the run-time shift.
    g.bench_function("ours_q31_df1_ef_sat", |b| {
        b.iter(|| {
            xs.iter().zip(&xsq).fold(0i32, |a, (_, &x)| {
                a ^ oursq
                    .iter()
                    .zip(stq.iter_mut())
                    .fold(black_box(x), |x, (c, s)| c.update(s, x))
            })
        })
    });

    let idsp32 = IdspCascade(core::array::from_fn::<_, SECTIONS, _>(|i| {
        let s = secs[i];
        IdspBiquad::<f32>::from([s.b0, s.b1, s.b2, -s.a1, -s.a2])
    }));
    let mut ist = DirectForm::<f32, SECTIONS>::default();
    g.bench_function("idsp_f32_df1", |b| {
        b.iter(|| {
            xs.iter()
                .fold(0.0, |a, &x| a + idsp32.process(&mut ist, black_box(x)))
        })
    });
    let idspq = idsp_q32(&secs);
    let mut iqst: [DirectForm1Dither; SECTIONS] = Default::default();
    g.bench_function("idsp_q32_df1_ef", |b| {
        b.iter(|| {
            xsq.iter().fold(0i32, |a, &x| {
                a ^ idspq
                    .iter()
                    .zip(iqst.iter_mut())
                    .fold(black_box(x), |x, (c, s)| c.process(s, x))
            })
        })
    });

    let cas = Cascade {
        gain: 1.0,
        sections: secs.iter().copied().collect(),
    };
    let mut ss = StateSpace::<f32, { 2 * SECTIONS }>::from_cascade(&cas).unwrap();
    g.bench_function("ours_f32_state_space", |b| {
        b.iter(|| xs.iter().fold(0.0, |a, &x| a + ss.step(black_box(x))))
    });
    g.finish();
}

/// The Smith step's four sections (3 controller + 1 model), as the idsp baselines run them.
fn smith_sections(set: &CoefficientSet) -> Vec<Section> {
    set.controller
        .sections
        .iter()
        .chain(&set.smith.as_ref().unwrap().model.sections)
        .copied()
        .collect()
}

/// idsp's Q32 sections (Q2.29 coefficients) for the first `SECTIONS` of `secs`.
fn idsp_q32(secs: &[Section]) -> [IdspBiquad<Q32<29>>; SECTIONS] {
    core::array::from_fn(|i| {
        let s = secs[i];
        IdspBiquad::<Q32<29>>::from([s.b0, s.b1, s.b2, -s.a1, -s.a2])
    })
}

fn config() -> Criterion {
    Criterion::default()
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
        .sample_size(50)
}

/// Rounds of the alternating comparison (odd: the median is a sample).
const RATIO_ROUNDS: usize = 41;
/// Blocks of `BLOCK` samples timed per kernel and round (about 1–2 ms each).
const RATIO_BLOCKS: usize = 150;

/// One kernel of the alternating comparison: runs a block, returns something to keep.
type Block<'a> = Box<dyn FnMut() -> i64 + 'a>;

/// Nanoseconds per sample of `RATIO_BLOCKS` blocks of `f`.
fn time_blocks(f: &mut Block) -> f64 {
    let start = std::time::Instant::now();
    let mut keep = 0i64;
    for _ in 0..RATIO_BLOCKS {
        keep = keep.wrapping_add(f());
    }
    black_box(keep);
    start.elapsed().as_nanos() as f64 / (RATIO_BLOCKS * BLOCK) as f64
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Times `ours` and `baseline` alternately (the order flipping every round), so that the
/// shared machine's load drifts affect both alike, and prints the medians per sample and the
/// median of the per-round ratios.
fn compare(name: &str, sections: usize, mut ours: Block, mut baseline: Block) {
    let (mut a, mut b, mut r) = (Vec::new(), Vec::new(), Vec::new());
    for round in 0..RATIO_ROUNDS {
        let (ta, tb) = if round % 2 == 0 {
            let ta = time_blocks(&mut ours);
            (ta, time_blocks(&mut baseline))
        } else {
            let tb = time_blocks(&mut baseline);
            (time_blocks(&mut ours), tb)
        };
        a.push(ta);
        b.push(tb);
        r.push(ta / tb);
    }
    let (ma, mb) = (median(a), median(b));
    println!(
        "{name:<52} {ma:7.2} ns {mb:7.2} ns  ratio {:.2} (per section {:.2} vs {:.2} ns)",
        median(r),
        ma / sections as f64,
        mb / sections as f64
    );
}

/// The ratios the goal is stated in (at most 1.3× idsp per section), measured
/// alternately in one process: `cargo bench -p controller-core --bench step -- ratio`.
fn ratios() {
    let set = design();
    let scale = 2_147_483_648.0 / 16.0;
    let xsq: Vec<(i32, i32)> = inputs()
        .iter()
        .map(|&(r, y)| ((r * scale) as i32, (y * scale) as i32))
        .collect();
    let xsd: Vec<i32> = xsq.iter().map(|&(r, y)| r.saturating_sub(y)).collect();
    let xs32: Vec<(f32, f32)> = inputs()
        .iter()
        .map(|&(r, y)| (r as f32, y as f32))
        .collect();
    let xsd32: Vec<f32> = xs32.iter().map(|&(r, y)| r - y).collect();
    let o = Options::default();
    let smith_secs = smith_sections(&set);
    let idspq = idsp_q32(&smith_secs);
    let idsp_block = |st: &mut [DirectForm1Dither; SECTIONS]| {
        xsd.iter().fold(0i32, |a, &x| {
            a ^ idspq
                .iter()
                .zip(st.iter_mut())
                .fold(black_box(x), |x, (c, s)| c.process(s, x))
        })
    };
    println!("alternating medians, ns per sample (ours, idsp), {RATIO_ROUNDS} rounds:");

    let cq = SmithPredictor::<Q31, 3, 1>::new(&set, o).unwrap();
    let mut sq = SmithState::<Q31, 3, 1, 0, 64>::new(&cq).unwrap();
    let mut ist: [DirectForm1Dither; SECTIONS] = Default::default();
    compare(
        "Q31 Smith step vs idsp Q32 EF, 4 sections, open loop",
        SECTIONS,
        Box::new(|| {
            i64::from(xsq.iter().fold(0i32, |a, &(r, y)| {
                a ^ cq.step_signal(&mut sq, black_box(r), black_box(y))
            }))
        }),
        Box::new(|| i64::from(idsp_block(&mut ist))),
    );

    let mut sq = SmithState::<Q31, 3, 1, 0, 64>::new(&cq).unwrap();
    let mut ist: [DirectForm1Dither; SECTIONS] = Default::default();
    let mut last = 0i32;
    compare(
        "Q31 Smith step vs the same idsp sections in a loop",
        SECTIONS,
        Box::new(|| {
            i64::from(xsq.iter().fold(0i32, |a, &(r, y)| {
                a ^ cq.step_signal(&mut sq, black_box(r), black_box(y))
            }))
        }),
        Box::new(|| {
            i64::from(xsd.iter().fold(0i32, |a, &x| {
                let e = black_box(x).wrapping_sub(last >> 4);
                last = idspq
                    .iter()
                    .zip(ist.iter_mut())
                    .fold(e, |x, (c, s)| c.process(s, x));
                a ^ last
            }))
        }),
    );

    let oursq: [Q31Section; SECTIONS] =
        core::array::from_fn(|i| Q31Section::new(&qs(&smith_secs[i], 1.0), u32::from(FRAC)));
    let mut stq = [Q31State::default(); SECTIONS];
    let mut ist: [DirectForm1Dither; SECTIONS] = Default::default();
    compare(
        "bare Q31 cascade (EF, saturating) vs idsp Q32 EF",
        SECTIONS,
        Box::new(|| {
            i64::from(xsd.iter().fold(0i32, |a, &x| {
                a ^ q31::cascade_fixed::<SECTIONS, { FRAC as u32 }>(&oursq, &mut stq, black_box(x))
            }))
        }),
        Box::new(|| i64::from(idsp_block(&mut ist))),
    );

    let c32 = SmithPredictor::<F32, 3, 1>::new(&set, o).unwrap();
    let mut s32 = SmithState::<F32, 3, 1, 0, 64>::new(&c32).unwrap();
    let idsp32 = IdspCascade(core::array::from_fn::<_, SECTIONS, _>(|i| {
        let s = smith_secs[i];
        IdspBiquad::<f32>::from([s.b0, s.b1, s.b2, -s.a1, -s.a2])
    }));
    let mut ist32 = DirectForm::<f32, SECTIONS>::default();
    compare(
        "f32 Smith step vs idsp f32 DF1, 4 sections, open loop",
        SECTIONS,
        Box::new(|| {
            xs32.iter().fold(0.0f32, |a, &(r, y)| {
                a + c32.step(&mut s32, black_box(r), black_box(y))
            }) as i64
        }),
        Box::new(|| {
            xsd32
                .iter()
                .fold(0.0f32, |a, &x| a + idsp32.process(&mut ist32, black_box(x)))
                as i64
        }),
    );
}

criterion_group! { name = benches; config = config(); targets = smith, cascades }

/// criterion's groups, then (unless a filter excludes it) the alternating ratio table.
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
