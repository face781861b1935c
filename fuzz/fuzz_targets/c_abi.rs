//! The C entry points never panic (BC_PANIC) on any camera, points or arguments.
#![no_main]

use brown_conrady_ffi::*;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if data.len() < 4 + 8 * 10 {
        return;
    }
    let v: Vec<f64> = data[4..]
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
        .collect();
    let mut cam = bc_camera {
        fx: v[0],
        fy: v[1],
        cx: v[2],
        cy: v[3],
        k1: v[4],
        k2: v[5],
        k3: v[6],
        p1: v[7],
        p2: v[8],
    };
    let mut points: Vec<f64> = v[9..].to_vec();
    points.truncate(points.len() & !1);
    let n = points.len() / 2;
    let (w, h) = (u32::from(data[0]) * 8, u32::from(data[1]) * 8);
    let which = u32::from(data[2]) % 7;
    let not_panic = |s: bc_status| assert_ne!(s, bc_status::BC_PANIC);
    let mut out = vec![0.0; points.len()];
    let mut lo = 0.0;
    let mut hi = 0.0;
    let mut scale = 0.0;
    let mut flag = false;
    let singles: Vec<f32> = points.iter().map(|&p| p as f32).collect();
    let mut out32 = vec![0.0f32; singles.len()];
    // SAFETY: every pointer refers to a live local of the stated length.
    unsafe {
        not_panic(bc_distort_points(
            &cam,
            points.as_ptr(),
            out.as_mut_ptr(),
            n,
        ));
        not_panic(bc_undistort_points(
            &cam,
            points.as_ptr(),
            out.as_mut_ptr(),
            n,
        ));
        not_panic(bc_undistort_points(&cam, out.as_ptr(), out.as_mut_ptr(), n));
        not_panic(bc_distort_points_f32(
            &cam,
            singles.as_ptr(),
            out32.as_mut_ptr(),
            n,
        ));
        not_panic(bc_undistort_points_f32(
            &cam,
            singles.as_ptr(),
            out32.as_mut_ptr(),
            n,
        ));
        not_panic(bc_coefficient_interval(
            &cam, w, h, which, v[9], &mut lo, &mut hi,
        ));
        not_panic(bc_image_in_domain(&cam, w % 97, h % 97, &mut flag));
        not_panic(bc_focal_scale_without_black_pixels(
            &cam,
            w % 97,
            h % 97,
            &mut scale,
        ));
        not_panic(bc_camera_from_hfov(v[0], w, h, v[2], v[3], &mut cam));
        not_panic(bc_sample_distortion(
            &mut cam,
            w % 97,
            h % 97,
            v[9],
            u64::from(data[3]),
        ));
    }
});
