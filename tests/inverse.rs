//! The inverse on realistic images, outside the domain, and in batches.

mod support;

use brown_conrady::glam::DVec2;
use brown_conrady::ranges::ShiftBudget;
use brown_conrady::sampler::SplitMix64;
use brown_conrady::{Camera, Criteria, Distortion, Error, ImageSize};

for_both_precisions! {
    fn every_pixel_of_sampled_cameras_meets_the_default_tolerance<T>() {
        let size = ImageSize::new(1920, 1080).unwrap();
        let mut rng = SplitMix64::new(7);
        let criteria = Criteria::<T>::default();
        let mut worst = 0.0f64;
        let mut most_iterations = 0;
        for i in 0..12 {
            let hfov = T::from_f64(40.0 + 7.0 * f64::from(i));
            let budget = ShiftBudget::at_top_left(T::from_f64(5.0 + 10.0 * f64::from(i)));
            let pinhole = Camera::<T>::from_hfov(hfov, size, T::from_f64(959.5), T::from_f64(539.5)).unwrap();
            let cam = pinhole.sample_distortion(size, &budget, &mut rng).unwrap();
            for v in (0..1080).step_by(9) {
                for u in (0..1920).step_by(11) {
                    let p = T::vec2(T::from_f64(f64::from(u)), T::from_f64(f64::from(v)));
                    let s = cam.undistort_pixel(p, &criteria).unwrap();
                    assert!(s.converged && s.residual_px <= criteria.tolerance_px, "{cam:?} at {p:?}: {s:?}");
                    worst = worst.max(s.residual_px.to_f64());
                    most_iterations = most_iterations.max(s.iterations);
                }
            }
        }
        eprintln!("worst residual {worst:e} px, most iterations {most_iterations}");
    }

    fn long_batches_start_close_enough_for_two_newton_steps<T>() {
        // The strong lens of benches/points.rs; every distorted pixel of a 1920×1080 grid.
        let size = ImageSize::new(1920, 1080).unwrap();
        let pinhole = Camera::<T>::from_hfov(T::from_f64(90.0), size, T::from_f64(959.5), T::from_f64(539.5)).unwrap();
        let [k1, k2, k3, p1, p2] = [-0.28, 0.09, -0.012, 0.0007, -0.0004].map(T::from_f64);
        let cam = pinhole.with_distortion(Distortion { k1, k2, k3, p1, p2 }).unwrap();
        let ideal: Vec<_> = (0..1080)
            .step_by(7)
            .flat_map(|v| (0..1920).step_by(7).map(move |u| T::vec2(T::from_f64(f64::from(u)), T::from_f64(f64::from(v)))))
            .collect();
        let mut points = ideal.clone();
        cam.distort_pixels_in_place(&mut points).unwrap();
        let criteria = Criteria::<T>::default();
        let report = cam.undistort_pixels_in_place(&mut points, &criteria);
        assert_eq!(report.status(), Ok(()), "{report:?}");
        assert!(report.max_residual_px <= criteria.tolerance_px, "{report:?}");
        // From the targets themselves the same points take four steps.
        assert!(report.max_iterations <= 2, "{report:?}");
        let scale = if T::EPSILON.to_f64() > 1e-10 { 1e-2 } else { 1e-6 };
        for (p, q) in ideal.iter().zip(&points) {
            assert!(support::distance::<T>(*p, *q) < scale, "{p:?} came back as {q:?}");
        }
    }

    fn points_beyond_the_fold_are_out_of_domain<T>() {
        // k1 = -0.4: r_max² = 1/1.2, and the fold circle maps to radius r_max·(1 - 0.4·r_max²).
        let radial = support::camera::<T>([500.0, 500.0, 320.0, 240.0], [-0.4, 0.0, 0.0, 0.0, 0.0]);
        let tangential = support::camera::<T>([500.0, 500.0, 320.0, 240.0], [-0.4, 0.0, 0.0, 0.004, -0.003]);
        let r_fold = (1.0f64 / 1.2).sqrt();
        let reach = r_fold * (1.0 - 0.4 / 1.2);
        for cam in [radial, tangential] {
            for factor in [1.05, 1.3, 2.0, 10.0] {
                let n = T::vec2(T::from_f64(reach * factor * 0.6), T::from_f64(reach * factor * 0.8));
                let got = cam.undistort_normalized(n, &Criteria::default());
                assert_eq!(got, Err(Error::OutOfDomain), "{factor}× the reach: {got:?}");
            }
            let inside = T::vec2(T::from_f64(reach * 0.5), T::ZERO);
            assert!(cam.undistort_normalized(inside, &Criteria::default()).unwrap().converged);
        }
    }

    fn batches_write_nan_for_failed_points_and_say_why<T>() {
        let cam = support::camera::<T>([500.0, 500.0, 320.0, 240.0], [-0.4, 0.0, 0.0, 0.0, 0.0]);
        let good = cam.distort_pixel(T::vec2(T::from_f64(100.0), T::from_f64(50.0)));
        let far = T::vec2(T::from_f64(5000.0), T::from_f64(240.0));
        let nan = T::vec2(T::NAN, T::ZERO);
        let input = [good, far, nan, good];
        let mut output = [T::vec2(T::ZERO, T::ZERO); 4];
        let report = cam.undistort_pixels(&input, &mut output, &Criteria::default()).unwrap();
        assert_eq!((report.invalid, report.out_of_domain, report.not_converged), (1, 1, 0));
        assert!(matches!(report.status(), Err(Error::InvalidArgument { .. })));
        let (x, _) = T::xy(output[1]);
        assert!(x.to_f64().is_nan());
        assert!(support::distance::<T>(output[0], T::vec2(T::from_f64(100.0), T::from_f64(50.0))) < 1e-2);
        assert_eq!(output[0], output[3]);
        // In place gives the same answers.
        let mut in_place = input;
        let again = cam.undistort_pixels_in_place(&mut in_place, &Criteria::default());
        assert_eq!(again, report);
        assert_eq!(in_place[0], output[0]);
        // A short output is an error, not a panic.
        let mut short = [T::vec2(T::ZERO, T::ZERO); 3];
        assert_eq!(
            cam.undistort_pixels(&input, &mut short, &Criteria::default()),
            Err(Error::BufferTooSmall { needed: 4, actual: 3 })
        );
    }

    fn too_few_iterations_is_reported_not_hidden<T>() {
        let cam = support::camera::<T>([800.0, 800.0, 640.0, 360.0], [-0.3, 0.1, 0.0, 0.001, 0.0]);
        let criteria = Criteria { max_iterations: 1, ..Criteria::default() };
        let s = cam.undistort_pixel(T::vec2(T::ZERO, T::ZERO), &criteria).unwrap();
        assert!(!s.converged && s.iterations == 1);
        assert_eq!(s.into_point(), Err(Error::NotConverged));
    }
}

