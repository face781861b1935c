//! Point batches: distort and undistort, in f64 and f32.

use brown_conrady::glam::{DVec2, Vec2};
use brown_conrady::{Camera, Criteria, Real};

use crate::guard::{boundary, checked_bytes, ensure_disjoint, input, Failure};
use crate::{bc_camera, bc_status};

// The C side passes interleaved x, y scalars; they are read as glam's 2-vectors, which must
// therefore be exactly two scalars with the scalar's alignment.
const _: () = assert!(size_of::<DVec2>() == 16 && align_of::<DVec2>() == align_of::<f64>());
const _: () = assert!(size_of::<Vec2>() == 8 && align_of::<Vec2>() == align_of::<f32>());

/// Where a batch's input and output live: the same buffer, or two disjoint ones.
enum Points<'a, V> {
    InPlace(&'a mut [V]),
    Separate(&'a [V], &'a mut [V]),
}

/// Views `n` interleaved points at `xy_in` and `xy_out`.
///
/// # Safety
/// Non-null pointers must point to `2·n` readable (and, for `xy_out`, writable) scalars.
unsafe fn points<'a, T: Real>(
    xy_in: *const T,
    xy_out: *mut T,
    n: usize,
) -> Result<Points<'a, T::Vec2>, Failure> {
    crate::guard::check_pointer(xy_in, "xy_in")?;
    crate::guard::check_pointer(xy_out as *const T, "xy_out")?;
    let bytes = checked_bytes::<T::Vec2>(n, "n")?;
    let (a, b) = (xy_in as usize, xy_out as usize);
    if a == b {
        // SAFETY: caller guarantees 2·n writable scalars; aligned and non-null (checked),
        // and the size fits isize (checked). It is the only live reference to them.
        let all = unsafe { core::slice::from_raw_parts_mut(xy_out.cast::<T::Vec2>(), n) };
        return Ok(Points::InPlace(all));
    }
    ensure_disjoint(
        (a, bytes),
        (b, bytes),
        "xy_in and xy_out (not the same buffer)",
    )?;
    // SAFETY: as above, and the two ranges are disjoint (checked), so the shared and the
    // mutable slice do not alias.
    let (input, output) = unsafe {
        (
            core::slice::from_raw_parts(xy_in.cast::<T::Vec2>(), n),
            core::slice::from_raw_parts_mut(xy_out.cast::<T::Vec2>(), n),
        )
    };
    Ok(Points::Separate(input, output))
}

/// The body of every point batch: a validated camera in precision `T`, `n = 0` as a no-op,
/// then `apply` on the viewed points.
///
/// # Safety
/// As the exported functions.
unsafe fn batch<T: Real>(
    cam: *const bc_camera,
    xy_in: *const T,
    xy_out: *mut T,
    n: usize,
    apply: impl FnOnce(&Camera<T>, Points<'_, T::Vec2>) -> Result<(), Failure>,
) -> bc_status {
    boundary(|| {
        let camera = input!(cam).to_camera()?.convert::<T>()?;
        if n == 0 {
            return Ok(());
        }
        // SAFETY: forwarded from the caller's contract.
        let points = unsafe { points::<T>(xy_in, xy_out, n)? };
        apply(&camera, points)
    })
}

/// Shared body of `bc_distort_points` and its f32 twin.
///
/// # Safety
/// As the exported functions.
unsafe fn distort<T: Real>(
    cam: *const bc_camera,
    xy_in: *const T,
    xy_out: *mut T,
    n: usize,
) -> bc_status {
    // SAFETY: forwarded from the caller's contract.
    unsafe {
        batch(cam, xy_in, xy_out, n, |camera, points| match points {
            Points::InPlace(all) => Ok(camera.distort_pixels_in_place(all)?),
            Points::Separate(input, output) => Ok(camera.distort_pixels(input, output)?),
        })
    }
}

/// Shared body of `bc_undistort_points` and its f32 twin.
///
/// # Safety
/// As the exported functions.
unsafe fn undistort<T: Real>(
    cam: *const bc_camera,
    xy_in: *const T,
    xy_out: *mut T,
    n: usize,
) -> bc_status {
    let criteria = Criteria::default();
    // SAFETY: forwarded from the caller's contract.
    unsafe {
        batch(cam, xy_in, xy_out, n, |camera, points| {
            let report = match points {
                Points::InPlace(all) => camera.undistort_pixels_in_place(all, &criteria),
                Points::Separate(input, output) => {
                    camera.undistort_pixels(input, output, &criteria)?
                }
            };
            Ok(report.status()?)
        })
    }
}

/// Distorts `n` ideal (undistorted) pixels into distorted pixels. `xy_in` and `xy_out` hold
/// `2·n` values, x and y interleaved; they may be the same buffer (but not partly overlap).
/// `n = 0` does nothing and returns `BC_OK` (the point pointers may then be NULL).
///
/// Returns `BC_INVALID_ARGUMENT` for an invalid camera (NaN or infinite values, focal
/// lengths not above zero) or when a point is NaN or infinite (every point is still
/// written; those as NaN or infinity).
///
/// # Safety
/// `cam` points to a `bc_camera`; `xy_in` to `2·n` readable and `xy_out` to `2·n` writable
/// doubles.
#[no_mangle]
pub unsafe extern "C" fn bc_distort_points(
    cam: *const bc_camera,
    xy_in: *const f64,
    xy_out: *mut f64,
    n: usize,
) -> bc_status {
    // SAFETY: the caller's contract is the same.
    unsafe { distort(cam, xy_in, xy_out, n) }
}

/// [`bc_distort_points`] in single precision (the camera is converted to float).
///
/// # Safety
/// As [`bc_distort_points`], with floats.
#[no_mangle]
pub unsafe extern "C" fn bc_distort_points_f32(
    cam: *const bc_camera,
    xy_in: *const f32,
    xy_out: *mut f32,
    n: usize,
) -> bc_status {
    // SAFETY: the caller's contract is the same.
    unsafe { distort(cam, xy_in, xy_out, n) }
}

/// Undistorts `n` distorted pixels into ideal pixels, the inverse of [`bc_distort_points`],
/// by damped Newton to 1e-12 px. Buffers as for [`bc_distort_points`].
///
/// A point that cannot be inverted is written as NaN, NaN and the call returns
/// `BC_OUT_OF_DOMAIN` (outside the valid domain) or `BC_NOT_CONVERGED`; a NaN or infinite
/// point gives `BC_INVALID_ARGUMENT` (which wins). All other points are still written.
///
/// # Safety
/// As [`bc_distort_points`].
#[no_mangle]
pub unsafe extern "C" fn bc_undistort_points(
    cam: *const bc_camera,
    xy_in: *const f64,
    xy_out: *mut f64,
    n: usize,
) -> bc_status {
    // SAFETY: the caller's contract is the same.
    unsafe { undistort(cam, xy_in, xy_out, n) }
}

/// [`bc_undistort_points`] in single precision, to 1e-4 px.
///
/// # Safety
/// As [`bc_distort_points`], with floats.
#[no_mangle]
pub unsafe extern "C" fn bc_undistort_points_f32(
    cam: *const bc_camera,
    xy_in: *const f32,
    xy_out: *mut f32,
    n: usize,
) -> bc_status {
    // SAFETY: the caller's contract is the same.
    unsafe { undistort(cam, xy_in, xy_out, n) }
}
