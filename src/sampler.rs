//! The paper's sampler of distortion coefficients, with a small seeded PRNG.
//!
//! Layer: the core. Uses [`crate::camera`] and [`crate::ranges`].

use crate::ranges::{BisectionCriteria, Coefficient, ShiftBudget};
use crate::{Camera, Distortion, Error, ImageSize, Real};

/// SplitMix64 (Steele, Lea, Flood 2014): a tiny, fast, seedable generator with no OS
/// randomness, so sampling is deterministic for a seed on every platform and in no_std.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// A generator for `seed`.
    #[must_use]
    pub const fn new(seed: u64) -> Self {
        SplitMix64 { state: seed }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[0, 1)`, with 53 random bits.
    pub fn next_f64(&mut self) -> f64 {
        const SCALE: f64 = 1.0 / (1u64 << 53) as f64;
        (self.next_u64() >> 11) as f64 * SCALE
    }

    /// Uniform in `[0, n)` for `n > 0` (Lemire's multiply-shift; bias below 2⁻⁶⁰ for small n).
    pub fn next_below(&mut self, n: u32) -> u32 {
        ((u128::from(self.next_u64()) * u128::from(n)) >> 64) as u32
    }
}

/// Most draws [`Camera::sample_distortion`] makes before giving up on a valid camera.
pub const MAX_SAMPLING_ATTEMPTS: u32 = 100;

impl<T: Real> Camera<T> {
    /// Draws the five coefficients by the paper's procedure, keeping this camera's
    /// intrinsics: the coefficients in a random order, each uniform in its
    /// [`Camera::coefficient_interval`] given those drawn before it (starting from zero
    /// distortion). A draw whose image of `size` is not wholly inside the valid domain
    /// ([`Camera::image_in_domain`]) is rejected and drawn again, so that every sampled
    /// camera can be undistorted everywhere.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] for a bad budget or size, or a point of interest that no
    /// coefficient moves (the principal point: its ranges are unbounded);
    /// [`Error::OutOfDomain`] when [`MAX_SAMPLING_ATTEMPTS`] draws all fold inside the image.
    pub fn sample_distortion(
        &self,
        size: ImageSize,
        budget: &ShiftBudget<T>,
        rng: &mut SplitMix64,
    ) -> Result<Camera<T>, Error> {
        let criteria = BisectionCriteria::default();
        for _ in 0..MAX_SAMPLING_ATTEMPTS {
            let mut order = Coefficient::ALL;
            for i in (1..order.len()).rev() {
                order.swap(i, rng.next_below(i as u32 + 1) as usize);
            }
            let mut camera = self.with_distortion(Distortion::NONE)?;
            for coefficient in order {
                let range = camera.coefficient_interval(coefficient, budget, &criteria)?;
                if !range.is_bounded() {
                    return Err(Error::invalid(
                        "point_of_interest",
                        "is not moved by the coefficients (it is the principal point)",
                    ));
                }
                let u = T::from_f64(rng.next_f64());
                let value = range.lo + (range.hi - range.lo) * u;
                camera = camera.with_distortion(coefficient.set(*camera.distortion(), value))?;
            }
            if camera.image_in_domain(size) {
                return Ok(camera);
            }
        }
        Err(Error::OutOfDomain)
    }
}
