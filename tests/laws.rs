//! Property tests: the laws the model, its inverse, the domain and the ranges obey.

mod support;

use brown_conrady::glam::DVec2;
use brown_conrady::ranges::{BisectionCriteria, Coefficient, ShiftBudget};
use brown_conrady::sampler::SplitMix64;
use brown_conrady::{Camera, Criteria, ImageSize, Real};
use proptest::prelude::*;
use support::{camera, coefficients, distance, intrinsics, point_within};

/// Largest normalized radius the round-trip tests use: far beyond any real lens's image.
const R_CAP: f64 = 2.5;

fn round_trip<T: Real>(
    k: [f64; 4],
    d: [f64; 5],
    fraction: f64,
    angle: f64,
) -> Result<(), TestCaseError> {
    let cam = camera::<T>(k, d);
    let ideal = point_within(&cam, fraction, angle, R_CAP);
    prop_assume!(cam.is_valid_normalized(ideal));
    let ideal_px = cam.to_pixel(ideal);
    let distorted_px = cam.distort_pixel(ideal_px);
    let criteria = Criteria::<T>::default();
    let solved = cam
        .undistort_pixel(distorted_px, &criteria)
        .map_err(|e| TestCaseError::fail(format!("{e} for ideal {ideal:?}")))?;
    prop_assert!(solved.converged, "not converged: {solved:?}");
    // Independently: the forward model at the answer, in f64, lands on the target.
    let cam64 = cam.convert::<f64>().unwrap();
    let (ux, uy) = T::xy(solved.point);
    let (tx, ty) = T::xy(distorted_px);
    let reprojected = cam64.distort_pixel(DVec2::new(ux.to_f64(), uy.to_f64()));
    let target = DVec2::new(tx.to_f64(), ty.to_f64());
    // This check goes through pixel coordinates: pixel → normalized → pixel on the way in,
    // and again here, each conversion rounding to an ulp or two of the largest magnitude
    // involved (coordinates or principal point), magnified up to about twice by the model:
    // a dozen ulps in all. The residual itself carries a few ulps of the displacement (which
    // matters only for displacements of hundreds of pixels).
    let displacement = (target - DVec2::new(ux.to_f64(), uy.to_f64())).length();
    let k = cam64.intrinsics();
    let magnitude = [
        target.x,
        target.y,
        k.cx,
        k.cy,
        ux.to_f64(),
        uy.to_f64(),
        1.0,
    ]
    .iter()
    .fold(0.0f64, |m, v| m.max(v.abs()));
    let ulps = T::EPSILON.to_f64() * (12.0 * magnitude + 32.0 * displacement);
    let error = (reprojected - target).length();
    prop_assert!(
        error <= criteria.tolerance_px.to_f64() + ulps,
        "reprojection error {error:e} px > tolerance for {solved:?}"
    );
    // It is the same point (well-conditioned away from the fold).
    if fraction < 0.9 {
        let scale = if T::EPSILON.to_f64() > 1e-10 {
            1e-2
        } else {
            1e-6
        };
        prop_assert!(
            distance::<T>(solved.point, ideal_px) < scale,
            "{solved:?} vs {ideal_px:?}"
        );
    }
    Ok(())
}

proptest! {
    #![proptest_config(support::config(2000))]

    #[test]
    fn undistort_inverts_distort_f64(k in intrinsics(), d in coefficients(), f in 0.0..0.999f64, a in 0.0..6.3f64) {
        round_trip::<f64>(k, d, f, a)?;
    }

    #[test]
    fn undistort_inverts_distort_f32(k in intrinsics(), d in coefficients(), f in 0.0..0.999f64, a in 0.0..6.3f64) {
        round_trip::<f32>(k, d, f, a)?;
    }
}

/// Where the batch inverse starts its points: at the target, as the pointwise solver does,
/// in short batches; from a radial inverse fitted over the targets in long ones.
#[derive(PartialEq)]
enum Start {
    AtTarget,
    Fitted,
}

