//! Cameras drawn as in the paper: H-FOV from a range, a principal point near the centre,
//! the five coefficients from the adaptive ranges, and a share without distortion.

use super::random::Rng;
use crate::{Camera, Distortion, Error, ImageSize, ShiftBudget};

/// The ranges cameras are drawn from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraRanges {
    /// Horizontal field of view `[min, max]`, degrees (the paper: 30°-150°).
    pub hfov_deg: [f64; 2],
    /// Largest principal-point offset from the image centre, as a fraction of the width
    /// (for `cx`) and the height (for `cy`).
    pub principal_offset: f64,
    /// The adaptive-range budget: how far the top-left pixel may move, as a fraction of
    /// the image width (so the same recipe suits every size).
    pub max_shift_fraction: f64,
    /// Share of cameras with no distortion at all, in `[0, 1]`.
    pub zero_distortion_share: f64,
}

impl Default for CameraRanges {
    /// 30°-150°, principal point within ±5 %, top-left shift up to 10 % of the width, one
    /// camera in ten without distortion.
    fn default() -> Self {
        CameraRanges {
            hfov_deg: [30.0, 150.0],
            principal_offset: 0.05,
            max_shift_fraction: 0.1,
            zero_distortion_share: 0.1,
        }
    }
}

/// Most cameras [`DatasetConfig::camera_of`](super::DatasetConfig::camera_of) draws before giving up.
pub const MAX_CAMERA_ATTEMPTS: u32 = 20;

impl CameraRanges {
    /// Checks the ranges.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] naming the bad field.
    pub fn validate(&self) -> Result<(), Error> {
        let [lo, hi] = self.hfov_deg;
        if !(lo > 0.0 && lo <= hi && hi < 180.0) {
            return Err(Error::invalid("hfov_deg", "needs 0 < min <= max < 180"));
        }
        if !(0.0..0.5).contains(&self.principal_offset) {
            return Err(Error::invalid("principal_offset", "must be in [0, 0.5)"));
        }
        if !(self.max_shift_fraction > 0.0 && self.max_shift_fraction.is_finite()) {
            return Err(Error::invalid(
                "max_shift_fraction",
                "must be positive and finite",
            ));
        }
        if !(0.0..=1.0).contains(&self.zero_distortion_share) {
            return Err(Error::invalid("zero_distortion_share", "must be in [0, 1]"));
        }
        Ok(())
    }

    /// The pixel budget for the top-left pixel at `size`.
    #[must_use]
    pub fn shift_budget(&self, size: ImageSize) -> ShiftBudget<f64> {
        ShiftBudget::at_top_left(self.max_shift_fraction * f64::from(size.width))
    }

    /// Draws one camera for images of `size` whose whole image lies in the valid domain.
    pub(crate) fn sample(&self, size: ImageSize, rng: &mut Rng) -> Result<Camera<f64>, Error> {
        self.validate()?;
        size.validate()?;
        let (w, h) = (f64::from(size.width), f64::from(size.height));
        let mut last = Error::OutOfDomain;
        for _ in 0..MAX_CAMERA_ATTEMPTS {
            let hfov = rng.uniform_f64(self.hfov_deg[0], self.hfov_deg[1]);
            let offset = self.principal_offset;
            let cx = (w - 1.0) / 2.0 + rng.uniform_f64(-offset, offset) * w;
            let cy = (h - 1.0) / 2.0 + rng.uniform_f64(-offset, offset) * h;
            let pinhole = Camera::from_hfov(hfov, size, cx, cy)?;
            if rng.unit() < self.zero_distortion_share {
                return pinhole.with_distortion(Distortion::NONE);
            }
            match pinhole.sample_distortion(size, &self.shift_budget(size), rng.inner()) {
                Ok(camera) => return Ok(camera),
                Err(e) => last = e,
            }
        }
        Err(last)
    }
}
