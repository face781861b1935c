//! The paper's error metrics.

mod support;

use brown_conrady::metrics::{accumulate, error_map, line_profiles, INVALID_PIXEL_ERROR};
use brown_conrady::ranges::ShiftBudget;
use brown_conrady::sampler::SplitMix64;
use brown_conrady::ImageSize;

#[test]
fn a_camera_against_itself_has_no_error() {
    let size = ImageSize::new(320, 240).unwrap();
    let pinhole = brown_conrady::Camera::<f64>::from_hfov(100.0, size, 159.5, 119.5).unwrap();
    let mut rng = SplitMix64::new(3);
    for _ in 0..3 {
        let cam = pinhole
            .sample_distortion(size, &ShiftBudget::at_top_left(40.0), &mut rng)
            .unwrap();
        let mut errors = vec![0.0; size.pixel_count()];
        let summary = error_map(&cam, &cam, size, &mut errors).unwrap();
        assert!(errors.iter().all(|&e| e <= 1e-9), "max {}", summary.max);
        assert_eq!(summary.invalid_fraction, 0.0);
    }
}

/// The forward model written out again, and its inverse by plain fixed-point iteration (which
/// converges for the mild estimate used below): an independent reference.
fn reference_error(truth: [f64; 9], estimate: [f64; 9], u: f64, v: f64, width: f64) -> f64 {
    let distort = |c: [f64; 9], x: f64, y: f64| {
        let [_, _, _, _, k1, k2, k3, p1, p2] = c;
        let r2 = x * x + y * y;
        let radial = 1.0 + k1 * r2 + k2 * r2 * r2 + k3 * r2 * r2 * r2;
        (
            x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x),
            y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y,
        )
    };
    let [fx, fy, cx, cy, ..] = truth;
    let (xd, yd) = distort(truth, (u - cx) / fx, (v - cy) / fy);
    let (ud, vd) = (fx * xd + cx, fy * yd + cy);
    let [ex, ey, ecx, ecy, ..] = estimate;
    let (tx, ty) = ((ud - ecx) / ex, (vd - ecy) / ey);
    let (mut x, mut y) = (tx, ty);
    for _ in 0..500 {
        let (dx, dy) = distort(estimate, x, y);
        (x, y) = (x + (tx - dx), y + (ty - dy));
    }
    (ex * x + ecx - u).hypot(ey * y + ecy - v) / width
}

#[test]
fn the_metric_agrees_with_an_independent_computation() {
    let size = ImageSize::new(200, 150).unwrap();
    let truth = [
        160.0, 158.0, 101.0, 73.0, -0.22, 0.05, -0.004, 0.0008, -0.0006,
    ];
    let estimate = [165.0, 165.0, 99.5, 74.5, -0.18, 0.03, 0.0, 0.0, 0.0003];
    let cam = |c: [f64; 9]| {
        support::camera::<f64>([c[0], c[1], c[2], c[3]], [c[4], c[5], c[6], c[7], c[8]])
    };
    let mut errors = vec![0.0; size.pixel_count()];
    let summary = error_map(&cam(truth), &cam(estimate), size, &mut errors).unwrap();
    for (u, v) in [(0, 0), (199, 0), (0, 149), (199, 149), (100, 75), (37, 120)] {
        let ours = errors[v * 200 + u];
        let reference = reference_error(truth, estimate, u as f64, v as f64, 200.0);
        assert!(
            (ours - reference).abs() <= 1e-9,
            "({u}, {v}): {ours} vs {reference}"
        );
    }
    let mean = errors.iter().sum::<f64>() / errors.len() as f64;
    assert!(
        (summary.mean - mean).abs() < 1e-15
            && summary.max > summary.mean
            && summary.invalid_fraction == 0.0
    );
    // Line profiles are the ranges of rows 0, 75 and 149.
    let profiles = line_profiles(&errors, size).unwrap();
    let row = |r: usize| &errors[r * 200..(r + 1) * 200];
    let max = |r: usize| row(r).iter().copied().fold(0.0, f64::max);
    let min = |r: usize| row(r).iter().copied().fold(f64::INFINITY, f64::min);
    assert_eq!((profiles.top.min, profiles.top.max), (min(0), max(0)));
    assert_eq!(
        (profiles.middle.min, profiles.middle.max),
        (min(75), max(75))
    );
    assert_eq!(
        (profiles.bottom.min, profiles.bottom.max),
        (min(149), max(149))
    );
    // The mean map of two identical maps is the map.
    let mut sum = vec![0.0; errors.len()];
    accumulate(&mut sum, &errors).unwrap();
    accumulate(&mut sum, &errors).unwrap();
    assert!(sum
        .iter()
        .zip(&errors)
        .all(|(s, e)| (s / 2.0 - e).abs() < 1e-15));
}

