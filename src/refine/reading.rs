//! What an image's lines say about its lens before any camera is assumed: each line's own
//! division model, pooled ([`super::consensus`]), summed up as a fixed-length feature
//! vector for a network to read (the shipped model's lens head, `models/README.md`).
//!
//! The reading is made in pixels: the lines are mapped through a pinhole of
//! [`NOMINAL_HFOV_DEG`] centred on the image, and a corner displacement (a fraction of the
//! width) describes the same bending whatever that pinhole's focal length.

use super::consensus::{self, own_lenses};
use super::{image_curves, Curves, RefineOptions};
use crate::{Camera, Error, ImageSize};

/// The H-FOV of the pinhole the lines are read through, degrees (any other gives the same
/// reading up to the cutting's rounding).
pub const NOMINAL_HFOV_DEG: f64 = 60.0;
/// The corner displacements (fractions of the width, positive for barrel) at which
/// [`LensReading::gains`] samples the lines' agreement: −0.04 to 0.12 in steps of 0.01.
pub const READING_FRACTIONS: [f64; 17] = {
    let mut f = [0.0; 17];
    let mut i = 0;
    while i < 17 {
        f[i] = -0.04 + 0.01 * i as f64;
        i += 1;
    }
    f
};
/// Length of [`LensReading::features`].
pub const LENS_FEATURES: usize = 4 + READING_FRACTIONS.len();
/// Gains this far below the best one are all alike (a line of [`LensReading::features`]).
const GAIN_FLOOR: f64 = 20.0;

/// What the lines of an image agree on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LensReading {
    /// Lines cut from the image's edge curves (the longest, at most 400).
    pub lines: usize,
    /// Those that some division model within −0.08..0.25 of the width makes straight.
    pub straight_lines: usize,
    /// The corner displacement most lines agree on, a fraction of the width (positive:
    /// barrel); 0 when they agree on none.
    pub corner_fraction: f64,
    /// The log-likelihood of `corner_fraction` over no distortion: 0 when the lines agree
    /// on none, above about 3 when they clearly agree.
    pub gain: f64,
    /// The log-likelihood over no distortion at each of [`READING_FRACTIONS`].
    pub gains: [f64; READING_FRACTIONS.len()],
}

impl LensReading {
    /// The reading as a network input: ln(1 + lines), ln(1 + straight lines),
    /// ln(1 + gain), 10 × the corner fraction, then each of [`LensReading::gains`] less the
    /// best one, floored at −20, over 10.
    #[must_use]
    pub fn features(&self) -> [f32; LENS_FEATURES] {
        let mut out = [0f32; LENS_FEATURES];
        out[0] = (self.lines as f64).ln_1p() as f32;
        out[1] = (self.straight_lines as f64).ln_1p() as f32;
        out[2] = self.gain.max(0.0).ln_1p() as f32;
        out[3] = (10.0 * self.corner_fraction) as f32;
        let best = self.gains.iter().copied().fold(0.0, f64::max);
        for (slot, g) in out[4..].iter_mut().zip(self.gains) {
            *slot = ((g - best).max(-GAIN_FLOOR) / 10.0) as f32;
        }
        out
    }
}

/// Reads the lens of an 8-bit photo (`channels` 1, 3 or 4, rows `stride` samples apart)
/// from its lines alone.
///
/// # Errors
/// [`Error::InvalidArgument`] for a bad layout or too small a buffer.
pub fn read_lens_u8(
    pixels: &[u8],
    width: u32,
    height: u32,
    stride: usize,
    channels: u32,
) -> Result<LensReading, Error> {
    let (gray, size) = crate::gray::luma_from_u8(pixels, width, height, stride, channels)?;
    read_lens_gray(&gray, size)
}

/// [`read_lens_u8`] for an `image` crate image (feature `image`).
///
/// # Errors
/// As [`read_lens_u8`].
#[cfg(feature = "image")]
pub fn read_lens_image(image: &image::DynamicImage) -> Result<LensReading, Error> {
    let (gray, size) = crate::gray::luma_from_image(image)?;
    read_lens_gray(&gray, size)
}

/// [`read_lens_u8`] on a luma plane (grey levels in `[0, 255]`, row-major).
pub(crate) fn read_lens_gray(gray: &[f32], size: ImageSize) -> Result<LensReading, Error> {
    read_lens_curves(&image_curves(gray, size, &RefineOptions::default()), size)
}

/// [`read_lens_u8`] from an image's curves, found with the default options (or options
/// that find the same, [`RefineOptions::finds_curves_like`]).
pub(crate) fn read_lens_curves(curves: &Curves, size: ImageSize) -> Result<LensReading, Error> {
    let (w, h) = (f64::from(size.width()), f64::from(size.height()));
    let pinhole = Camera::from_hfov(NOMINAL_HFOV_DEG, size, 0.5 * (w - 1.0), 0.5 * (h - 1.0))?;
    let own = own_lenses(&curves.curves, &pinhole, size, &curves.search_rule);
    let pooled = consensus::pool(&own.lenses);
    Ok(LensReading {
        lines: own.cut,
        straight_lines: own.lenses.len(),
        corner_fraction: pooled.corner_fraction,
        gain: pooled.gain,
        gains: READING_FRACTIONS.map(|f| consensus::gain(&own.lenses, f)),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn features_of_no_lines_say_so() {
        let reading = LensReading {
            lines: 0,
            straight_lines: 0,
            corner_fraction: 0.0,
            gain: 0.0,
            gains: [0.0; READING_FRACTIONS.len()],
        };
        assert_eq!(reading.features(), [0.0; LENS_FEATURES]);
    }

    #[test]
    fn the_fractions_span_the_consensus_range() {
        assert!((READING_FRACTIONS[0] - super::super::search::COARSE_FROM).abs() < 1e-12);
        assert!(
            (READING_FRACTIONS[READING_FRACTIONS.len() - 1] - super::super::search::COARSE_TO)
                .abs()
                < 1e-12
        );
    }
}
