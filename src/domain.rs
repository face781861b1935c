//! The valid (invertible) domain of the model.
//!
//! The radial part `r ↦ r·(1 + k1·r² + k2·r⁴ + k3·r⁶)` is increasing, hence invertible, up to
//! the first radius where its derivative `1 + 3k1·s + 5k2·s² + 7k3·s³` (with `s = r²`)
//! vanishes: the fold radius of Leotta, Russell and Matrai, "On the Maximum Radius of
//! Polynomial Lens Distortion" (WACV 2022). A point is valid when it lies inside that radius
//! and the full Jacobian, tangential terms included, has a positive determinant there.

use heapless::Vec;

use crate::{Camera, Distortion, ImageSize, Real};

impl<T: Real> Distortion<T> {
    /// The fold radius `r_max` in normalized coordinates: `√s` for the smallest positive root
    /// `s` of `1 + 3k1·s + 5k2·s² + 7k3·s³`, or infinity when there is none.
    ///
    /// See also [`Camera::is_valid_normalized`] for the per-point test.
    #[must_use]
    pub fn fold_radius(&self) -> T {
        // With t = 1/s the polynomial becomes the monic cubic t³ + 3k1·t² + 5k2·t + 7k3,
        // whose largest positive root gives the smallest positive s. Monic: no division by
        // a vanishing k3, and k3 = 0 (or k2 = k3 = 0) needs no special case.
        let c2 = T::from_f64(3.0) * self.k1;
        let c1 = T::from_f64(5.0) * self.k2;
        let c0 = T::from_f64(7.0) * self.k3;
        let largest = monic_cubic_real_roots(c2, c1, c0)
            .into_iter()
            .filter(|&t| t > T::ZERO)
            .fold(T::ZERO, |a, t| if t > a { t } else { a });
        if largest > T::ZERO {
            T::ONE / largest.sqrt()
        } else {
            T::INFINITY
        }
    }
}

/// Real roots of `t³ + a·t² + b·t + c`, each polished by Newton steps; at most three.
pub(crate) fn monic_cubic_real_roots<T: Real>(a: T, b: T, c: T) -> Vec<T, 3> {
    let three = T::from_f64(3.0);
    let nine = T::from_f64(9.0);
    let q = (a * a - three * b) / nine;
    let r = (T::TWO * a * a * a - nine * a * b + T::from_f64(27.0) * c) / T::from_f64(54.0);
    let shift = a / three;
    let mut roots: Vec<T, 3> = Vec::new();
    let q3 = q * q * q;
    if r * r < q3 {
        // Three real roots (trigonometric form).
        let theta = (r / q3.sqrt()).acos();
        let m = -T::TWO * q.sqrt();
        let turn = T::TWO * T::PI;
        for k in 0..3 {
            let angle = (theta + T::from_f64(f64::from(k)) * turn) / three;
            // Capacity is 3 and the loop pushes exactly 3.
            let _ = roots.push(m * angle.cos() - shift);
        }
    } else {
        // One real root (Cardano), or a repeated one.
        let big = (r.abs() + (r * r - q3).sqrt()).cbrt();
        let big = if r > T::ZERO { -big } else { big };
        let small = if big == T::ZERO { T::ZERO } else { q / big };
        let _ = roots.push(big + small - shift);
    }
    for t in roots.iter_mut() {
        *t = polish_cubic_root(a, b, c, *t);
    }
    roots
}

/// A few Newton steps on `t³ + a·t² + b·t + c` from a closed-form root.
fn polish_cubic_root<T: Real>(a: T, b: T, c: T, mut t: T) -> T {
    const POLISH_STEPS: usize = 3;
    for _ in 0..POLISH_STEPS {
        let value = ((t + a) * t + b) * t + c;
        let slope = (T::from_f64(3.0) * t + T::TWO * a) * t + b;
        if slope == T::ZERO || !slope.is_finite() {
            break;
        }
        let next = t - value / slope;
        let next_value = ((next + a) * next + b) * next + c;
        // Stop unless strictly better (a NaN is not).
        if next_value.abs() >= value.abs() || !next_value.is_finite() {
            break;
        }
        t = next;
    }
    t
}

impl<T: Real> Camera<T> {
    /// Whether a normalized ideal point lies in the valid domain: inside the fold radius,
    /// with a positive Jacobian determinant (which covers the tangential terms).
    #[must_use]
    #[inline(always)]
    pub fn is_valid_normalized(&self, point: T::Vec2) -> bool {
        let (x, y) = T::xy(point);
        self.is_valid_xy(x, y)
    }

    /// [`Camera::is_valid_normalized`] for an ideal pixel.
    #[must_use]
    pub fn is_valid_pixel(&self, ideal: T::Vec2) -> bool {
        self.is_valid_normalized(self.to_normalized(ideal))
    }

    #[inline(always)]
    pub(crate) fn is_valid_xy(&self, x: T, y: T) -> bool {
        x * x + y * y < self.fold_radius_squared()
            && self.distortion().local(x, y).determinant() > T::ZERO
    }

    /// Whether every pixel of a distorted image of this size can be undistorted: each pixel
    /// of its border has a valid preimage, found with the default criteria. The map is a
    /// homeomorphism on the valid domain, so the border enclosing its pixels suffices.
    #[must_use]
    pub fn image_in_domain(&self, size: ImageSize) -> bool {
        if size.validate().is_err() {
            return false;
        }
        let criteria = crate::Criteria::default();
        border_pixels::<T>(size).all(|p| {
            self.undistort_pixel(p, &criteria)
                .is_ok_and(|solution| solution.converged)
        })
    }
}

/// Every pixel centre on the border of an image, each once.
pub(crate) fn border_pixels<T: Real>(size: ImageSize) -> impl Iterator<Item = T::Vec2> {
    let (w, h) = (size.width, size.height);
    let at = |u: u32, v: u32| T::vec2(T::from_f64(f64::from(u)), T::from_f64(f64::from(v)));
    let top_bottom = (0..w).flat_map(move |u| {
        let bottom = if h > 1 { Some(at(u, h - 1)) } else { None };
        core::iter::once(at(u, 0)).chain(bottom)
    });
    let left_right = (1..h.saturating_sub(1)).flat_map(move |v| {
        let right = if w > 1 { Some(at(w - 1, v)) } else { None };
        core::iter::once(at(0, v)).chain(right)
    });
    top_bottom.chain(left_right)
}
