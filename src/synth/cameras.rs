//! Cameras drawn as in the paper: H-FOV from a range, a principal point near the centre,
//! the five coefficients from the adaptive ranges, and a share without distortion; or, for
//! a share of them, from real lenses (the lensfun profiles of [`super::real_lenses`]) or
//! as a fixed-lens barrel camera ([`super::barrel_lens`]).

use super::random::Rng;
use super::real_lenses::LensProfile;
use crate::ranges::ShiftBudget;
use crate::{Camera, Distortion, Error, ImageSize};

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
    /// Share of the *distorted* cameras drawn from [`Self::real_lenses`] instead of the
    /// adaptive ranges, in `[0, 1]` (0: the paper's sampler only). A real-lens camera takes
    /// a profile at random, its focal length (H-FOV at this image's aspect, on the
    /// crop factor's frame) within ±5 %, its radial terms ([`RadialFit`]) scaled by
    /// `e^u`, `u` uniform in ±0.2, and tangential terms of standard deviation
    /// [`Self::tangential_sigma`]; profiles whose H-FOV falls outside [`Self::hfov_deg`]
    /// are drawn again.
    ///
    /// [`RadialFit`]: super::real_lenses::RadialFit
    pub real_lens_share: f64,
    /// The lens profiles real-lens cameras come from (the lensfun table, parsed by
    /// [`parse_profiles`](super::real_lenses::parse_profiles)); empty by default.
    pub real_lenses: &'static [LensProfile],
    /// Standard deviation of `p1` and `p2` of real-lens cameras (calibrated lenses have
    /// tangential terms of order 1e-3 and less).
    pub tangential_sigma: f64,
    /// A factor on the radial terms of real-lens cameras (1: the lenses as they are). A
    /// gain of 3 makes the median corner shift 4.0 % of the width instead of 1.6 % (300
    /// cameras at 1280×720, `tests/synth.rs`),
    /// with the real lenses' profile shapes: the first stage of a training curriculum that
    /// goes from strong distortion to real lenses. Cameras it takes out of the valid domain
    /// are drawn again.
    pub real_lens_gain: f64,
    /// Share of the *distorted* cameras drawn as a fixed-lens barrel camera, in `[0, 1]`
    /// (0: none), before [`Self::real_lens_share`] applies to the rest: the lens shape of
    /// [`barrel_lens`](super::barrel_lens) (webcams, car and machine-vision cameras), its
    /// corner displacement uniform in [`Self::barrel_corner`].
    pub barrel_share: f64,
    /// The corner displacements of barrel cameras, `[min, max)`, fractions of the width.
    pub barrel_corner: [f64; 2],
}

impl Default for CameraRanges {
    /// 30°-150°, principal point within ±5 %, top-left shift up to 10 % of the width, one
    /// camera in ten without distortion, no real lenses (the paper's recipe).
    fn default() -> Self {
        CameraRanges {
            hfov_deg: [30.0, 150.0],
            principal_offset: 0.05,
            max_shift_fraction: 0.1,
            zero_distortion_share: 0.1,
            real_lens_share: 0.0,
            real_lenses: &[],
            tangential_sigma: 5e-4,
            real_lens_gain: 1.0,
            barrel_share: 0.0,
            barrel_corner: [0.01, 0.05],
        }
    }
}

