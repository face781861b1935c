//! The optimal new camera: against OpenCV where the model does not fold, and robust where
//! it does.

mod support;

use brown_conrady::glam::DVec2;
use brown_conrady::maps::OutputCamera;
use brown_conrady::{Camera, Criteria, Error, ImageSize, Intrinsics};

fn golden_cameras() -> Vec<Camera<f64>> {
    include_str!("golden/maps_cameras.csv")
        .lines()
        .skip(1)
        .map(|line| {
            let v: Vec<f64> = line.split(',').map(|s| s.parse().unwrap()).collect();
            support::camera::<f64>([v[1], v[2], v[3], v[4]], [v[5], v[6], v[7], v[8], v[9]])
        })
        .collect()
}

#[test]
fn matches_opencv_where_nothing_folds() {
    let size = ImageSize::new(1920, 1080).unwrap();
    let cams = golden_cameras();
    for line in include_str!("golden/optimal.csv").lines().skip(1) {
        let v: Vec<f64> = line.split(',').map(|s| s.parse().unwrap()).collect();
        let (id, alpha) = (v[0] as usize, v[1]);
        let ours = cams[id].optimal_new_intrinsics(size, alpha, size).unwrap();
        let k = ours.intrinsics;
        // OpenCV samples a 9×9 grid of the border, this crate every border pixel: the
        // rectangles agree to a fraction of a percent.
        for (name, a, b) in [("fx", k.fx, v[2]), ("fy", k.fy, v[3])] {
            assert!(
                (a - b).abs() <= 5e-3 * b,
                "camera {id} alpha {alpha}: {name} {a} vs OpenCV {b}"
            );
        }
        for (name, a, b) in [("cx", k.cx, v[4]), ("cy", k.cy, v[5])] {
            assert!(
                (a - b).abs() <= 3.0,
                "camera {id} alpha {alpha}: {name} {a} vs OpenCV {b}"
            );
        }
        let roi = ours.valid_roi;
        for (name, a, b) in [
            ("x", roi.x, v[6]),
            ("y", roi.y, v[7]),
            ("w", roi.width, v[8]),
            ("h", roi.height, v[9]),
        ] {
            assert!(
                (f64::from(a) - b).abs() <= 6.0,
                "camera {id} alpha {alpha}: roi {name} {a} vs OpenCV {b}"
            );
        }
    }
}

/// Every pixel of the new image's valid ROI samples inside the source image.
fn roi_samples_inside(
    cam: &Camera<f64>,
    size: ImageSize,
    new: &Intrinsics<f64>,
    roi: brown_conrady::maps::Roi,
) -> bool {
    let n = size.pixel_count();
    let (mut mx, mut my) = (vec![0f32; n], vec![0f32; n]);
    cam.undistort_map(&OutputCamera::new(*new), size, &mut mx, &mut my)
        .unwrap();
    let (w, h) = (f64::from(size.width() - 1), f64::from(size.height() - 1));
    (roi.y..roi.y + roi.height).all(|v| {
        (roi.x..roi.x + roi.width).all(|u| {
            let i = (v * size.width() + u) as usize;
            let (x, y) = (f64::from(mx[i]), f64::from(my[i]));
            // Inside the source, and from a pixel that truly maps there (not a fold's echo).
            (-0.5..=w + 0.5).contains(&x)
                && (-0.5..=h + 0.5).contains(&y)
                && cam.is_valid_normalized(
                    cam.to_normalized(
                        cam.undistort_pixel(DVec2::new(x, y), &Criteria::default())
                            .map_or(DVec2::NAN, |s| s.point),
                    ),
                )
        })
    })
}

#[test]
fn alpha_zero_has_no_invalid_pixels_and_alpha_one_keeps_every_pixel() {
    let size = ImageSize::new(320, 240).unwrap();
    for d in [
        [-0.3, 0.09, -0.01, 0.001, -0.0007],
        [0.12, 0.02, 0.0, 0.0, 0.0005],
    ] {
        let cam = support::camera::<f64>([250.0, 250.0, 163.0, 117.0], d);
        let zero = cam.optimal_new_intrinsics(size, 0.0, size).unwrap();
        assert!(
            zero.valid_roi.width >= 300 && zero.valid_roi.height >= 220,
            "{zero:?}"
        );
        assert!(
            roi_samples_inside(&cam, size, &zero.intrinsics, zero.valid_roi),
            "{d:?}: {zero:?}"
        );
        // alpha = 1: the undistorted image of every source pixel lands in the new image.
        let one = cam
            .optimal_new_intrinsics(size, 1.0, size)
            .unwrap()
            .intrinsics;
        for p in [
            (0.0, 0.0),
            (319.0, 0.0),
            (0.0, 239.0),
            (319.0, 239.0),
            (0.0, 117.0),
            (163.0, 0.0),
        ] {
            let ideal = cam
                .undistort_pixel(DVec2::new(p.0, p.1), &Criteria::default())
                .unwrap()
                .point;
            let n = cam.to_normalized(ideal);
            let q = DVec2::new(one.fx * n.x + one.cx, one.fy * n.y + one.cy);
            assert!(
                q.x >= -0.5 && q.y >= -0.5 && q.x <= 319.5 && q.y <= 239.5,
                "{d:?}: {p:?} -> {q}"
            );
        }
    }
}

#[test]
fn a_camera_that_folds_inside_the_image_still_gets_a_sensible_new_camera() {
    // k1 = -0.4 at f = 500 folds before the corners of 640×480: OpenCV's rectangles come from
    // garbage there (issues 7332, 22711, 24923).
    let size = ImageSize::new(640, 480).unwrap();
    let cam = support::camera::<f64>([500.0, 500.0, 319.5, 239.5], [-0.4, 0.0, 0.0, 0.0, 0.0]);
    assert!(!cam.image_in_domain(size));
    for alpha in [0.0, 0.5, 1.0] {
        let new = cam.optimal_new_intrinsics(size, alpha, size).unwrap();
        let k = new.intrinsics;
        assert!(
            k.fx.is_finite() && k.fx > 100.0 && k.fx < 2000.0,
            "alpha {alpha}: {new:?}"
        );
        assert!(
            (k.cx - 319.5).abs() < 1.0 && (k.cy - 239.5).abs() < 1.0,
            "alpha {alpha}: {new:?}"
        );
        assert!(
            new.valid_roi.width > 100 && new.valid_roi.height > 100,
            "alpha {alpha}: {new:?}"
        );
        assert!(
            roi_samples_inside(&cam, size, &k, new.valid_roi),
            "alpha {alpha}: {new:?}"
        );
    }
    assert!(matches!(
        cam.optimal_new_intrinsics(size, 1.5, size),
        Err(Error::InvalidArgument { name: "alpha", .. })
    ));
    assert!(matches!(
        cam.optimal_new_intrinsics(size, f64::NAN, size),
        Err(Error::InvalidArgument { name: "alpha", .. })
    ));
}
