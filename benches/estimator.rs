//! Latency of single-image calibration with the shipped model on a 1920×1080 RGB photo,
//! single thread: the whole `estimate_u8`, and its two halves (preprocessing; the network),
//! on a noise photo (edges everywhere, the worst case for the lens head's reading); and the
//! whole estimate on a real photograph (`tests/data/bridge.jpg`), with the lens head and
//! with the network alone.
//!
//! `cargo bench --features onnx --bench estimator`; `python3 benches/compare_estimator.py`
//! runs it beside onnxruntime (one thread) on the same model and input.

use std::hint::black_box;

use brown_conrady::estimator::{preprocess, Estimator, SHIPPED_MODEL};
use brown_conrady::ImageSize;
use criterion::{criterion_group, criterion_main, Criterion};

/// A deterministic 1920×1080 RGB test photo.
fn photo() -> Vec<u8> {
    (0..1920 * 1080 * 3)
        .map(|i| ((i * 7919) % 251) as u8)
        .collect()
}

fn estimator(c: &mut Criterion) {
    let estimator = Estimator::shipped().expect("the shipped model loads");
    let pixels = photo();
    let size = ImageSize::new(1920, 1080).expect("size");
    let info = estimator.info().clone();
    let input = preprocess(&pixels, size, 1920 * 3, 3, &info).expect("a valid layout");
    let mut group = c.benchmark_group("estimator");
    group.sample_size(30);
    group.bench_function("estimate_1920x1080", |b| {
        b.iter(|| {
            estimator
                .estimate_u8(black_box(&pixels), 1920, 1080, 1920 * 3, 3)
                .expect("estimate")
        })
    });
    group.bench_function("preprocess_1920x1080", |b| {
        b.iter(|| preprocess(black_box(&pixels), size, 1920 * 3, 3, &info))
    });
    group.bench_function("network", |b| {
        b.iter(|| {
            estimator
                .run_network(black_box(&input), [1.0, 1.0])
                .expect("run")
        })
    });
    let bridge = brown_conrady::open_image("tests/data/bridge.jpg")
        .expect("the bridge photograph")
        .to_rgb8();
    let (bw, bh) = bridge.dimensions();
    let network_only = Estimator::from_bytes(SHIPPED_MODEL).expect("the shipped network loads");
    for (name, chosen) in [
        ("estimate_photo_1920x1080", &estimator),
        ("estimate_photo_1920x1080_network_only", &network_only),
    ] {
        group.bench_function(name, |b| {
            b.iter(|| {
                chosen
                    .estimate_u8(black_box(bridge.as_raw()), bw, bh, bw as usize * 3, 3)
                    .expect("estimate")
            })
        });
    }
    group.finish();
}

criterion_group!(benches, estimator);
criterion_main!(benches);
