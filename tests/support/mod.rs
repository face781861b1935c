//! Shared helpers of the integration tests.
#![allow(dead_code)]

use brown_conrady::{Camera, Distortion, Intrinsics, Real};
use proptest::prelude::*;

/// Property-test settings: `cases` cases from a fixed seed, so that every run (CI's too)
/// checks the same inputs; set `PROPTEST_RNG_SEED` to explore others.
pub fn config(cases: u32) -> ProptestConfig {
    let mut config = ProptestConfig::with_cases(cases);
    if config.rng_seed == proptest::test_runner::RngSeed::Random {
        config.rng_seed = proptest::test_runner::RngSeed::Fixed(20_261_213);
    }
    config
}

/// A camera from plain numbers, in either precision.
pub fn camera<T: Real>(k: [f64; 4], d: [f64; 5]) -> Camera<T> {
    let c = T::from_f64;
    Camera::new(
        Intrinsics {
            fx: c(k[0]),
            fy: c(k[1]),
            cx: c(k[2]),
            cy: c(k[3]),
        },
        Distortion {
            k1: c(d[0]),
            k2: c(d[1]),
            k3: c(d[2]),
            p1: c(d[3]),
            p2: c(d[4]),
        },
    )
    .expect("test camera is valid")
}

/// Intrinsics of cameras up to about 4000 px wide: `[fx, fy, cx, cy]`.
pub fn intrinsics() -> impl Strategy<Value = [f64; 4]> {
    (
        200.0..2000.0f64,
        0.9..1.1f64,
        100.0..2000.0f64,
        100.0..1500.0f64,
    )
        .prop_map(|(fx, aspect, cx, cy)| [fx, fx * aspect, cx, cy])
}

/// Coefficients `[k1, k2, k3, p1, p2]` over the ranges seen in practice (and beyond).
pub fn coefficients() -> impl Strategy<Value = [f64; 5]> {
    (
        -0.6..0.6f64,
        -0.3..0.3f64,
        -0.1..0.1f64,
        -0.01..0.01f64,
        -0.01..0.01f64,
    )
        .prop_map(|(k1, k2, k3, p1, p2)| [k1, k2, k3, p1, p2])
}

/// A normalized point at `fraction` of the way from the centre to the edge of the valid
/// domain (or to `r_cap`, if nearer).
pub fn point_within<T: Real>(camera: &Camera<T>, fraction: f64, angle: f64, r_cap: f64) -> T::Vec2 {
    let r = camera.distortion().valid_radius().to_f64().min(r_cap) * fraction;
    T::vec2(T::from_f64(r * angle.cos()), T::from_f64(r * angle.sin()))
}

/// `|a - b|` for points of either precision, in `f64`.
pub fn distance<T: Real>(a: T::Vec2, b: T::Vec2) -> f64 {
    let (ax, ay) = T::xy(a);
    let (bx, by) = T::xy(b);
    (ax.to_f64() - bx.to_f64()).hypot(ay.to_f64() - by.to_f64())
}

/// Runs a generic test body once per precision.
#[macro_export]
macro_rules! for_both_precisions {
    ($(fn $name:ident<$t:ident>() $body:block)*) => {$(
        mod $name {
            #[allow(unused_imports)]
            use super::*;
            fn run<$t: brown_conrady::Real>() $body
            #[test]
            fn f32() { run::<f32>() }
            #[test]
            fn f64() { run::<f64>() }
        }
    )*};
}