/// Distorted images of `count` points inside the domain, and some raw pixels that may not
/// be: the batch inverse gives the pointwise solver's answers (to 1e-9 px), NaN where that
/// fails, and counts the failures.
fn batch_agrees_with_pointwise(
    cam: &Camera<f64>,
    seed: u64,
    count: usize,
    start: Start,
) -> Result<(), TestCaseError> {
    let mut rng = SplitMix64::new(seed);
    let points: Vec<DVec2> = (0..count)
        .map(|i| {
            let p = point_within(cam, rng.next_f64() * 0.99, rng.next_f64() * 6.3, R_CAP);
            if i % 3 == 0 {
                cam.to_pixel(p)
            } else {
                cam.distort_pixel(cam.to_pixel(p))
            }
        })
        .collect();
    let mut out = vec![DVec2::ZERO; points.len()];
    let criteria = Criteria::default();
    let report = cam.undistort_pixels(&points, &mut out, &criteria).unwrap();
    let mut failed = 0;
    for (p, q) in points.iter().zip(&out) {
        match cam.undistort_pixel(*p, &criteria) {
            Ok(s) if s.converged => {
                prop_assert!((s.point - *q).length() <= 1e-9, "{p}: {s:?} vs {q}")
            }
            _ if q.is_nan() => failed += 1,
            _ if start == Start::AtTarget => prop_assert!(false, "{p} failed alone but gave {q}"),
            _ => {
                // The batch started elsewhere and may settle a point the damped solver does
                // not; its answer must then be a true one.
                let ideal = cam.to_normalized(*q);
                prop_assert!(
                    cam.is_valid_normalized(ideal),
                    "{p} failed alone, gave {q} outside the domain"
                );
                let error = (cam.distort_pixel(*q) - *p).length();
                prop_assert!(
                    error <= 1e-9,
                    "{p} failed alone, gave {q} off by {error:e} px"
                );
            }
        }
    }
    prop_assert_eq!(
        failed,
        report.invalid + report.out_of_domain + report.not_converged
    );
    Ok(())
}

/// The forward batch (both forms) equals the pointwise model to the bit, for any count.
fn forward_batch_equals_pointwise<T: Real>(
    cam: &Camera<T>,
    seed: u64,
    count: usize,
) -> Result<(), TestCaseError> {
    let mut rng = SplitMix64::new(seed);
    let spread = |r: f64| T::from_f64(-500.0 + 3000.0 * r);
    let input: Vec<T::Vec2> = (0..count)
        .map(|_| T::vec2(spread(rng.next_f64()), spread(rng.next_f64())))
        .collect();
    let mut out = vec![T::vec2(T::ZERO, T::ZERO); count];
    cam.distort_pixels(&input, &mut out).unwrap();
    let mut in_place = input.clone();
    cam.distort_pixels_in_place(&mut in_place).unwrap();
    for ((&p, &q), &r) in input.iter().zip(&out).zip(&in_place) {
        let expected = cam.distort_pixel(p);
        prop_assert!(
            q == expected && r == expected,
            "{p:?}: {q:?}, {r:?} vs {expected:?}"
        );
    }
    Ok(())
}

proptest! {
    #![proptest_config(support::config(200))]

    #[test]
    fn forward_batches_equal_the_pointwise_model(k in intrinsics(), d in coefficients(), seed in any::<u64>(), count in 0..40usize) {
        let cam = camera::<f64>(k, d);
        forward_batch_equals_pointwise(&cam, seed, count)?;
        forward_batch_equals_pointwise(&cam.convert::<f32>().unwrap(), seed, count)?;
    }
}

proptest! {
    #![proptest_config(support::config(100))]

    #[test]
    fn long_batches_agree_with_the_pointwise_solver(k in intrinsics(), d in coefficients(), seed in any::<u64>()) {
        batch_agrees_with_pointwise(&camera::<f64>(k, d), seed, 600, Start::Fitted)?;
    }
}

