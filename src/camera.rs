//! The camera: pinhole intrinsics plus the five Brown-Conrady coefficients.
//!
//! Layer: the core (no std, no allocation). Uses nothing but [`crate::Error`] and
//! [`crate::Real`]; every other module builds on it. The camera's methods live beside the math
//! they run: the forward model ([`crate::model`]), the inverse ([`crate::inverse`]), the valid
//! domain ([`crate::domain`]), the ranges ([`crate::ranges`]), the maps ([`crate::maps`]) and
//! the meshes ([`crate::mesh`]).

use crate::error::{ensure_finite, ensure_positive, Error};
use crate::Real;

/// Pinhole intrinsics in pixels; pixel centres sit at integer coordinates (OpenCV's
/// convention), so the image spans `[-0.5, width - 0.5]`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Intrinsics<T: Real = f64> {
    /// Focal length along x, pixels.
    pub fx: T,
    /// Focal length along y, pixels.
    pub fy: T,
    /// Principal point x, pixels.
    pub cx: T,
    /// Principal point y, pixels.
    pub cy: T,
}

/// The five Brown-Conrady coefficients in OpenCV's order and sign convention: radial
/// `k1, k2, k3` (barrel distortion is `k1 < 0`) and tangential `p1, p2`.
///
/// `Default` is no distortion.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Distortion<T: Real = f64> {
    /// Radial coefficient of r².
    pub k1: T,
    /// Radial coefficient of r⁴.
    pub k2: T,
    /// Radial coefficient of r⁶.
    pub k3: T,
    /// First tangential coefficient.
    pub p1: T,
    /// Second tangential coefficient.
    pub p2: T,
}

/// An image size in pixels, both sides non-zero: valid by construction ([`ImageSize::new`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct ImageSize {
    width: u32,
    height: u32,
}

impl ImageSize {
    /// A size, checked.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] when a side is zero.
    pub fn new(width: u32, height: u32) -> Result<Self, Error> {
        if width == 0 {
            return Err(Error::invalid("width", "must be greater than zero"));
        }
        if height == 0 {
            return Err(Error::invalid("height", "must be greater than zero"));
        }
        Ok(ImageSize { width, height })
    }

    /// Width, pixels (non-zero).
    #[must_use]
    pub const fn width(&self) -> u32 {
        self.width
    }

    /// Height, pixels (non-zero).
    #[must_use]
    pub const fn height(&self) -> u32 {
        self.height
    }

    /// Always `Ok`: an `ImageSize` is valid by construction.
    ///
    /// # Errors
    /// None.
    #[deprecated(note = "an ImageSize is valid by construction (ImageSize::new checks it)")]
    pub fn validate(&self) -> Result<(), Error> {
        Ok(())
    }

    /// Number of pixels, `width · height`.
    #[must_use]
    pub fn pixel_count(&self) -> usize {
        self.width as usize * self.height as usize
    }

    /// The centres of the four corner pixels: top left, top right, bottom left, bottom
    /// right.
    #[cfg(any(feature = "refine", feature = "synth"))]
    pub(crate) fn corner_pixels(&self) -> [glam::DVec2; 4] {
        self.corner_pixels_of::<f64>()
    }

    /// [`ImageSize::corner_pixels`] in either precision.
    pub(crate) fn corner_pixels_of<T: Real>(&self) -> [T::Vec2; 4] {
        let at = |u: u32, v: u32| T::vec2(T::from_u32(u), T::from_u32(v));
        let (w, h) = (self.width - 1, self.height - 1);
        [at(0, 0), at(w, 0), at(0, h), at(w, h)]
    }
}

/// A validated camera: intrinsics and distortion, all finite, focal lengths positive.
///
/// The fields are private so that every `Camera` is valid; the valid-domain radius is
/// computed once here. Build one with [`Camera::new`] or [`Camera::from_hfov`]. The image
/// size is passed to the whole-image operations that need it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera<T: Real = f64> {
    intrinsics: Intrinsics<T>,
    distortion: Distortion<T>,
    /// Square of [`Distortion::valid_radius`], cached.
    valid_radius_sq: T,
    /// `1 / fx` and `1 / fy`, cached: pixel → normalized is a multiplication, as in OpenCV.
    inv_focal: (T, T),
}

impl Intrinsics<f64> {
    /// The same intrinsics in f32, each value rounded to the nearest f32.
    #[must_use]
    pub fn to_f32(&self) -> Intrinsics<f32> {
        Intrinsics {
            fx: self.fx as f32,
            fy: self.fy as f32,
            cx: self.cx as f32,
            cy: self.cy as f32,
        }
    }
}

impl Camera<f64> {
    /// The same camera in f32 (each value rounded to the nearest f32): for f32 maps and
    /// firmware tables, which are faster to compute in f32.
    ///
    /// # Errors
    /// As [`Camera::new`]: a value beyond f32's range becomes infinite.
    pub fn to_f32(&self) -> Result<Camera<f32>, Error> {
        let d = &self.distortion;
        Camera::new(
            self.intrinsics.to_f32(),
            Distortion {
                k1: d.k1 as f32,
                k2: d.k2 as f32,
                k3: d.k3 as f32,
                p1: d.p1 as f32,
                p2: d.p2 as f32,
            },
        )
    }
}

