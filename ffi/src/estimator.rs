//! Single-image calibration (feature `onnx`): an opaque estimator handle.

use std::ffi::{c_char, CStr};

use brown_conrady::estimator::Estimator;

use crate::guard::{boundary, output, photo, slice_mut, Failure};
use crate::refine::{options_or_default, write_report};
use crate::{bc_camera, bc_refine_options, bc_refine_report, bc_status};

/// A loaded network (opaque). One estimator may be used from many threads at once.
pub struct bc_estimator {
    inner: Estimator,
}

/// Loads the network at `model_path` (an ONNX file written by `training/train.py`), or the
/// model built into the library when `model_path` is NULL, into `*out`. Free it with
/// `bc_estimator_free`. On failure `*out` is left untouched: `BC_INVALID_ARGUMENT` for a
/// path that is not UTF-8 or cannot be read, `BC_INVALID_MODEL` for a corrupt file or one
/// whose inputs, outputs or metadata do not fit.
///
/// # Safety
/// `model_path` is NULL or a NUL-terminated string; `out` points to writable storage for
/// a pointer.
///
/// # Thread safety
/// Reentrant: estimators may be loaded on several threads at once.
#[no_mangle]
pub unsafe extern "C" fn bc_estimator_new(
    model_path: *const c_char,
    out: *mut *mut bc_estimator,
) -> bc_status {
    boundary(|| {
        let out = output!(out);
        let estimator = if model_path.is_null() {
            Estimator::shipped()?
        } else {
            // SAFETY: non-null, and the caller passes a NUL-terminated string.
            let path = unsafe { CStr::from_ptr(model_path) }
                .to_str()
                .map_err(|_| Failure::invalid("model_path is not UTF-8".to_owned()))?;
            Estimator::from_path(path)?
        };
        *out = Box::into_raw(Box::new(bc_estimator { inner: estimator }));
        Ok(())
    })
}

/// Predicts the camera of an 8-bit photo of `width × height` pixels with `channels` 1
/// (gray), 3 (RGB) or 4 (RGBA) interleaved samples, rows `stride` bytes apart, into
/// `*out` (fx = fy; principal point in pixels). Nothing is written on failure.
///
/// # Safety
/// `est` comes from `bc_estimator_new` and is not freed; `pixels` points to at least
/// `(height - 1) · stride + width · channels` bytes; `out` to a writable `bc_camera`.
///
/// # Thread safety
/// Reentrant; one estimator may serve calls on many threads at once (it is
/// read-only once loaded).
#[no_mangle]
pub unsafe extern "C" fn bc_estimator_estimate_u8(
    est: *const bc_estimator,
    pixels: *const u8,
    width: u32,
    height: u32,
    stride: usize,
    channels: u32,
    out: *mut bc_camera,
) -> bc_status {
    // SAFETY: the caller's contract is this function's; no sigma is asked for.
    unsafe {
        bc_estimator_estimate_sigma_u8(
            est,
            pixels,
            width,
            height,
            stride,
            channels,
            out,
            core::ptr::null_mut(),
        )
    }
}

/// Predicts the camera of an 8-bit photo as `bc_estimator_estimate_u8` does into `*out`,
/// and the network's standard deviation of each of its eight parameters into `sigma[0..8]`
/// (may be NULL): H-FOV in radians, k1, k2, k3, p1, p2, then cx / width and cy / height.
/// Models without an uncertainty output (`bc_estimator_has_uncertainty` is 0) write NaN
/// there: the model does not say. Nothing is written on failure.
///
/// # Safety
/// As `bc_estimator_estimate_u8`; `sigma` is NULL or points to 8 writable doubles.
///
/// # Thread safety
/// Reentrant; one estimator may serve calls on many threads at once (it is
/// read-only once loaded).
#[no_mangle]
pub unsafe extern "C" fn bc_estimator_estimate_sigma_u8(
    est: *const bc_estimator,
    pixels: *const u8,
    width: u32,
    height: u32,
    stride: usize,
    channels: u32,
    out: *mut bc_camera,
    sigma: *mut f64,
) -> bc_status {
    boundary(|| {
        crate::guard::check_pointer(est, "est")?;
        // SAFETY: non-null and aligned (checked); the caller passes a live estimator.
        let estimator = unsafe { &(*est).inner };
        let out = output!(out);
        let sigma = if sigma.is_null() {
            None
        } else {
            // SAFETY: the caller's contract: 8 writable doubles at `sigma`.
            Some(unsafe { slice_mut(sigma, 8, "sigma")? })
        };
        // SAFETY: the caller's contract: the photo's bytes at `pixels`.
        let data = unsafe { photo(pixels, width, height, stride, channels)? };
        let estimate = estimator.estimate_u8(data, width, height, stride, channels)?;
        *out = bc_camera::from_camera(&estimate.camera);
        if let Some(sigma) = sigma {
            sigma.copy_from_slice(&estimate.sigma.unwrap_or([f64::NAN; 8]));
        }
        Ok(())
    })
}

