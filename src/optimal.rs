//! The new camera of an undistorted image: OpenCV's `getOptimalNewCameraMatrix`, made robust
//! where the distortion folds inside the image.
//!
//! OpenCV undistorts a 9×9 grid of the image and takes the rectangle inscribed in its border
//! (no invalid pixels: `alpha = 0`) and the one circumscribing it (every source pixel kept:
//! `alpha = 1`). Where the model folds inside the image, `undistortPoints` returns garbage
//! for the outer points and the rectangles with them (OpenCV issues 7332, 22711, 24923).
//! Here every border pixel is undistorted by the checked inverse; a border pixel outside the
//! valid domain is replaced by the farthest invertible point on its ray from the principal
//! point, so the rectangles cover what can be undistorted and nothing else.

use crate::numeric::{ceil, larger, smaller};
use crate::{Camera, Criteria, Error, ImageSize, Intrinsics, Real};

/// A rectangle of pixels: `x, y` of its top-left pixel and its size.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Roi {
    /// Left column.
    pub x: u32,
    /// Top row.
    pub y: u32,
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
}

/// The result of [`Camera::optimal_new_intrinsics`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NewIntrinsics<T: Real = f64> {
    /// Intrinsics of the undistorted image (distortion-free).
    pub intrinsics: Intrinsics<T>,
    /// The pixels of the undistorted image that all come from inside the source image.
    pub valid_roi: Roi,
}

/// Bisection steps that find the farthest invertible point on a border pixel's ray.
const RAY_BISECTION_STEPS: u32 = 40;

/// An axis-aligned rectangle in normalized coordinates.
#[derive(Clone, Copy, Debug)]
struct Bounds<T> {
    x0: T,
    y0: T,
    x1: T,
    y1: T,
}

impl<T: Real> Camera<T> {
    /// Intrinsics for the undistorted image of a `size` image from this camera, to be seen
    /// at `new_size`: `alpha = 0` keeps only valid pixels (the largest rectangle inscribed
    /// in the undistorted image), `alpha = 1` keeps every source pixel (the rectangle around
    /// it); in between, the intrinsics are interpolated, as OpenCV does.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] for `alpha` outside `[0, 1]`;
    /// [`Error::OutOfDomain`] when not even the principal point's neighbourhood can be
    /// undistorted (the principal point outside the image, say).
    pub fn optimal_new_intrinsics(
        &self,
        size: ImageSize,
        alpha: T,
        new_size: ImageSize,
    ) -> Result<NewIntrinsics<T>, Error> {
        if !(alpha >= T::ZERO && alpha <= T::ONE) {
            return Err(Error::invalid("alpha", "must lie in [0, 1]"));
        }
        let (inner, outer) = self.undistorted_rectangles(size)?;
        let (nw, nh) = (
            T::from_u32(new_size.width() - 1),
            T::from_u32(new_size.height() - 1),
        );
        // Projections mapping each rectangle onto the new image, then their blend.
        let fit = |b: &Bounds<T>| {
            let (fx, fy) = (nw / (b.x1 - b.x0), nh / (b.y1 - b.y0));
            (fx, fy, -fx * b.x0, -fy * b.y0)
        };
        let (i, o) = (fit(&inner), fit(&outer));
        let mix = |a: T, b: T| a * (T::ONE - alpha) + b * alpha;
        let intrinsics = Intrinsics {
            fx: mix(i.0, o.0),
            fy: mix(i.1, o.1),
            cx: mix(i.2, o.2),
            cy: mix(i.3, o.3),
        };
        if !(intrinsics.fx.is_finite()
            && intrinsics.fy.is_finite()
            && intrinsics.fx > T::ZERO
            && intrinsics.fy > T::ZERO)
        {
            return Err(Error::OutOfDomain);
        }
        // The valid pixels: the inscribed rectangle seen through the new intrinsics.
        let to_px = |x: T, y: T| {
            (
                intrinsics.fx * x + intrinsics.cx,
                intrinsics.fy * y + intrinsics.cy,
            )
        };
        let (a, b) = (to_px(inner.x0, inner.y0), to_px(inner.x1, inner.y1));
        let clamp = |v: f64, hi: u32| v.clamp(0.0, f64::from(hi)) as u32;
        let (x0, y0) = (
            clamp(ceil(a.0.to_f64()), new_size.width()),
            clamp(ceil(a.1.to_f64()), new_size.height()),
        );
        let (x1, y1) = (
            clamp(b.0.to_f64() + 1.0, new_size.width()),
            clamp(b.1.to_f64() + 1.0, new_size.height()),
        );
        let valid_roi = Roi {
            x: x0,
            y: y0,
            width: x1.saturating_sub(x0),
            height: y1.saturating_sub(y0),
        };
        Ok(NewIntrinsics {
            intrinsics,
            valid_roi,
        })
    }

    /// The inscribed and circumscribed rectangles of the undistorted image border, in
    /// normalized coordinates.
    fn undistorted_rectangles(&self, size: ImageSize) -> Result<(Bounds<T>, Bounds<T>), Error> {
        let inf = T::INFINITY;
        let mut inner = Bounds {
            x0: -inf,
            y0: -inf,
            x1: inf,
            y1: inf,
        };
        let mut outer = Bounds {
            x0: inf,
            y0: inf,
            x1: -inf,
            y1: -inf,
        };
        let (w, h) = (size.width() - 1, size.height() - 1);
        for p in crate::domain::border_pixels::<T>(size) {
            let (u, v) = T::xy(p);
            let (x, y) = self.farthest_invertible(u, v)?;
            outer = Bounds {
                x0: smaller(outer.x0, x),
                y0: smaller(outer.y0, y),
                x1: larger(outer.x1, x),
                y1: larger(outer.y1, y),
            };
            let (ui, vi) = (u.to_f64() as u32, v.to_f64() as u32);
            if ui == 0 {
                inner.x0 = larger(inner.x0, x);
            }
            if ui == w {
                inner.x1 = smaller(inner.x1, x);
            }
            if vi == 0 {
                inner.y0 = larger(inner.y0, y);
            }
            if vi == h {
                inner.y1 = smaller(inner.y1, y);
            }
        }
        if !(inner.x1 > inner.x0 && inner.y1 > inner.y0) {
            return Err(Error::OutOfDomain);
        }
        Ok((inner, outer))
    }

    /// The normalized undistorted position of distorted pixel `(u, v)`, or, when it has none,
    /// of the farthest invertible point on the segment from the principal point to it.
    fn farthest_invertible(&self, u: T, v: T) -> Result<(T, T), Error> {
        let criteria = Criteria::default();
        let solve = |t: T| {
            let k = self.intrinsics();
            let p = T::vec2(k.cx + t * (u - k.cx), k.cy + t * (v - k.cy));
            self.undistort_pixel(p, &criteria)
                .ok()
                .filter(|s| s.converged)
                .map(|s| T::xy(self.to_normalized(s.point)))
        };
        if let Some(xy) = solve(T::ONE) {
            return Ok(xy);
        }
        let (mut good, mut bad) = (T::ZERO, T::ONE);
        let mut best = solve(T::ZERO).ok_or(Error::OutOfDomain)?;
        for _ in 0..RAY_BISECTION_STEPS {
            let mid = (good + bad) * T::HALF;
            match solve(mid) {
                Some(xy) => (good, best) = (mid, xy),
                None => bad = mid,
            }
        }
        Ok(best)
    }
}