impl<T: Real> Camera<T> {
    /// A camera from intrinsics and distortion.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] when a value is NaN or infinite, or `fx` or `fy` is not
    /// greater than zero.
    pub fn new(intrinsics: Intrinsics<T>, distortion: Distortion<T>) -> Result<Self, Error> {
        ensure_positive("fx", intrinsics.fx)?;
        ensure_positive("fy", intrinsics.fy)?;
        ensure_finite("cx", intrinsics.cx)?;
        ensure_finite("cy", intrinsics.cy)?;
        ensure_finite("k1", distortion.k1)?;
        ensure_finite("k2", distortion.k2)?;
        ensure_finite("k3", distortion.k3)?;
        ensure_finite("p1", distortion.p1)?;
        ensure_finite("p2", distortion.p2)?;
        let valid_radius = distortion.valid_radius();
        if valid_radius.is_nan() {
            // Only coefficients beyond ~1e300 get here.
            return Err(Error::invalid(
                "distortion",
                "coefficients too large to evaluate",
            ));
        }
        Ok(Camera {
            intrinsics,
            distortion,
            valid_radius_sq: valid_radius * valid_radius,
            inv_focal: (T::ONE / intrinsics.fx, T::ONE / intrinsics.fy),
        })
    }

    /// A distortion-free camera from its horizontal field of view:
    /// `fx = fy = (width / 2) / tan(hfov / 2)`.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] when `hfov_deg` is not inside (0°, 180°) or a value is not
    /// finite.
    ///
    /// See also [`Camera::hfov_deg`], the way back.
    pub fn from_hfov(hfov_deg: T, size: ImageSize, cx: T, cy: T) -> Result<Self, Error> {
        ensure_finite("hfov_deg", hfov_deg)?;
        if !(hfov_deg > T::ZERO && hfov_deg < T::from_f64(180.0)) {
            return Err(Error::invalid(
                "hfov_deg",
                "must lie strictly between 0 and 180 degrees",
            ));
        }
        let half_angle = hfov_deg * T::PI / T::from_f64(360.0);
        let f = T::from_u32(size.width) * T::HALF / half_angle.tan();
        let intrinsics = Intrinsics {
            fx: f,
            fy: f,
            cx,
            cy,
        };
        Camera::new(intrinsics, Distortion::default())
    }

    /// The same intrinsics with other coefficients.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] when a coefficient is not finite.
    pub fn with_distortion(&self, distortion: Distortion<T>) -> Result<Self, Error> {
        Camera::new(self.intrinsics, distortion)
    }

    /// The intrinsics.
    #[must_use]
    pub fn intrinsics(&self) -> &Intrinsics<T> {
        &self.intrinsics
    }

    /// The distortion coefficients.
    #[must_use]
    pub fn distortion(&self) -> &Distortion<T> {
        &self.distortion
    }

    /// Square of [`Distortion::valid_radius`], in normalized coordinates (infinite when
    /// unbounded).
    #[must_use]
    pub fn valid_radius_squared(&self) -> T {
        self.valid_radius_sq
    }

    /// Horizontal field of view in degrees for an image `width` pixels wide:
    /// `2 · atan((width / 2) / fx)`.
    #[must_use]
    pub fn hfov_deg(&self, width: u32) -> T {
        let half = T::from_u32(width) * T::HALF / self.intrinsics.fx;
        T::TWO * half.atan() * T::from_f64(180.0) / T::PI
    }

    /// Pixel → normalized image coordinates: `((u - cx) / fx, (v - cy) / fy)`, evaluated
    /// as a multiplication by the cached reciprocal focal lengths.
    #[must_use]
    #[inline(always)]
    pub fn to_normalized(&self, pixel: T::Vec2) -> T::Vec2 {
        let (u, v) = T::xy(pixel);
        let (x, y) = self.normalized_xy(u, v);
        T::vec2(x, y)
    }

    /// Normalized image coordinates → pixel: `(fx·x + cx, fy·y + cy)`.
    #[must_use]
    #[inline(always)]
    pub fn to_pixel(&self, normalized: T::Vec2) -> T::Vec2 {
        let (x, y) = T::xy(normalized);
        let (u, v) = self.pixel_xy(x, y);
        T::vec2(u, v)
    }

    /// `(1/fx, 1/fy)`, by which [`Camera::to_normalized`] multiplies.
    #[inline(always)]
    pub(crate) fn inverse_focal(&self) -> (T, T) {
        self.inv_focal
    }

    #[inline(always)]
    pub(crate) fn normalized_xy(&self, u: T, v: T) -> (T, T) {
        let k = &self.intrinsics;
        ((u - k.cx) * self.inv_focal.0, (v - k.cy) * self.inv_focal.1)
    }

    #[inline(always)]
    pub(crate) fn pixel_xy(&self, x: T, y: T) -> (T, T) {
        let k = &self.intrinsics;
        (k.fx * x + k.cx, k.fy * y + k.cy)
    }

    /// Converts to the other precision (or the same), re-validating.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] when a value does not fit the target precision (an `f64`
    /// focal length beyond `f32::MAX`, say).
    pub fn convert<U: Real>(&self) -> Result<Camera<U>, Error> {
        let k = &self.intrinsics;
        let d = &self.distortion;
        let c = |v: T| U::from_f64(v.to_f64());
        Camera::new(
            Intrinsics {
                fx: c(k.fx),
                fy: c(k.fy),
                cx: c(k.cx),
                cy: c(k.cy),
            },
            Distortion {
                k1: c(d.k1),
                k2: c(d.k2),
                k3: c(d.k3),
                p1: c(d.p1),
                p2: c(d.p2),
            },
        )
    }
}