#[test]
fn strong_distortion_needs_and_gets_damping() {
    // Near the fold the plain Newton step overshoots out of the domain; the damped one lands.
    let cam = support::camera::<f64>([1000.0, 1000.0, 0.0, 0.0], [-0.4, 0.02, 0.0, 0.0, 0.0]);
    let r_max = cam.distortion().fold_radius();
    let ideal = DVec2::new(0.995 * r_max, 0.0);
    let target = cam.distort_normalized(ideal);
    let s = cam
        .undistort_normalized(target, &Criteria::default())
        .unwrap();
    assert!(s.converged, "{s:?}");
    assert!((s.point - ideal).length() < 1e-6, "{s:?}");
    assert!(cam.is_valid_normalized(s.point));
}

#[test]
fn from_hfov_and_back() {
    let size = ImageSize::new(1392, 512).unwrap();
    for hfov in [1.0f64, 30.0, 90.0, 150.0, 179.0] {
        let cam = Camera::from_hfov(hfov, size, 695.5, 255.5).unwrap();
        let k = cam.intrinsics();
        assert_eq!(k.fx, k.fy);
        assert!((k.fx - 696.0 / (hfov.to_radians() / 2.0).tan()).abs() < 1e-9 * k.fx);
        assert!((cam.hfov_deg(1392) - hfov).abs() < 1e-10, "{hfov}");
        assert_eq!(*cam.distortion(), Distortion::NONE);
    }
}

#[test]
fn a_second_preimage_beyond_a_tangential_fold_is_not_valid() {
    // Found by the round-trip law: the radial slope nearly vanishes at r ≈ 1.1 (but has no
    // root, so the fold radius is infinite) and the tangential terms fold the model there.
    // The ideal point at r = 1.15 has a positive Jacobian determinant yet shares its image
    // with a point at r ≈ 0.98; only the inner one is in the valid domain.
    let cam = support::camera::<f64>(
        [200.0, 180.0, 100.0, 100.0],
        [
            -0.2759558443943134,
            -0.12593303645465137,
            0.07574885057746886,
            -0.0018565122885377463,
            -0.0024099680159134222,
        ],
    );
    assert!(cam.distortion().fold_radius().is_infinite());
    let r = 1.1463760028554895;
    let outer = DVec2::new(
        r * 0.675116555732744f64.cos(),
        r * 0.675116555732744f64.sin(),
    );
    assert!(cam.distortion().jacobian(outer).determinant() > 0.0);
    assert!(
        !cam.is_valid_normalized(outer),
        "beyond the valid radius {}",
        cam.distortion().valid_radius()
    );
    let target = cam.distort_normalized(outer);
    let s = cam
        .undistort_normalized(target, &Criteria::default())
        .unwrap();
    assert!(s.converged && cam.is_valid_normalized(s.point), "{s:?}");
    assert!(
        (s.point - outer).length() > 0.05,
        "the inverse is the inner preimage: {s:?}"
    );
    assert!((cam.distort_normalized(s.point) - target).length() < 1e-14);
}

#[test]
fn a_folding_camera_is_scaled_into_the_domain_as_little_as_needed() {
    use brown_conrady::domain::SCALE_INTO_DOMAIN_TOLERANCE;
    use brown_conrady::{Camera, Distortion, ImageSize};
    let size = ImageSize::new(320, 240).unwrap();
    let pinhole = Camera::<f64>::from_hfov(100.0, size, 160.0, 120.0).unwrap();
    let folding = pinhole
        .with_distortion(Distortion {
            k1: -0.6,
            k2: 0.05,
            k3: 0.0,
            p1: 0.01,
            p2: 0.0,
        })
        .unwrap();
    assert!(!folding.image_in_domain(size));
    let (fixed, s) = folding.scaled_into_domain(size).unwrap();
    assert!(s > 0.0 && s < 1.0);
    assert!(fixed.image_in_domain(size));
    assert_eq!(fixed.distortion().k1, -0.6 * s);
    // A little more distortion would fold: the factor is the largest valid one.
    let more = s + 2.0 * SCALE_INTO_DOMAIN_TOLERANCE;
    let d = folding.distortion();
    let beyond = pinhole
        .with_distortion(Distortion {
            k1: d.k1 * more,
            k2: d.k2 * more,
            k3: d.k3 * more,
            p1: d.p1 * more,
            p2: d.p2 * more,
        })
        .unwrap();
    assert!(!beyond.image_in_domain(size));
    // A valid camera is left alone.
    let (same, one) = fixed.scaled_into_domain(size).unwrap();
    assert_eq!((same, one), (fixed, 1.0));
}
