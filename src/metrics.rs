//! The paper's error metrics (Deep-BrownConrady, section IV): error maps and line profiles.
//!
//! The error map of an estimated camera against the true one: every integer pixel `p` of the
//! `width × height` grid is distorted with the true camera, then undistorted with the
//! estimate; the error is `|p' - p| / width`. A pixel the estimate cannot invert counts as
//! 1.0. The paper's Table 2 reports the minimum and maximum of the top (row 0), middle (row
//! `⌊h/2⌋`) and bottom (row `h - 1`) rows of the mean map over many pairs.

use crate::error::ensure_capacity;
use crate::{Camera, Criteria, Error, ImageSize, Real};

/// The error a pixel the estimate cannot invert counts as.
pub const INVALID_PIXEL_ERROR: f64 = 1.0;

/// Summary of one error map.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ErrorMapSummary {
    /// Mean error over all pixels (width-normalized).
    pub mean: f64,
    /// Largest error.
    pub max: f64,
    /// Fraction of the pixels the estimate could not invert.
    pub invalid_fraction: f64,
}

/// `[min, max]` of one row of an error map.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RowRange {
    /// Smallest error in the row.
    pub min: f64,
    /// Largest error in the row.
    pub max: f64,
}

/// The paper's line profiles: the ranges of the top, middle and bottom rows.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LineProfiles {
    /// Row 0.
    pub top: RowRange,
    /// Row `⌊height / 2⌋`.
    pub middle: RowRange,
    /// Row `height - 1`.
    pub bottom: RowRange,
}

/// Pixels solved at a time, in a stack buffer.
const BLOCK: usize = 64;

/// Writes the error map of `estimate` against `truth` into `errors` (row-major, at least
/// `width · height` entries) and returns its summary.
///
/// # Errors
/// [`Error::InvalidArgument`] for a zero size; [`Error::BufferTooSmall`] for a short map.
pub fn error_map<T: Real>(
    truth: &Camera<T>,
    estimate: &Camera<T>,
    size: ImageSize,
    errors: &mut [f64],
) -> Result<ErrorMapSummary, Error> {
    size.validate()?;
    let n = size.pixel_count();
    ensure_capacity(n, errors.len())?;
    let width = size.width as usize;
    let criteria = Criteria::default();
    let scale = 1.0 / f64::from(size.width);
    let (mut sum, mut max, mut invalid) = (0.0, 0.0f64, 0usize);
    let mut block = [T::vec2(T::ZERO, T::ZERO); BLOCK];
    for row in 0..size.height as usize {
        for start in (0..width).step_by(BLOCK) {
            let len = BLOCK.min(width - start);
            let ideal = |k: usize| (T::from_f64((start + k) as f64), T::from_f64(row as f64));
            for (k, p) in block[..len].iter_mut().enumerate() {
                let (u, v) = ideal(k);
                *p = truth.distort_pixel(T::vec2(u, v));
            }
            // Failed points come back as NaN and count as invalid.
            let _ = estimate.undistort_pixels_in_place(&mut block[..len], &criteria);
            for (k, q) in block[..len].iter().enumerate() {
                let (u, v) = ideal(k);
                let (qx, qy) = T::xy(*q);
                let (dx, dy) = (qx.to_f64() - u.to_f64(), qy.to_f64() - v.to_f64());
                let e = if dx.is_finite() && dy.is_finite() {
                    Real::sqrt(dx * dx + dy * dy) * scale
                } else {
                    invalid += 1;
                    INVALID_PIXEL_ERROR
                };
                errors[row * width + start + k] = e;
                sum += e;
                max = max.max(e);
            }
        }
    }
    Ok(ErrorMapSummary {
        mean: sum / n as f64,
        max,
        invalid_fraction: invalid as f64 / n as f64,
    })
}

/// The top, middle and bottom row ranges of an error map (or of a mean map).
///
/// # Errors
/// [`Error::InvalidArgument`] for a zero size; [`Error::BufferTooSmall`] for a short map.
pub fn line_profiles(errors: &[f64], size: ImageSize) -> Result<LineProfiles, Error> {
    size.validate()?;
    ensure_capacity(size.pixel_count(), errors.len())?;
    let width = size.width as usize;
    let range = |row: u32| {
        let r = &errors[row as usize * width..(row as usize + 1) * width];
        let (min, max) = r
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &e| {
                (lo.min(e), hi.max(e))
            });
        RowRange { min, max }
    };
    Ok(LineProfiles {
        top: range(0),
        middle: range(size.height / 2),
        bottom: range(size.height - 1),
    })
}

/// Adds one error map into a running sum (`sum[i] += errors[i]`); divide by the number of
/// maps for the paper's mean map.
///
/// # Errors
/// [`Error::BufferTooSmall`] when `sum` is shorter than `errors`.
pub fn accumulate(sum: &mut [f64], errors: &[f64]) -> Result<(), Error> {
    ensure_capacity(errors.len(), sum.len())?;
    for (s, e) in sum.iter_mut().zip(errors) {
        *s += e;
    }
    Ok(())
}