/// Most cameras [`DatasetConfig::camera_of`](super::DatasetConfig::camera_of) draws before giving up.
pub const MAX_CAMERA_ATTEMPTS: u32 = 20;
/// Most lens profiles one real-lens draw tries for one inside the H-FOV range.
const MAX_PROFILE_DRAWS: u32 = 200;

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
        if !(0.0..=1.0).contains(&self.real_lens_share) {
            return Err(Error::invalid("real_lens_share", "must be in [0, 1]"));
        }
        if self.real_lens_share > 0.0 && self.real_lenses.is_empty() {
            return Err(Error::invalid(
                "real_lenses",
                "a positive real_lens_share needs lens profiles",
            ));
        }
        if !(self.tangential_sigma >= 0.0 && self.tangential_sigma.is_finite()) {
            return Err(Error::invalid(
                "tangential_sigma",
                "must be non-negative and finite",
            ));
        }
        if !(self.real_lens_gain > 0.0 && self.real_lens_gain.is_finite()) {
            return Err(Error::invalid(
                "real_lens_gain",
                "must be positive and finite",
            ));
        }
        if !(0.0..=1.0).contains(&self.barrel_share) {
            return Err(Error::invalid("barrel_share", "must be in [0, 1]"));
        }
        let [lo, hi] = self.barrel_corner;
        if !(lo > 0.0 && lo < hi && hi <= 0.2) {
            return Err(Error::invalid(
                "barrel_corner",
                "needs 0 < min < max <= 0.2 (of the width)",
            ));
        }
        Ok(())
    }

    /// The pixel budget for the top-left pixel at `size`.
    #[must_use]
    pub fn shift_budget(&self, size: ImageSize) -> ShiftBudget<f64> {
        ShiftBudget::at_top_left(self.max_shift_fraction * f64::from(size.width()))
    }

    /// Draws one camera for images of `size` whose whole image lies in the valid domain.
    pub(crate) fn sample(&self, size: ImageSize, rng: &mut Rng) -> Result<Camera<f64>, Error> {
        self.validate()?;
        let (w, h) = (f64::from(size.width()), f64::from(size.height()));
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
            // Only a positive share draws here, so the paper's recipe keeps its streams.
            let drawn = if self.barrel_share > 0.0 && rng.unit() < self.barrel_share {
                self.barrel(&pinhole, size, rng)
            } else if self.real_lens_share > 0.0 && rng.unit() < self.real_lens_share {
                self.real_lens(size, cx, cy, rng)
            } else {
                pinhole.sample_distortion(size, &self.shift_budget(size), rng.inner())
            };
            match drawn {
                Ok(camera) => return Ok(camera),
                Err(e) => last = e,
            }
        }
        Err(last)
    }

    /// A fixed-lens barrel camera on `pinhole`, as [`Self::barrel_share`] describes.
    fn barrel(
        &self,
        pinhole: &Camera<f64>,
        size: ImageSize,
        rng: &mut Rng,
    ) -> Result<Camera<f64>, Error> {
        let corner = rng.uniform_f64(self.barrel_corner[0], self.barrel_corner[1]);
        let camera = super::barrel_lens(pinhole, size, corner, rng.inner().next_u64())?;
        in_domain_in_f32(camera, size)
    }

    /// A camera of a real lens, as [`Self::real_lens_share`] describes.
    fn real_lens(
        &self,
        size: ImageSize,
        cx: f64,
        cy: f64,
        rng: &mut Rng,
    ) -> Result<Camera<f64>, Error> {
        let profiles = self.real_lenses;
        let (w, h) = (f64::from(size.width()), f64::from(size.height()));
        // Half the width in half-diagonals.
        let half_width = w / w.hypot(h);
        for _ in 0..MAX_PROFILE_DRAWS {
            let profile = &profiles[rng.below(profiles.len() as u32) as usize];
            let jitter = rng.uniform_f64(-0.05, 0.05).exp();
            let Ok(fit) = profile.radial_fit() else {
                continue;
            };
            let focal = profile.focal_over_half_diagonal() * fit.focal_scale * jitter;
            let hfov = 2.0 * (half_width / focal).atan().to_degrees();
            if !(self.hfov_deg[0]..=self.hfov_deg[1]).contains(&hfov) {
                continue;
            }
            let scale = rng.uniform_f64(-0.2, 0.2).exp() * self.real_lens_gain;
            let radial = fit.at_focal(focal);
            let distortion = Distortion {
                k1: radial.k1 * scale,
                k2: radial.k2 * scale,
                k3: radial.k3 * scale,
                p1: self.tangential_sigma * rng.normal(),
                p2: self.tangential_sigma * rng.normal(),
            };
            let camera = Camera::from_hfov(hfov, size, cx, cy)?.with_distortion(distortion)?;
            return in_domain_in_f32(camera, size);
        }
        Err(Error::OutOfDomain)
    }
}

/// `camera` where the image lies in its valid domain, in f64 and in f32 (the street
/// renderer works in f32: its camera must hold the image too).
fn in_domain_in_f32(camera: Camera<f64>, size: ImageSize) -> Result<Camera<f64>, Error> {
    let in_f32 = camera
        .convert::<f32>()
        .is_ok_and(|c| c.image_in_domain(size));
    if camera.image_in_domain(size) && in_f32 {
        Ok(camera)
    } else {
        Err(Error::OutOfDomain)
    }
}
