//! Bad input gets a clear error, never a panic or a silent wrong number.

mod support;

use brown_conrady::glam::{DVec2, Vec2};
use brown_conrady::ranges::{BisectionCriteria, Coefficient, ShiftBudget};
use brown_conrady::{Camera, Criteria, Distortion, Error, ImageSize, Intrinsics};

fn intrinsics() -> Intrinsics<f64> {
    Intrinsics {
        fx: 500.0,
        fy: 500.0,
        cx: 320.0,
        cy: 240.0,
    }
}

fn invalid_name(result: Result<impl core::fmt::Debug, Error>) -> &'static str {
    match result {
        Err(Error::InvalidArgument { name, .. }) => name,
        other => panic!("expected InvalidArgument, got {other:?}"),
    }
}

#[test]
fn cameras_refuse_non_finite_and_non_positive_values() {
    let d = Distortion::NONE;
    for (name, k) in [
        (
            "fx",
            Intrinsics {
                fx: 0.0,
                ..intrinsics()
            },
        ),
        (
            "fx",
            Intrinsics {
                fx: -1.0,
                ..intrinsics()
            },
        ),
        (
            "fx",
            Intrinsics {
                fx: f64::NAN,
                ..intrinsics()
            },
        ),
        (
            "fy",
            Intrinsics {
                fy: f64::INFINITY,
                ..intrinsics()
            },
        ),
        (
            "fy",
            Intrinsics {
                fy: -0.0,
                ..intrinsics()
            },
        ),
        (
            "cx",
            Intrinsics {
                cx: f64::NAN,
                ..intrinsics()
            },
        ),
        (
            "cy",
            Intrinsics {
                cy: f64::NEG_INFINITY,
                ..intrinsics()
            },
        ),
    ] {
        assert_eq!(invalid_name(Camera::new(k, d)), name);
    }
    for (name, d) in [
        ("k1", Distortion { k1: f64::NAN, ..d }),
        (
            "k2",
            Distortion {
                k2: f64::INFINITY,
                ..d
            },
        ),
        ("k3", Distortion { k3: f64::NAN, ..d }),
        ("p1", Distortion { p1: f64::NAN, ..d }),
        (
            "p2",
            Distortion {
                p2: f64::NEG_INFINITY,
                ..d
            },
        ),
    ] {
        assert_eq!(invalid_name(Camera::new(intrinsics(), d)), name);
    }
    let message = Camera::new(
        Intrinsics {
            fx: 0.0,
            ..intrinsics()
        },
        d,
    )
    .unwrap_err()
    .to_string();
    assert_eq!(message, "invalid argument fx: must be greater than zero");
}

#[test]
fn sizes_and_fields_of_view_are_checked() {
    assert_eq!(invalid_name(ImageSize::new(0, 10)), "width");
    assert_eq!(invalid_name(ImageSize::new(10, 0)), "height");
    let size = ImageSize::new(640, 480).unwrap();
    for hfov in [0.0, -5.0, 180.0, 200.0, f64::NAN, f64::INFINITY] {
        assert_eq!(
            invalid_name(Camera::from_hfov(hfov, size, 320.0, 240.0)),
            "hfov_deg",
            "{hfov}"
        );
    }
    // A zero side cannot reach a camera: the size itself is refused.
    assert_eq!(invalid_name(ImageSize::new(0, 480)), "width");
    assert_eq!(invalid_name(ImageSize::new(640, 0)), "height");
    assert_eq!(
        invalid_name(Camera::from_hfov(60.0, size, f64::NAN, 240.0)),
        "cx"
    );
    // f32 too.
    assert_eq!(
        invalid_name(Camera::<f32>::from_hfov(180.0, size, 320.0, 240.0)),
        "hfov_deg"
    );
    // A camera that does not fit f32 is refused on conversion.
    let huge = Camera::new(
        Intrinsics {
            fx: 1e300,
            ..intrinsics()
        },
        Distortion::NONE,
    )
    .unwrap();
    assert_eq!(invalid_name(huge.convert::<f32>()), "fx");
}

#[test]
fn point_batches_check_lengths_and_finiteness() {
    let cam = Camera::new(
        intrinsics(),
        Distortion {
            k1: -0.1,
            ..Distortion::NONE
        },
    )
    .unwrap();
    let input = [DVec2::new(1.0, 2.0); 5];
    let mut short = [DVec2::ZERO; 4];
    assert_eq!(
        cam.distort_pixels(&input, &mut short),
        Err(Error::BufferTooSmall {
            needed: 5,
            actual: 4
        })
    );
    let mut empty: [DVec2; 0] = [];
    assert_eq!(cam.distort_pixels(&[], &mut empty), Ok(()));
    assert_eq!(
        cam.undistort_pixels(&[], &mut empty, &Criteria::default())
            .unwrap()
            .status(),
        Ok(())
    );

    for bad in [
        DVec2::new(f64::NAN, 1.0),
        DVec2::new(1.0, f64::INFINITY),
        DVec2::new(1e200, 1e200),
    ] {
        let mut out = [DVec2::ZERO; 3];
        let points = [DVec2::new(1.0, 2.0), bad, DVec2::new(3.0, 4.0)];
        assert_eq!(
            invalid_name(cam.distort_pixels(&points, &mut out)),
            "points",
            "{bad}"
        );
        assert_eq!(
            out[0],
            cam.distort_pixel(points[0]),
            "the good points are still written"
        );
        assert_eq!(out[2], cam.distort_pixel(points[2]));
    }
    let mut in_place = [Vec2::new(f32::NAN, 0.0)];
    let cam32 = cam.convert::<f32>().unwrap();
    assert_eq!(
        invalid_name(cam32.distort_pixels_in_place(&mut in_place)),
        "points"
    );
    assert_eq!(
        invalid_name(cam.undistort_pixel(DVec2::new(f64::NAN, 0.0), &Criteria::default())),
        "point"
    );
}

