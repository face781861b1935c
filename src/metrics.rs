//! The paper's error metrics (Deep-BrownConrady, section IV): error maps and line profiles.
//!
//! The error map of an estimated camera against the true one: every integer pixel `p` of the
//! `width × height` grid is distorted with the true camera, then undistorted with the
//! estimate; the error is `|p' - p| / width`. A pixel the estimate cannot invert counts as
//! 1.0. The paper's Table 2 reports the minimum and maximum of the top (row 0), middle (row
//! `⌊h/2⌋`) and bottom (row `h - 1`) rows of the mean map over many pairs.
//!
//! Layer: the metrics. Uses the core ([`crate::camera`], [`crate::inverse`]).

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

impl LineProfiles {
    /// The largest error on any of the three rows: the figure the paper's tables compare.
    #[must_use]
    pub fn worst(&self) -> f64 {
        self.top.max.max(self.middle.max).max(self.bottom.max)
    }
}

/// The paper's mean error map over images of one size (its Table 2): error maps added one
/// at a time, the mean's line profiles on demand (feature `std`).
#[cfg(feature = "std")]
#[derive(Clone, Debug, PartialEq)]
pub struct MeanMap {
    size: ImageSize,
    sum: Vec<f64>,
    count: usize,
}

#[cfg(feature = "std")]
impl MeanMap {
    /// An empty mean map for images of `size`.
    #[must_use]
    pub fn new(size: ImageSize) -> Self {
        MeanMap {
            size,
            sum: vec![0.0; size.pixel_count()],
            count: 0,
        }
    }

    /// Adds one error map ([`error_map`]'s, of this size).
    ///
    /// # Errors
    /// [`Error::BufferTooSmall`] when `errors` holds fewer than `width · height` values.
    pub fn add(&mut self, errors: &[f64]) -> Result<(), Error> {
        let n = self.sum.len();
        ensure_capacity(n, errors.len())?;
        accumulate(&mut self.sum, &errors[..n])?;
        self.count += 1;
        Ok(())
    }

    /// The image size.
    #[must_use]
    pub fn size(&self) -> ImageSize {
        self.size
    }

    /// How many maps were added.
    #[must_use]
    pub fn count(&self) -> usize {
        self.count
    }

    /// The mean map (all zeros before any was added).
    #[must_use]
    pub fn mean(&self) -> Vec<f64> {
        let n = self.count.max(1) as f64;
        self.sum.iter().map(|s| s / n).collect()
    }

    /// The line profiles of the mean map: Table 2's row for this size.
    ///
    /// # Errors
    /// None in practice: the mean map has the size's pixels ([`line_profiles`]'s errors).
    pub fn line_profiles(&self) -> Result<LineProfiles, Error> {
        line_profiles(&self.mean(), self.size)
    }
}

/// Pixels solved at a time, in a stack buffer.
const BLOCK: usize = 64;

/// Writes the error map of `estimate` against `truth` into `errors` (row-major, at least
/// `width · height` entries) and returns its summary.
///
/// # Errors
/// [`Error::BufferTooSmall`] for a short map.
pub fn error_map<T: Real>(
    truth: &Camera<T>,
    estimate: &Camera<T>,
    size: ImageSize,
    errors: &mut [f64],
) -> Result<ErrorMapSummary, Error> {
    let n = size.pixel_count();
    ensure_capacity(n, errors.len())?;
    let width = size.width() as usize;
    let criteria = Criteria::default();
    let scale = 1.0 / f64::from(size.width());
    let (mut sum, mut max, mut invalid) = (0.0, 0.0f64, 0usize);
    let mut block = [T::vec2(T::ZERO, T::ZERO); BLOCK];
    for row in 0..size.height() as usize {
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
/// [`Error::BufferTooSmall`] for a short map.
pub fn line_profiles(errors: &[f64], size: ImageSize) -> Result<LineProfiles, Error> {
    ensure_capacity(size.pixel_count(), errors.len())?;
    let width = size.width() as usize;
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
        middle: range(size.height() / 2),
        bottom: range(size.height() - 1),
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

#[cfg(test)]
mod tests {
    use super::*;

    #[cfg(feature = "std")]
    #[test]
    fn a_mean_map_is_the_mean_of_what_was_added() {
        let size = ImageSize::new(4, 3).unwrap();
        let mut m = MeanMap::new(size);
        let a: Vec<f64> = (0..12).map(f64::from).collect();
        let b = vec![2.0; 12];
        m.add(&a).unwrap();
        m.add(&b).unwrap();
        assert_eq!(m.count(), 2);
        assert_eq!(m.mean()[5], (5.0 + 2.0) / 2.0);
        let p = m.line_profiles().unwrap();
        // Bottom row: pixels 8..12, means (8 + 2) / 2 .. (11 + 2) / 2.
        assert_eq!((p.bottom.min, p.bottom.max), (5.0, 6.5));
        assert_eq!(p.worst(), 6.5);
        assert!(matches!(m.add(&b[..11]), Err(Error::BufferTooSmall { .. })));
    }
}