proptest! {
    #![proptest_config(support::config(500))]

    #[test]
    fn batch_inverse_agrees_with_the_pointwise_solver(k in intrinsics(), d in coefficients(), seed in any::<u64>()) {
        // Short batches start every point at its target, as the pointwise solver does.
        batch_agrees_with_pointwise(&camera::<f64>(k, d), seed, 37, Start::AtTarget)?;
    }

    #[test]
    fn jacobian_matches_central_differences(d in coefficients(), x in -1.5..1.5f64, y in -1.5..1.5f64) {
        let cam = camera::<f64>([1000.0, 1000.0, 0.0, 0.0], d);
        let p = DVec2::new(x, y);
        let j = cam.distortion().jacobian(p);
        let h = 1e-6;
        let dx = (cam.distort_normalized(p + DVec2::X * h) - cam.distort_normalized(p - DVec2::X * h)) / (2.0 * h);
        let dy = (cam.distort_normalized(p + DVec2::Y * h) - cam.distort_normalized(p - DVec2::Y * h)) / (2.0 * h);
        let scale = 1.0 + j.x_axis.length() + j.y_axis.length();
        prop_assert!((j.x_axis - dx).length() <= 1e-7 * scale, "∂/∂x {} vs {dx}", j.x_axis);
        prop_assert!((j.y_axis - dy).length() <= 1e-7 * scale, "∂/∂y {} vs {dy}", j.y_axis);
        // And the pixel Jacobian is the same map seen through the intrinsics.
        let cam2 = camera::<f64>([900.0, 700.0, 500.0, 400.0], d);
        let pj = cam2.pixel_jacobian(cam2.to_pixel(p));
        let nj = cam2.distortion().jacobian(p);
        prop_assert!((pj.x_axis.y - nj.x_axis.y * 700.0 / 900.0).abs() <= 1e-12 * scale);
    }

    #[test]
    fn fold_radius_is_the_first_zero_of_the_radial_slope(d in coefficients()) {
        let dist = camera::<f64>([1000.0; 4], d).distortion().to_owned();
        let slope = |s: f64| 1.0 + 3.0 * dist.k1 * s + 5.0 * dist.k2 * s * s + 7.0 * dist.k3 * s * s * s;
        let r_max = dist.fold_radius();
        // Positive everywhere before it (checked on a fine grid out to r_max or r = 10).
        let reach = if r_max.is_finite() { r_max * r_max } else { 100.0 };
        for i in 0..2000 {
            let s = reach * f64::from(i) / 2000.0;
            prop_assert!(slope(s) > 0.0, "slope({s}) = {} before r_max² = {reach}", slope(s));
        }
        if r_max.is_finite() {
            let s = r_max * r_max;
            prop_assert!(slope(s).abs() <= 1e-9 * (1.0 + s * s * s), "slope at r_max² = {}", slope(s));
        }
    }

    #[test]
    fn the_jacobian_is_positive_definite_on_the_valid_disk(d in coefficients(), f in 0.0..1.0f64, a in 0.0..6.3f64) {
        let cam = camera::<f64>([1000.0, 1000.0, 0.0, 0.0], d);
        let dist = cam.distortion();
        let (valid, fold) = (dist.valid_radius(), dist.fold_radius());
        prop_assert!(valid <= fold, "valid radius {valid} beyond the fold {fold}");
        let p = point_within(&cam, f, a, 10.0);
        let j = dist.jacobian(p);
        // Symmetric, and both eigenvalues positive: trace and determinant.
        prop_assert!((j.x_axis.y - j.y_axis.x).abs() <= 1e-12 * (1.0 + j.x_axis.y.abs()));
        prop_assert!(j.determinant() > 0.0 && j.x_axis.x + j.y_axis.y > 0.0, "{j} at {p}");
        // Without tangential terms the disk is the fold radius itself.
        let radial = camera::<f64>([1000.0, 1000.0, 0.0, 0.0], [d[0], d[1], d[2], 0.0, 0.0]);
        prop_assert_eq!(radial.distortion().valid_radius(), radial.distortion().fold_radius());
    }

    #[test]
    fn intervals_are_tight_and_safe(k in wide_angle_intrinsics(), d in coefficients(), which in 0..5usize, extra in 0.5..200.0f64, u in 0.0..1.0f64) {
        let cam = camera::<f64>(k, d);
        let budget = cam.displacement_px(DVec2::ZERO) + extra;
        let shift = ShiftBudget::at_top_left(budget);
        let coefficient = Coefficient::ALL[which];
        let range = cam.coefficient_interval(coefficient, &shift, &BisectionCriteria::default()).unwrap();
        prop_assert!(range.is_bounded(), "{range:?}");
        let current = coefficient.get(cam.distortion());
        prop_assert!(range.lo <= current && current <= range.hi);
        let at = |v: f64| cam.with_distortion(coefficient.set(*cam.distortion(), v)).unwrap().displacement_px(DVec2::ZERO);
        // Tight: each end moves the point by the budget, to 1e-9 px.
        prop_assert!((at(range.lo) - budget).abs() <= 1e-9, "lo {} moves {}", range.lo, at(range.lo));
        prop_assert!((at(range.hi) - budget).abs() <= 1e-9, "hi {} moves {}", range.hi, at(range.hi));
        // Safe: never beyond the budget inside.
        let inside = range.lo + (range.hi - range.lo) * u;
        prop_assert!(at(inside) <= budget, "{inside} moves {}", at(inside));
        // And equal to the closed form: |a + c·b| = budget is a quadratic in c.
        let (lo, hi) = closed_form_interval(&cam, coefficient, budget);
        let width = range.hi - range.lo;
        prop_assert!((range.lo - lo).abs() <= 1e-7 * width && (range.hi - hi).abs() <= 1e-7 * width,
            "bisection [{}, {}] vs closed form [{lo}, {hi}]", range.lo, range.hi);
    }

    #[test]
    fn sampler_is_deterministic_and_within_budget(seed in any::<u64>(), hfov in 40.0..120.0f64, budget in 2.0..60.0f64) {
        let size = ImageSize::new(640, 480).unwrap();
        let pinhole = Camera::from_hfov(hfov, size, 319.5, 239.5).unwrap();
        let shift = ShiftBudget::at_top_left(budget);
        let a = pinhole.sample_distortion(size, &shift, &mut SplitMix64::new(seed)).unwrap();
        let b = pinhole.sample_distortion(size, &shift, &mut SplitMix64::new(seed)).unwrap();
        prop_assert_eq!(a, b);
        prop_assert_eq!(a.intrinsics(), pinhole.intrinsics());
        prop_assert!(a.displacement_px(DVec2::ZERO) <= budget + 1e-9);
        prop_assert!(a.image_in_domain(size));
    }
}

