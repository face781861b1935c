//! Dense maps against OpenCV's `initUndistortRectifyMap` (data: tests/golden/make_maps.py).

mod support;

use brown_conrady::glam::DVec2;
use brown_conrady::maps::OutputCamera;
use brown_conrady::{Camera, Distortion, Error, ImageSize, Intrinsics};

const W: u32 = 1920;
const H: u32 = 1080;

struct Golden {
    camera: Camera<f64>,
    output: OutputCamera<f64>,
}

fn cameras() -> Vec<Golden> {
    include_str!("golden/maps_cameras.csv")
        .lines()
        .skip(1)
        .map(|line| {
            let v: Vec<f64> = line
                .split(',')
                .map(|s| s.parse().expect("number"))
                .collect();
            let camera =
                support::camera::<f64>([v[1], v[2], v[3], v[4]], [v[5], v[6], v[7], v[8], v[9]]);
            let intrinsics = Intrinsics {
                fx: v[10],
                fy: v[11],
                cx: v[12],
                cy: v[13],
            };
            let r = &v[14..23];
            let rotation = [[r[0], r[1], r[2]], [r[3], r[4], r[5]], [r[6], r[7], r[8]]];
            Golden {
                camera,
                output: OutputCamera {
                    intrinsics,
                    rotation,
                },
            }
        })
        .collect()
}

/// `(camera id, u, v, map_x, map_y, x, y, frac)`: one sample of OpenCV's float and
/// fixed-point maps.
type Sample = (usize, usize, usize, f32, f32, i16, i16, u16);

fn samples() -> Vec<Sample> {
    include_str!("golden/maps.csv")
        .lines()
        .skip(1)
        .map(|line| {
            let f: Vec<&str> = line.split(',').collect();
            (
                f[0].parse().unwrap(),
                f[1].parse().unwrap(),
                f[2].parse().unwrap(),
                f[3].parse().unwrap(),
                f[4].parse().unwrap(),
                f[5].parse().unwrap(),
                f[6].parse().unwrap(),
                f[7].parse().unwrap(),
            )
        })
        .collect()
}

/// Checks float maps (one `(map_x, map_y)` per golden camera) against OpenCV's at every
/// sample, to 1e-3 px; returns the worst difference.
fn assert_float_maps_match_opencv(maps: &[(Vec<f32>, Vec<f32>)]) -> f32 {
    let mut worst = 0f32;
    for (id, u, v, ox, oy, ..) in samples() {
        let (mx, my) = &maps[id];
        let i = v * W as usize + u;
        let err = (mx[i] - ox).abs().max((my[i] - oy).abs());
        worst = worst.max(err);
        assert!(
            err <= 1e-3,
            "camera {id} at ({u}, {v}): ours ({}, {}), OpenCV ({ox}, {oy})",
            mx[i],
            my[i]
        );
    }
    worst
}

#[test]
fn float_and_fixed_maps_match_opencv() {
    let size = ImageSize::new(W, H).unwrap();
    let n = size.pixel_count();
    let cams = cameras();
    assert_eq!(cams.len(), 3);
    let (mut floats, mut fixed) = (Vec::new(), Vec::new());
    for g in &cams {
        let (mut mx, mut my) = (vec![0f32; n], vec![0f32; n]);
        g.camera
            .undistort_map(&g.output, size, &mut mx, &mut my)
            .unwrap();
        let (mut xy, mut frac) = (vec![0i16; 2 * n], vec![0u16; n]);
        g.camera
            .undistort_map_fixed(&g.output, size, &mut xy, &mut frac)
            .unwrap();
        floats.push((mx, my));
        fixed.push((xy, frac));
    }
    let worst = assert_float_maps_match_opencv(&floats);
    let (mut checked, mut ties) = (0, 0);
    for (id, u, v, _, _, fx, fy, ff) in samples() {
        let (xy, frac) = &fixed[id];
        let i = v * W as usize + u;
        if (xy[2 * i], xy[2 * i + 1], frac[i]) != (fx, fy, ff) {
            // Only a rounding tie may differ: by one step of 1/32 px in one coordinate.
            let ours = |x: i16, f: u16| 32 * i32::from(x) + i32::from(f & 31);
            let theirs_u = ours(fx, ff);
            let ours_u = ours(xy[2 * i], frac[i]);
            let ours_v = 32 * i32::from(xy[2 * i + 1]) + i32::from(frac[i] >> 5);
            let theirs_v = 32 * i32::from(fy) + i32::from(ff >> 5);
            assert!(
                (ours_u - theirs_u).abs() + (ours_v - theirs_v).abs() <= 1,
                "camera {id} at ({u}, {v})"
            );
            ties += 1;
        }
        checked += 1;
    }
    assert!(
        checked > 3000 && ties * 1000 <= checked,
        "{ties} of {checked} fixed-point samples differ"
    );
    eprintln!("{checked} samples, worst float difference {worst:e} px, {ties} fixed-point ties");
}

