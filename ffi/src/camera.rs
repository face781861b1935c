//! Building and inspecting cameras.

use brown_conrady::{Camera, ImageSize};

use crate::guard::{boundary, input, output};
use crate::{bc_camera, bc_status};

/// A distortion-free camera from its horizontal field of view:
/// `fx = fy = (width / 2) / tan(hfov / 2)`, principal point `(cx, cy)`.
///
/// Returns `BC_INVALID_ARGUMENT` when `hfov_deg` is not inside (0, 180), a size is zero or
/// a value is not finite; `out` is written only on success.
///
/// # Safety
/// `out` points to a writable `bc_camera`.
#[no_mangle]
pub unsafe extern "C" fn bc_camera_from_hfov(
    hfov_deg: f64,
    width: u32,
    height: u32,
    cx: f64,
    cy: f64,
    out: *mut bc_camera,
) -> bc_status {
    boundary(|| {
        let out = output!(out);
        let size = ImageSize::new(width, height)?;
        let camera = Camera::from_hfov(hfov_deg, size, cx, cy)?;
        *out = bc_camera::from_camera(&camera);
        Ok(())
    })
}

/// The horizontal field of view in degrees of `cam` for an image `width` pixels wide.
///
/// # Safety
/// `cam` points to a `bc_camera`; `hfov_deg` to a writable double.
#[no_mangle]
pub unsafe extern "C" fn bc_camera_hfov(
    cam: *const bc_camera,
    width: u32,
    hfov_deg: *mut f64,
) -> bc_status {
    boundary(|| {
        let camera = input!(cam).to_camera()?;
        let out = output!(hfov_deg);
        ImageSize::new(width, 1)?;
        *out = camera.hfov_deg(width);
        Ok(())
    })
}

/// Checks a camera: `BC_OK`, or `BC_INVALID_ARGUMENT` when a value is NaN or infinite or a
/// focal length is not above zero (then `bc_last_error_message` names the field).
///
/// # Safety
/// `cam` points to a `bc_camera`.
#[no_mangle]
pub unsafe extern "C" fn bc_camera_validate(cam: *const bc_camera) -> bc_status {
    boundary(|| {
        input!(cam).to_camera()?;
        Ok(())
    })
}

/// The fold radius: the normalized radius up to which the radial distortion is invertible,
/// `INFINITY` when it is unbounded.
///
/// # Safety
/// `cam` points to a `bc_camera`; `r_max` to a writable double.
#[no_mangle]
pub unsafe extern "C" fn bc_fold_radius(cam: *const bc_camera, r_max: *mut f64) -> bc_status {
    boundary(|| {
        let camera = input!(cam).to_camera()?;
        let out = output!(r_max);
        *out = camera.distortion().fold_radius();
        Ok(())
    })
}

/// The radius, normalized, of the disk around the principal point on which the model is
/// provably one-to-one (the valid domain): the fold radius when `p1 = p2 = 0`, slightly
/// inside it otherwise; `INFINITY` when unbounded.
///
/// # Safety
/// `cam` points to a `bc_camera`; `r_valid` to a writable double.
#[no_mangle]
pub unsafe extern "C" fn bc_valid_radius(cam: *const bc_camera, r_valid: *mut f64) -> bc_status {
    boundary(|| {
        let camera = input!(cam).to_camera()?;
        let out = output!(r_valid);
        *out = camera.distortion().valid_radius();
        Ok(())
    })
}

/// Whether the ideal pixel `(u, v)` lies in the valid domain (inside [`bc_valid_radius`],
/// with a positive Jacobian determinant).
///
/// # Safety
/// `cam` points to a `bc_camera`; `valid` to a writable bool.
#[no_mangle]
pub unsafe extern "C" fn bc_is_valid_pixel(
    cam: *const bc_camera,
    u: f64,
    v: f64,
    valid: *mut bool,
) -> bc_status {
    boundary(|| {
        let camera = input!(cam).to_camera()?;
        let out = output!(valid);
        *out = camera.is_valid_pixel(brown_conrady::glam::DVec2::new(u, v));
        Ok(())
    })
}

/// Whether every pixel of a distorted `width × height` image can be undistorted.
///
/// # Safety
/// `cam` points to a `bc_camera`; `inside` to a writable bool.
#[no_mangle]
pub unsafe extern "C" fn bc_image_in_domain(
    cam: *const bc_camera,
    width: u32,
    height: u32,
    inside: *mut bool,
) -> bc_status {
    boundary(|| {
        let camera = input!(cam).to_camera()?;
        let out = output!(inside);
        let size = ImageSize::new(width, height)?;
        *out = camera.image_in_domain(size);
        Ok(())
    })
}