/// Predicts the camera of an 8-bit photo as `bc_estimator_estimate_u8` does into `*out`,
/// and the error to expect of its distortion at the image corners into `*expected_error`
/// (may be NULL), as a fraction of the width (the unit of the refinement report's
/// `expected_error`): the lens head's standard deviation of the corner displacement,
/// widened to hold for re-imaged photographs (`models/README.md`). An
/// estimator without a lens head (`bc_estimator_has_lens_head` is 0) writes NaN there.
/// Nothing is written on failure.
///
/// # Safety
/// As `bc_estimator_estimate_u8`; `expected_error` is NULL or points to a writable double.
///
/// # Thread safety
/// Reentrant; one estimator may serve calls on many threads at once (it is
/// read-only once loaded).
#[no_mangle]
pub unsafe extern "C" fn bc_estimator_estimate_error_u8(
    est: *const bc_estimator,
    pixels: *const u8,
    width: u32,
    height: u32,
    stride: usize,
    channels: u32,
    out: *mut bc_camera,
    expected_error: *mut f64,
) -> bc_status {
    boundary(|| {
        crate::guard::check_pointer(est, "est")?;
        // SAFETY: non-null and aligned (checked); the caller passes a live estimator.
        let estimator = unsafe { &(*est).inner };
        let out = output!(out);
        if !expected_error.is_null() {
            crate::guard::check_pointer(expected_error, "expected_error")?;
        }
        // SAFETY: the caller's contract: the photo's bytes at `pixels`.
        let data = unsafe { photo(pixels, width, height, stride, channels)? };
        let estimate = estimator.estimate_u8(data, width, height, stride, channels)?;
        *out = bc_camera::from_camera(&estimate.camera);
        if !expected_error.is_null() {
            // SAFETY: non-null and aligned (checked); the caller's contract: writable.
            unsafe { *expected_error = estimate.expected_error.unwrap_or(f64::NAN) };
        }
        Ok(())
    })
}

/// 1 when the estimator reads the photo's lines through a lens head (the built-in model
/// does: `bc_estimator_new` with a NULL path), which gives k1-k3 and an expected error;
/// 0 when it does not or `est` is NULL.
///
/// # Safety
/// `est` is NULL or comes from `bc_estimator_new` and is not freed.
///
/// # Thread safety
/// Reentrant; one estimator may serve calls on many threads at once (it is
/// read-only once loaded).
#[no_mangle]
pub unsafe extern "C" fn bc_estimator_has_lens_head(est: *const bc_estimator) -> i32 {
    if crate::guard::check_pointer(est, "est").is_err() {
        return 0;
    }
    // SAFETY: non-null and aligned (checked); the caller passes a live estimator.
    i32::from(unsafe { (*est).inner.has_lens_head() })
}

/// 1 when the estimator's model predicts its own uncertainty (a second output `sigma`),
/// 0 when it does not or `est` is NULL.
///
/// # Safety
/// `est` is NULL or comes from `bc_estimator_new` and is not freed.
///
/// # Thread safety
/// Reentrant; one estimator may serve calls on many threads at once (it is
/// read-only once loaded).
#[no_mangle]
pub unsafe extern "C" fn bc_estimator_has_uncertainty(est: *const bc_estimator) -> i32 {
    if crate::guard::check_pointer(est, "est").is_err() {
        return 0;
    }
    // SAFETY: non-null and aligned (checked); the caller passes a live estimator.
    i32::from(unsafe { (*est).inner.info().uncertainty })
}

/// Predicts the camera of an 8-bit photo as `bc_estimator_estimate_u8` does, then refines
/// the prediction with the photo's straight lines (`bc_refine_u8`), into `*out`. `options`
/// NULL means the defaults; `report` may be NULL, and otherwise also receives the
/// network's own camera (`first_estimate`). Where the lines do not suffice `*out` is the
/// network's camera and the report says why. Nothing is written on failure.
///
/// # Safety
/// As `bc_estimator_estimate_u8`; `options` is NULL or points to a `bc_refine_options`;
/// `report` is NULL or points to a writable `bc_refine_report`.
///
/// # Thread safety
/// Reentrant; one estimator may serve calls on many threads at once (it is
/// read-only once loaded).
#[no_mangle]
pub unsafe extern "C" fn bc_estimator_estimate_refined_u8(
    est: *const bc_estimator,
    pixels: *const u8,
    width: u32,
    height: u32,
    stride: usize,
    channels: u32,
    options: *const bc_refine_options,
    out: *mut bc_camera,
    report: *mut bc_refine_report,
) -> bc_status {
    boundary(|| {
        crate::guard::check_pointer(est, "est")?;
        // SAFETY: non-null and aligned (checked); the caller passes a live estimator.
        let estimator = unsafe { &(*est).inner };
        // SAFETY: the caller's contract.
        let options = unsafe { options_or_default(options)? };
        let out = output!(out);
        // SAFETY: the caller's contract: the photo's bytes at `pixels`.
        let data = unsafe { photo(pixels, width, height, stride, channels)? };
        let result =
            estimator.estimate_refined_u8(data, width, height, stride, channels, &options)?;
        let network = bc_camera::from_camera(&result.network.camera);
        // SAFETY: the caller's contract.
        unsafe { write_report(report, bc_refine_report::new(&result.refinement, &network))? };
        *out = bc_camera::from_camera(result.camera());
        Ok(())
    })
}

/// Frees an estimator from `bc_estimator_new`; NULL is ignored.
///
/// # Safety
/// `est` is NULL or comes from `bc_estimator_new` and is freed only once.
///
/// # Thread safety
/// Must not run while another call uses `est`; other estimators are unaffected.
#[no_mangle]
pub unsafe extern "C" fn bc_estimator_free(est: *mut bc_estimator) {
    if !est.is_null() {
        // SAFETY: the caller's contract: `est` came from `Box::into_raw` in
        // `bc_estimator_new` and is freed once. Dropping cannot unwind across the boundary:
        // a panic in a destructor is caught.
        let _ = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| unsafe {
            drop(Box::from_raw(est));
        }));
    }
}