#[test]
fn the_f32_camera_map_also_matches_opencv_to_1e_3_px() {
    let size = ImageSize::new(W, H).unwrap();
    let n = size.pixel_count();
    let cams = cameras();
    let mut maps = Vec::new();
    for g in &cams {
        let cam32 = g.camera.convert::<f32>().unwrap();
        let k = g.output.intrinsics;
        let out32 = OutputCamera {
            intrinsics: Intrinsics {
                fx: k.fx as f32,
                fy: k.fy as f32,
                cx: k.cx as f32,
                cy: k.cy as f32,
            },
            rotation: g.output.rotation.map(|r| r.map(|v| v as f32)),
        };
        let (mut mx, mut my) = (vec![0f32; n], vec![0f32; n]);
        cam32.undistort_map(&out32, size, &mut mx, &mut my).unwrap();
        maps.push((mx, my));
    }
    let worst = assert_float_maps_match_opencv(&maps);
    eprintln!("f32 camera: worst difference {worst:e} px");
}

#[test]
fn fixed_maps_agree_with_the_float_map_and_the_32_bit_twin() {
    let size = ImageSize::new(160, 90).unwrap();
    let cam = support::camera::<f64>([120.0, 120.0, 79.5, 44.5], [-0.2, 0.05, 0.0, 0.001, -0.001]);
    let out = OutputCamera::same_as(&cam);
    let n = size.pixel_count();
    let (mut mx, mut my) = (vec![0f32; n], vec![0f32; n]);
    cam.undistort_map(&out, size, &mut mx, &mut my).unwrap();
    let (mut xy, mut frac) = (vec![0i16; 2 * n], vec![0u16; n]);
    cam.undistort_map_fixed(&out, size, &mut xy, &mut frac)
        .unwrap();
    let (mut xy32, mut frac32) = (vec![0i32; 2 * n], vec![0u16; n]);
    cam.undistort_map_fixed32(&out, size, &mut xy32, &mut frac32)
        .unwrap();
    for i in 0..n {
        let u = f32::from(xy[2 * i]) + f32::from(frac[i] & 31) / 32.0;
        let v = f32::from(xy[2 * i + 1]) + f32::from(frac[i] >> 5) / 32.0;
        assert!(
            (u - mx[i]).abs() <= 1.0 / 64.0 + 1e-4 && (v - my[i]).abs() <= 1.0 / 64.0 + 1e-4,
            "{i}"
        );
        assert_eq!(
            (i32::from(xy[2 * i]), i32::from(xy[2 * i + 1]), frac[i]),
            (xy32[2 * i], xy32[2 * i + 1], frac32[i])
        );
    }
    // Beyond 32767 px only the 32-bit form keeps the coordinates.
    let wide = support::camera::<f64>([30000.0, 30000.0, 40000.0, 10.0], [0.0; 5]);
    let big = ImageSize::new(40001, 1).unwrap();
    let (mut xy, mut frac) = (vec![0i16; 2 * 40001], vec![0u16; 40001]);
    wide.undistort_map_fixed(&OutputCamera::same_as(&wide), big, &mut xy, &mut frac)
        .unwrap();
    assert_eq!(xy[2 * 40000], i16::MAX, "16-bit saturates");
    let (mut xy32, mut frac32) = (vec![0i32; 2 * 40001], vec![0u16; 40001]);
    wide.undistort_map_fixed32(&OutputCamera::same_as(&wide), big, &mut xy32, &mut frac32)
        .unwrap();
    assert_eq!(xy32[2 * 40000], 40000);
}