#[test]
fn ranges_check_their_budget_and_point_of_interest() {
    let size = ImageSize::new(640, 480).unwrap();
    let cam = Camera::from_hfov(70.0, size, 319.5, 239.5).unwrap();
    let criteria = BisectionCriteria::default();
    for budget in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let b = ShiftBudget::at_top_left(budget);
        assert_eq!(
            invalid_name(cam.coefficient_interval(Coefficient::K1, &b, &criteria)),
            "max_shift_px"
        );
    }
    let b = ShiftBudget {
        max_shift_px: 5.0,
        point_of_interest: DVec2::new(f64::NAN, 0.0),
    };
    assert_eq!(
        invalid_name(cam.coefficient_interval(Coefficient::K1, &b, &criteria)),
        "point_of_interest"
    );
    // A point already moved beyond the budget has no interval.
    let bent = cam
        .with_distortion(Distortion {
            k1: 0.5,
            ..Distortion::NONE
        })
        .unwrap();
    let b = ShiftBudget::at_top_left(1.0);
    assert_eq!(
        invalid_name(bent.coefficient_interval(Coefficient::K2, &b, &criteria)),
        "max_shift_px"
    );
    // At the principal point no coefficient moves anything: the interval is unbounded.
    let centre = ShiftBudget {
        max_shift_px: 1.0,
        point_of_interest: DVec2::new(319.5, 239.5),
    };
    let range = cam
        .coefficient_interval(Coefficient::K1, &centre, &criteria)
        .unwrap();
    assert!(!range.is_bounded() && range.lo == f64::NEG_INFINITY && range.hi == f64::INFINITY);
    // The focal scale needs the principal point inside the image and an invertible image.
    let off = Camera::from_hfov(70.0, size, -3.0, 239.5).unwrap();
    assert_eq!(
        invalid_name(off.focal_scale_without_black_pixels(size)),
        "cx"
    );
    let folded = support::camera::<f64>([500.0, 500.0, 320.0, 240.0], [-0.4, 0.0, 0.0, 0.0, 0.0]);
    assert_eq!(
        folded.focal_scale_without_black_pixels(size),
        Err(Error::OutOfDomain)
    );
    assert!(!folded.image_in_domain(size));
}

#[test]
fn focal_scale_keeps_every_sample_inside_the_source() {
    let size = ImageSize::new(320, 240).unwrap();
    let pinhole = Camera::from_hfov(80.0, size, 159.5, 119.5).unwrap();
    for (k1, expect_below_one) in [(-0.2, true), (0.15, false)] {
        let cam = pinhole
            .with_distortion(Distortion {
                k1,
                k2: 0.02,
                ..Distortion::NONE
            })
            .unwrap();
        let s = cam.focal_scale_without_black_pixels(size).unwrap();
        assert_eq!(s < 1.0, expect_below_one, "k1 {k1}: scale {s}");
        // Every pixel of the distorted image samples the scaled pinhole image inside it, and
        // a slightly larger scale would leave it somewhere.
        let k = *cam.intrinsics();
        let source = |scale: f64, p: DVec2| {
            let x = cam.to_normalized(cam.undistort_pixel(p, &Criteria::default()).unwrap().point);
            DVec2::new(scale * k.fx * x.x + k.cx, scale * k.fy * x.y + k.cy)
        };
        let inside =
            |q: DVec2| q.x >= -1e-9 && q.y >= -1e-9 && q.x <= 319.0 + 1e-9 && q.y <= 239.0 + 1e-9;
        let mut all_inside = true;
        let mut any_outside_when_larger = false;
        for v in 0..240 {
            for u in 0..320 {
                let p = DVec2::new(f64::from(u), f64::from(v));
                all_inside &= inside(source(s, p));
                any_outside_when_larger |= !inside(source(s * 1.001, p));
            }
        }
        assert!(all_inside && any_outside_when_larger, "k1 {k1}");
    }
}

#[test]
fn absurd_coefficients_are_refused_or_handled_without_hanging() {
    // Found by the `inverse` fuzz target: coefficients near the end of the float range made
    // the fold radius NaN and the solver's start loop spin forever.
    let huge = Distortion {
        k1: 6.5e286,
        k2: 6.5e286,
        k3: 6.5e286,
        p1: 6.5e286,
        p2: 6.5e286,
    };
    let k = Intrinsics {
        fx: 6.5e286,
        fy: 6.5e286,
        cx: 6.5e286,
        cy: 6.5e286,
    };
    match Camera::<f64>::new(k, huge) {
        Err(e) => assert!(
            matches!(
                e,
                Error::InvalidArgument {
                    name: "distortion",
                    ..
                }
            ),
            "{e}"
        ),
        Ok(cam) => {
            let s = cam.undistort_pixel(DVec2::new(6.5e286, 5e-324), &Criteria::default());
            assert!(
                !matches!(s, Ok(u) if u.converged && !u.residual_px.is_finite()),
                "{s:?}"
            );
        }
    }
    // Large but evaluable coefficients give a camera whose far points fail cleanly: the
    // residual overflows, and the solve says it did not converge.
    let big = Camera::new(
        intrinsics(),
        Distortion {
            k1: 1e150,
            ..Distortion::NONE
        },
    )
    .unwrap();
    let far = big.undistort_pixel(DVec2::new(1e300, 1e300), &Criteria::default());
    assert!(
        matches!(far, Ok(u) if !u.converged) || far == Err(Error::OutOfDomain),
        "{far:?}"
    );
}
