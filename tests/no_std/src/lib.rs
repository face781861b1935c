//! Firmware-style use of the core: f32, no std, no allocation.
#![no_std]

use brown_conrady::glam::Vec2;
use brown_conrady::{Camera, Criteria, Distortion, Intrinsics};

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    loop {}
}

/// Undistorts `n` interleaved points in place; returns the number that failed, or -1.
///
/// # Safety
/// `xy` points to `2·n` writable, aligned floats.
#[no_mangle]
pub unsafe extern "C" fn firmware_undistort(xy: *mut f32, n: usize) -> i32 {
    let camera = match Camera::<f32>::new(
        Intrinsics {
            fx: 800.0,
            fy: 800.0,
            cx: 640.0,
            cy: 360.0,
        },
        Distortion {
            k1: -0.12,
            k2: 0.02,
            ..Distortion::NONE
        },
    ) {
        Ok(c) => c,
        Err(_) => return -1,
    };
    // SAFETY: guaranteed by the caller.
    let points = unsafe { core::slice::from_raw_parts_mut(xy.cast::<Vec2>(), n) };
    let report = camera.undistort_pixels_in_place(points, &Criteria::default());
    (report.invalid + report.out_of_domain + report.not_converged) as i32
}
