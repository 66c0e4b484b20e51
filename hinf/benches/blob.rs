//! Criterion benchmark of the coefficient-blob codec on the paper's Smith
//! design: decode with full validation (what a running controller does before
//! a swap), and encode.

use std::hint::black_box;

use controller_core::CoefficientSet;
use criterion::{Criterion, criterion_group, criterion_main};

/// Room for the largest blob the codec writes.
const BLOB_BUF_BYTES: usize = controller_core::blob::MAX_BLOB_LEN;

fn bench(c: &mut Criterion) {
    let design = hinf::design::builtin::design("smith-robust")
        .expect("built in")
        .expect("valid");
    let generated = hinf::deploy::generate_design(&design).expect("codegen");
    let blob = generated.blob.clone();
    c.bench_function("blob/decode_validate/smith-robust", |b| {
        b.iter(|| CoefficientSet::from_blob(black_box(&blob)).expect("valid blob"))
    });
    let set = generated.set.clone();
    let mut buf = vec![0u8; BLOB_BUF_BYTES];
    c.bench_function("blob/encode/smith-robust", |b| {
        b.iter(|| {
            black_box(&set)
                .to_blob(&mut buf)
                .map(|s| s.len())
                .expect("fits")
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
