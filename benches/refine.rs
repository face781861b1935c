//! Plumb-line refinement of a 1920×1080 photo, single thread: a street rendered through a
//! known lens, refined from the shipped network's estimate. `benches/compare_refine.py`
//! runs it, times the edge stage alone (the ignored test `edge_stage_timing`) and OpenCV's
//! blur + Canny on the same image.
//!
//! `cargo bench --features onnx --bench refine`

use std::hint::black_box;

use brown_conrady::estimator::Estimator;
use brown_conrady::refine::{refine_u8, RefineOptions};
use brown_conrady::synth::DatasetConfig;
use brown_conrady::ImageSize;
use criterion::{criterion_group, criterion_main, Criterion};

/// The rendered street, written for the comparison script.
const PHOTO_PATH: &str = "target/refine-bench-1920x1080.png";

fn refine(c: &mut Criterion) {
    let size = ImageSize::new(1920, 1080).expect("size");
    let sample = DatasetConfig::new(size, 11)
        .sample(4, &[])
        .expect("a rendered street");
    let _ = sample.image.save(PHOTO_PATH);
    let pixels = sample.image.as_raw().clone();
    let estimator = Estimator::shipped().expect("the shipped model loads");
    let network = estimator
        .estimate_u8(&pixels, 1920, 1080, 1920 * 3, 3)
        .expect("estimate");
    let options = RefineOptions::default();
    let mut group = c.benchmark_group("refine");
    group.sample_size(10);
    group.bench_function("refine_1920x1080", |b| {
        b.iter(|| {
            refine_u8(
                &network.camera,
                black_box(&pixels),
                1920,
                1080,
                1920 * 3,
                3,
                &options,
            )
            .expect("refine")
        })
    });
    group.finish();
}

criterion_group!(benches, refine);
criterion_main!(benches);