/// Intrinsics whose top-left pixel lies within 2 normalized units of the centre (an H-FOV
/// up to about 127°), so that displacements stay within what 1e-9 px resolves.
fn wide_angle_intrinsics() -> impl Strategy<Value = [f64; 4]> {
    (200.0..2000.0f64, 0.2..2.0f64, 0.2..2.0f64).prop_map(|(f, ax, ay)| [f, f, ax * f, ay * f])
}

/// The interval of one coefficient from the quadratic `|a + c·b|² = budget²`, where the
/// pixel displacement is `a + c·b` (the model is affine in each coefficient).
fn closed_form_interval(cam: &Camera<f64>, coefficient: Coefficient, budget: f64) -> (f64, f64) {
    let at = |v: f64| {
        let c = cam
            .with_distortion(coefficient.set(*cam.distortion(), v))
            .unwrap();
        c.distort_pixel(DVec2::ZERO)
    };
    let a = at(0.0);
    let b = at(1.0) - a;
    // |a + c b|² = budget²  →  (b·b) c² + 2 (a·b) c + (a·a - budget²) = 0
    let (qa, qb, qc) = (b.dot(b), 2.0 * a.dot(b), a.dot(a) - budget * budget);
    let disc = (qb * qb - 4.0 * qa * qc).sqrt();
    ((-qb - disc) / (2.0 * qa), (-qb + disc) / (2.0 * qa))
}

/// The fresh-clone CI run's failure, pinned: the solver's residual was 6.4e-13 px, the
/// pixel-space check 2.8e-12 px at coordinates near 1400 px (about 12 ulps).
#[test]
fn round_trip_far_from_the_principal_point_within_conversion_rounding() {
    let k = [
        1982.1411520442714,
        1925.1288100259449,
        100.0,
        1221.2242924257023,
    ];
    let d = [
        -0.39078377102882156,
        0.16504918116294837,
        0.018679459491319408,
        0.005984439354484055,
        0.0,
    ];
    round_trip::<f64>(k, d, 0.5678347423657929, 4.43620685795913).unwrap();
}

#[test]
fn sampling_from_the_principal_point_is_an_error() {
    let size = ImageSize::new(640, 480).unwrap();
    let cam = Camera::from_hfov(60.0, size, 0.0, 0.0).unwrap();
    let err = cam.sample_distortion(
        size,
        &ShiftBudget::at_top_left(10.0),
        &mut SplitMix64::new(1),
    );
    assert!(
        matches!(
            err,
            Err(brown_conrady::Error::InvalidArgument {
                name: "point_of_interest",
                ..
            })
        ),
        "{err:?}"
    );
}