#[test]
fn distort_map_inverts_the_undistort_map() {
    let size = ImageSize::new(320, 240).unwrap();
    let cam = support::camera::<f64>(
        [260.0, 260.0, 159.5, 119.5],
        [-0.25, 0.06, 0.0, 0.0008, -0.0005],
    );
    let pinhole = OutputCamera::new(Intrinsics {
        fx: 230.0,
        fy: 230.0,
        cx: 160.0,
        cy: 120.0,
    });
    let n = size.pixel_count();
    let (mut dx, mut dy) = (vec![0f32; n], vec![0f32; n]);
    let report = cam.distort_map(&pinhole, size, &mut dx, &mut dy).unwrap();
    assert_eq!(report.status(), Ok(()));
    // Each distorted pixel samples the pinhole point whose distorted image is that pixel.
    for (i, (&sx, &sy)) in dx.iter().zip(&dy).enumerate() {
        let (u, v) = ((i % 320) as f64, (i / 320) as f64);
        let x = DVec2::new(
            (f64::from(sx) - 160.0) / 230.0,
            (f64::from(sy) - 120.0) / 230.0,
        );
        let back = cam.to_pixel(cam.distort_normalized(x));
        assert!(
            (back - DVec2::new(u, v)).length() < 2e-3,
            "pixel ({u}, {v}) -> {back}"
        );
    }
    // A camera that folds inside the image reports the pixels it cannot undistort.
    let folded = support::camera::<f64>([200.0, 200.0, 159.5, 119.5], [-0.4, 0.0, 0.0, 0.0, 0.0]);
    let report = folded
        .distort_map(&pinhole, size, &mut dx, &mut dy)
        .unwrap();
    assert!(report.out_of_domain > 0 && dx.iter().any(|v| v.is_nan()));
    assert_eq!(report.status(), Err(Error::OutOfDomain));
}

#[test]
fn maps_check_their_buffers_and_output_camera() {
    let size = ImageSize::new(64, 48).unwrap();
    let cam = Camera::new(
        Intrinsics {
            fx: 50.0,
            fy: 50.0,
            cx: 32.0,
            cy: 24.0,
        },
        Distortion::NONE,
    )
    .unwrap();
    let out = OutputCamera::same_as(&cam);
    let (mut mx, mut my) = (vec![0f32; 64 * 48], vec![0f32; 64 * 48 - 1]);
    assert_eq!(
        cam.undistort_map(&out, size, &mut mx, &mut my),
        Err(Error::BufferTooSmall {
            needed: 64 * 48,
            actual: 64 * 48 - 1
        })
    );
    let mut my = vec![0f32; 64 * 48];
    let bad = OutputCamera::new(Intrinsics {
        fx: 0.0,
        ..*cam.intrinsics()
    });
    assert!(matches!(
        cam.undistort_map(&bad, size, &mut mx, &mut my),
        Err(Error::InvalidArgument { name: "new_fx", .. })
    ));
    let singular = OutputCamera {
        rotation: [[0.0; 3]; 3],
        ..out
    };
    assert!(matches!(
        cam.undistort_map(&singular, size, &mut mx, &mut my),
        Err(Error::InvalidArgument {
            name: "rotation",
            ..
        })
    ));
    let nan = OutputCamera {
        rotation: [[f64::NAN; 3]; 3],
        ..out
    };
    assert!(matches!(
        cam.undistort_map(&nan, size, &mut mx, &mut my),
        Err(Error::InvalidArgument {
            name: "rotation",
            ..
        })
    ));
    // The identity camera maps every pixel onto itself.
    cam.undistort_map(&out, size, &mut mx, &mut my).unwrap();
    assert!(mx.iter().enumerate().all(|(i, &x)| x == (i % 64) as f32));
    assert!(my.iter().enumerate().all(|(i, &y)| y == (i / 64) as f32));
}
