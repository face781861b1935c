//! Forward and inverse throughput on 1M points over a 1920×1080 image, single thread.
//!
//! `cargo bench --bench points` measures this crate; `python3 benches/compare_opencv.py`
//! runs it and OpenCV in the same session and prints the ratios.

use std::hint::black_box;

use brown_conrady::sampler::SplitMix64;
use brown_conrady::{Camera, Criteria, Distortion, ImageSize, Real};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};

/// Points per batch.
const POINTS: usize = 1_000_000;

/// The benchmark lenses on a 1920×1080, 90° H-FOV camera: `strong` barrel distortion
/// (corners displaced by about 200 px) and a `moderate` one (about 60 px), both with some
/// tangential distortion. `benches/compare_opencv.py` uses the same numbers.
const LENSES: [(&str, [f64; 5]); 2] = [
    ("strong", [-0.28, 0.09, -0.012, 0.0007, -0.0004]),
    ("moderate", [-0.08, 0.012, 0.0, 0.0003, -0.0002]),
];

fn camera<T: Real>(lens: [f64; 5]) -> Camera<T> {
    let size = ImageSize::new(1920, 1080).expect("size");
    let c = T::from_f64;
    let pinhole = Camera::from_hfov(c(90.0), size, c(959.5), c(539.5)).expect("camera");
    let [k1, k2, k3, p1, p2] = lens.map(c);
    pinhole
        .with_distortion(Distortion { k1, k2, k3, p1, p2 })
        .expect("camera")
}

/// Uniformly spread pixel positions over the image, seeded.
fn pixels<T: Real>() -> Vec<T::Vec2> {
    let mut rng = SplitMix64::new(1);
    (0..POINTS)
        .map(|_| {
            T::vec2(
                T::from_f64(rng.next_f64() * 1919.0),
                T::from_f64(rng.next_f64() * 1079.0),
            )
        })
        .collect()
}

fn forward<T: Real>(c: &mut Criterion, name: &str) {
    let cam = camera::<T>(LENSES[0].1);
    let input = pixels::<T>();
    let mut output = input.clone();
    let mut group = c.benchmark_group("forward");
    group.throughput(Throughput::Elements(POINTS as u64));
    group.bench_function(name, |b| {
        b.iter(|| {
            cam.distort_pixels(black_box(&input), black_box(&mut output))
                .expect("finite")
        })
    });
    group.finish();
}

fn inverse<T: Real>(c: &mut Criterion, name: &str) {
    let mut group = c.benchmark_group("inverse");
    group.throughput(Throughput::Elements(POINTS as u64));
    for (lens, coefficients) in LENSES {
        let cam = camera::<T>(coefficients);
        // Distorted images of ideal pixels: every target lies in the valid domain.
        let mut distorted = pixels::<T>();
        cam.distort_pixels_in_place(&mut distorted).expect("finite");
        let mut output = distorted.clone();
        let criteria = Criteria::default();
        group.bench_function(format!("{name}-{lens}"), |b| {
            b.iter(|| {
                let report =
                    cam.undistort_pixels(black_box(&distorted), black_box(&mut output), &criteria);
                assert_eq!(report.expect("sizes").status(), Ok(()));
            })
        });
    }
    group.finish();
}

fn all(c: &mut Criterion) {
    forward::<f64>(c, "f64");
    forward::<f32>(c, "f32");
    inverse::<f64>(c, "f64");
    inverse::<f32>(c, "f32");
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(std::time::Duration::from_secs(4));
    targets = all
}
criterion_main!(benches);
