//! The paper's adaptive coefficient ranges and sampler.

use brown_conrady::ranges::{BisectionCriteria, Coefficient, ShiftBudget};
use brown_conrady::sampler::SplitMix64;
use brown_conrady::ImageSize;

use crate::guard::{boundary, decode, input, output, Failure};
use crate::{bc_camera, bc_coefficient, bc_coefficient_value, bc_status};

fn coefficient(which: bc_coefficient_value) -> Result<Coefficient, Failure> {
    decode!(which, "which", bc_coefficient {
        BC_K1 => Coefficient::K1,
        BC_K2 => Coefficient::K2,
        BC_K3 => Coefficient::K3,
        BC_P1 => Coefficient::P1,
        BC_P2 => Coefficient::P2,
    })
}

/// The interval `[lo, hi]` of coefficient `which`, containing its current value in `cam`,
/// within which the top-left pixel (0, 0) moves at most `max_shift_px` pixels, the other
/// coefficients held at their values in `cam` (the paper's adaptive range). At a finite end
/// the displacement equals the budget within 1e-9 px. An end is `±INFINITY` when the
/// coefficient does not move the pixel (it is the principal point).
///
/// Returns `BC_INVALID_ARGUMENT` for a bad camera, size or budget, an unknown `which`, or a
/// pixel that already moves more than the budget.
///
/// # Safety
/// `cam` points to a `bc_camera`; `lo` and `hi` to writable doubles.
#[no_mangle]
pub unsafe extern "C" fn bc_coefficient_interval(
    cam: *const bc_camera,
    width: u32,
    height: u32,
    which: bc_coefficient_value,
    max_shift_px: f64,
    lo: *mut f64,
    hi: *mut f64,
) -> bc_status {
    boundary(|| {
        let camera = input!(cam).to_camera()?;
        let (lo, hi) = (output!(lo), output!(hi));
        ImageSize::new(width, height)?;
        let which = coefficient(which)?;
        let budget = ShiftBudget::at_top_left(max_shift_px);
        let range = camera.coefficient_interval(which, &budget, &BisectionCriteria::default())?;
        (*lo, *hi) = (range.lo, range.hi);
        Ok(())
    })
}

/// Fills the five coefficients of `cam` by the paper's procedure, keeping fx, fy, cx, cy:
/// a random order of the coefficients, each uniform in its [`bc_coefficient_interval`]
/// given those drawn before it, for a budget of `max_shift_px` at pixel (0, 0). Draws whose
/// `width × height` image folds are drawn again. Deterministic for `seed`.
///
/// Returns `BC_INVALID_ARGUMENT` for a bad camera, size or budget, `BC_OUT_OF_DOMAIN` when
/// no valid draw was found; `cam` is changed only on success.
///
/// # Safety
/// `cam` points to a readable and writable `bc_camera`.
#[no_mangle]
pub unsafe extern "C" fn bc_sample_distortion(
    cam: *mut bc_camera,
    width: u32,
    height: u32,
    max_shift_px: f64,
    seed: u64,
) -> bc_status {
    boundary(|| {
        let inout = output!(cam);
        let camera = inout.to_camera()?;
        let size = ImageSize::new(width, height)?;
        let budget = ShiftBudget::at_top_left(max_shift_px);
        let sampled = camera.sample_distortion(size, &budget, &mut SplitMix64::new(seed))?;
        *inout = bc_camera::from_camera(&sampled);
        Ok(())
    })
}

/// The paper's "change the focal length so that no black pixels appear": the largest scale
/// of fx, fy for a pinhole source image that, warped into the distorted camera `cam`,
/// samples only inside the `width × height` source at every pixel centre.
///
/// Returns `BC_INVALID_ARGUMENT` for a bad camera or size or a principal point outside the
/// image, `BC_OUT_OF_DOMAIN` when part of the image cannot be undistorted.
///
/// # Safety
/// `cam` points to a `bc_camera`; `scale` to a writable double.
#[no_mangle]
pub unsafe extern "C" fn bc_focal_scale_without_black_pixels(
    cam: *const bc_camera,
    width: u32,
    height: u32,
    scale: *mut f64,
) -> bc_status {
    boundary(|| {
        let camera = input!(cam).to_camera()?;
        let out = output!(scale);
        *out = camera.focal_scale_without_black_pixels(ImageSize::new(width, height)?)?;
        Ok(())
    })
}