#[test]
fn pixels_the_estimate_cannot_invert_count_as_one() {
    let size = ImageSize::new(320, 240).unwrap();
    let truth = support::camera::<f64>([250.0, 250.0, 159.5, 119.5], [0.0; 5]);
    // This estimate folds before the image corners: their distorted positions have no inverse.
    let estimate = support::camera::<f64>([250.0, 250.0, 159.5, 119.5], [-0.6, 0.0, 0.0, 0.0, 0.0]);
    let mut errors = vec![0.0; size.pixel_count()];
    let summary = error_map(&truth, &estimate, size, &mut errors).unwrap();
    assert!(
        summary.invalid_fraction > 0.05 && summary.invalid_fraction < 0.9,
        "{summary:?}"
    );
    assert_eq!(errors[0], INVALID_PIXEL_ERROR);
    let counted = errors.iter().filter(|&&e| e == INVALID_PIXEL_ERROR).count();
    assert_eq!(
        counted as f64 / errors.len() as f64,
        summary.invalid_fraction
    );
    assert!(
        errors[120 * 320 + 160] < 1e-6,
        "near the centre the two cameras agree"
    );
    let mut short = vec![0.0; 10];
    assert!(error_map(&truth, &estimate, size, &mut short).is_err());
}

#[test]
fn camera_parameters_round_trip_and_the_mse_is_zero_only_for_equal_cameras() {
    use brown_conrady::parameters::{
        CameraParameters, Parameter, ParameterNormalization, PARAMETER_COUNT,
    };
    use brown_conrady::{Camera, Distortion};
    let size = ImageSize::new(640, 360).unwrap();
    let camera = Camera::<f64>::from_hfov(75.0, size, 330.0, 170.0)
        .unwrap()
        .with_distortion(Distortion {
            k1: -0.1,
            k2: 0.02,
            k3: -0.003,
            p1: 0.001,
            p2: -0.002,
        })
        .unwrap();
    let p = CameraParameters::from_camera(&camera, size);
    assert!((p[Parameter::Hfov] - 75f64.to_radians()).abs() < 1e-12);
    assert_eq!(p[Parameter::Cx], 330.0 / 640.0);
    let back = p.to_camera(size).unwrap();
    assert!((back.intrinsics().fx - camera.intrinsics().fx).abs() < 1e-9);
    assert_eq!(back.distortion(), camera.distortion());

    let samples = (0..50).map(|i| {
        let t = f64::from(i);
        CameraParameters(core::array::from_fn(|k| {
            t * (k as f64 + 1.0) * 1e-2 + k as f64
        }))
    });
    let norm = ParameterNormalization::from_samples(samples).unwrap();
    // The mean of 0..50 times s, plus k; the population standard deviation of 0..50 is √208.25.
    for k in 0..PARAMETER_COUNT {
        let s = (k as f64 + 1.0) * 1e-2;
        assert!((norm.mean[k] - (24.5 * s + k as f64)).abs() < 1e-9);
        assert!((norm.scale[k] - 208.25f64.sqrt() * s).abs() < 1e-9);
    }
    let n = norm.normalize(&p);
    assert_eq!(
        norm.denormalize(&n).0.map(|v| (v * 1e9).round()),
        p.0.map(|v| (v * 1e9).round())
    );
    assert_eq!(norm.mse(&p, &p).unwrap(), 0.0);
    let mut other = p;
    other[Parameter::K1] += norm.scale[Parameter::K1.index()] * 2.0; // two standard deviations off in k1 alone
    assert!((norm.mse(&p, &other).unwrap() - 4.0 / 8.0).abs() < 1e-12);
    assert!(ParameterNormalization::from_samples(std::iter::empty()).is_err());
    let bad = ParameterNormalization {
        scale: [0.0; 8],
        ..norm
    };
    assert!(bad.mse(&p, &p).is_err());
}
