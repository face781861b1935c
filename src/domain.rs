//! The valid (invertible) domain of the model.
//!
//! The radial part `r ↦ r·(1 + k1·r² + k2·r⁴ + k3·r⁶)` is increasing, hence invertible, up to
//! the first radius where its derivative `1 + 3k1·s + 5k2·s² + 7k3·s³` (with `s = r²`)
//! vanishes: the fold radius of Leotta, Russell and Matrai, "On the Maximum Radius of
//! Polynomial Lens Distortion" (WACV 2022).
//!
//! Tangential terms can fold the model earlier, and a positive Jacobian determinant at a
//! point does not rule out a second preimage elsewhere (the property tests found one). The
//! valid domain is therefore the disk of [`Distortion::valid_radius`], on which the model is
//! provably one-to-one: its Jacobian is symmetric, with radial part `R·I + 2R'·v·vᵀ`
//! (eigenvalues `R(r²)` and `f'(r)`) and tangential part of spectral norm at most
//! `6r·(|p1| + |p2|)`. Where both radial eigenvalues exceed that bound, the Jacobian is
//! positive definite (Weyl), so on the disk the model is the gradient of a strictly convex
//! function, hence injective. Without tangential terms the disk is exactly the fold radius.
//!
//! Layer: the core. Uses [`crate::camera`] and [`crate::model`].

use crate::{Camera, Distortion, ImageSize, Real};

impl<T: Real> Distortion<T> {
    /// The fold radius `r_max` in normalized coordinates: `√s` for the smallest positive root
    /// `s` of `1 + 3k1·s + 5k2·s² + 7k3·s³`, or infinity when there is none.
    ///
    /// See also [`Distortion::valid_radius`], which also accounts for the tangential terms.
    #[must_use]
    pub fn fold_radius(&self) -> T {
        let (three, five, seven) = (T::from_f64(3.0), T::from_f64(5.0), T::from_f64(7.0));
        smallest_positive_root(T::ONE, three * self.k1, five * self.k2, seven * self.k3).sqrt()
    }

    /// The radius of the disk, centred on the principal point, on which the model is
    /// one-to-one with a positive definite Jacobian (see the module documentation): the first
    /// `r` where `min(R(r²), f'(r)) = 6r·(|p1| + |p2|)`, with `r` bounded by
    /// `(a + r²/a) / 2` (tight at `a`, the fold radius or 1) so that both conditions stay
    /// cubics in `r²`. Equal to [`Distortion::fold_radius`] when `p1 = p2 = 0`, slightly
    /// inside it otherwise, infinite when unbounded, and zero (no valid point) only for
    /// tangential coefficients of the order of 0.1 and more.
    #[must_use]
    pub fn valid_radius(&self) -> T {
        let (three, five, seven) = (T::from_f64(3.0), T::from_f64(5.0), T::from_f64(7.0));
        let fold = self.fold_radius();
        let half_c = three * (self.p1.abs() + self.p2.abs());
        if half_c == T::ZERO {
            return fold;
        }
        let a = if fold.is_finite() { fold } else { T::ONE };
        let constant = T::ONE - half_c * a;
        if constant.is_nan() || constant <= T::ZERO {
            return T::ZERO;
        }
        let slope = half_c / a;
        // The radial eigenvalue f'(r) = 1 + 3k1·s + 5k2·s² + 7k3·s³ and the other, R(s).
        let radial = smallest_positive_root(
            constant,
            three * self.k1 - slope,
            five * self.k2,
            seven * self.k3,
        );
        let other = smallest_positive_root(constant, self.k1 - slope, self.k2, self.k3);
        let s = if radial < other { radial } else { other };
        s.sqrt()
    }
}

/// The smallest positive root of `p(s) = d0 + d1·s + d2·s² + d3·s³` for `d0 > 0`, or
/// infinity.
///
/// With arithmetic and square roots only, so that `f32` stays `f32` on a single-precision
/// FPU (the closed forms need `acos`, `cos` and `cbrt`, which libm computes in `f64`): `p`
/// is monotone between its stationary points, so the first of those breakpoints (or a
/// doubled radius beyond the last) where `p ≤ 0` brackets the root, and a safeguarded
/// Newton iteration finds it to the last bits.
fn smallest_positive_root<T: Real>(d0: T, d1: T, d2: T, d3: T) -> T {
    let p = |s: T| d0 + s * (d1 + s * (d2 + s * d3));
    let mut lo = T::ZERO;
    for c in stationary_points(d1, d2, d3) {
        if c > lo {
            let value = p(c);
            if value <= T::ZERO {
                return root_in_bracket(d0, d1, d2, d3, lo, c);
            }
            // A minimum that touches zero within the rounding of p: a double root (or two
            // roots closer than the precision can tell apart), the fold.
            let size = d0.abs() + c * (d1.abs() + c * (d2.abs() + c * d3.abs()));
            if value <= T::from_f64(8.0) * T::EPSILON * size {
                return c;
            }
            lo = c;
        }
    }
    // Beyond the last stationary point p is monotone: it falls below zero only if its
    // leading term is negative.
    let leading = if d3 != T::ZERO {
        d3
    } else if d2 != T::ZERO {
        d2
    } else {
        d1
    };
    if leading >= T::ZERO || leading.is_nan() {
        return T::INFINITY;
    }
    let mut hi = if lo > T::ZERO { lo + lo } else { T::ONE };
    while p(hi) > T::ZERO {
        hi = hi + hi;
        if !hi.is_finite() {
            return T::INFINITY;
        }
    }
    root_in_bracket(d0, d1, d2, d3, lo, hi)
}

/// The positive roots of `p'(s) = d1 + 2·d2·s + 3·d3·s²`, in increasing order (each at most
/// once; the rest are zero, which callers skip).
fn stationary_points<T: Real>(d1: T, d2: T, d3: T) -> [T; 2] {
    let (a, half_b, c) = (T::from_f64(3.0) * d3, d2, d1);
    let positive = |s: T| {
        if s > T::ZERO && s.is_finite() {
            s
        } else {
            T::ZERO
        }
    };
    if a == T::ZERO {
        return [
            if half_b == T::ZERO {
                T::ZERO
            } else {
                positive(-c / (T::TWO * half_b))
            },
            T::ZERO,
        ];
    }
    let disc = half_b * half_b - a * c;
    if disc < T::ZERO || disc.is_nan() {
        return [T::ZERO; 2];
    }
    // The stable pair of roots: q/a and c/q with q = -(b/2 + sign(b/2)·√disc).
    let root = disc.sqrt();
    let q = if half_b < T::ZERO {
        root - half_b
    } else {
        -(half_b + root)
    };
    if q == T::ZERO {
        return [T::ZERO; 2];
    }
    let (s1, s2) = (positive(q / a), positive(c / q));
    if s1 < s2 {
        [s1, s2]
    } else {
        [s2, s1]
    }
}

/// The root of the cubic in `(lo, hi]`, given `p(lo) > 0 ≥ p(hi)` and `p` monotone there:
/// Newton steps, replaced by bisection whenever one would leave the bracket.
fn root_in_bracket<T: Real>(d0: T, d1: T, d2: T, d3: T, mut lo: T, mut hi: T) -> T {
    /// Enough for bisection alone to go from the widest `f64` bracket to one ulp.
    const MAX_STEPS: usize = 2200;
    let three = T::from_f64(3.0);
    let mut s = hi;
    for _ in 0..MAX_STEPS {
        let value = d0 + s * (d1 + s * (d2 + s * d3));
        if value == T::ZERO {
            return s;
        }
        if value > T::ZERO {
            lo = s;
        } else {
            hi = s;
        }
        let slope = d1 + s * (T::TWO * d2 + s * three * d3);
        let newton = s - value / slope;
        let next = if newton > lo && newton < hi {
            newton
        } else {
            lo + (hi - lo) / T::TWO
        };
        let step = (next - s).abs();
        if next == s || step <= T::EPSILON * next.abs() || next <= lo || next >= hi {
            return next;
        }
        s = next;
    }
    s
}

impl<T: Real> Camera<T> {
    /// Whether a normalized ideal point lies in the valid domain: inside
    /// [`Distortion::valid_radius`] (which accounts for the tangential terms), with a
    /// positive Jacobian determinant.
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
        x * x + y * y < self.valid_radius_squared()
            && self.distortion().local(x, y).determinant() > T::ZERO
    }

    /// Whether every pixel of a distorted image of this size can be undistorted: each pixel
    /// of its border has a valid preimage, found with the default criteria. The map is a
    /// homeomorphism on the valid domain, so the border enclosing its pixels suffices. Where
    /// the corners lie well inside the region the valid disk maps onto, that is known
    /// without solving the border.
    #[must_use]
    pub fn image_in_domain(&self, size: ImageSize) -> bool {
        self.corners_inside_inner_disk(size) || self.border_undistorts(size)
    }

    /// Whether every border pixel of an image of a valid `size` has a valid preimage, found
    /// with the default criteria.
    fn border_undistorts(&self, size: ImageSize) -> bool {
        let criteria = crate::Criteria::default();
        // The corners first: the farthest pixels, where a camera that fails usually does
        // (all 120 failures of a 1080p refinement did), for four solves instead of up to the
        // whole border. They are border pixels, so the answer is the same.
        let mut corners = size.corner_pixels_of::<T>();
        if self
            .undistort_pixels_in_place(&mut corners, &criteria)
            .status()
            .is_err()
        {
            return false;
        }
        // The batch inverse, in stack-sized blocks: it answers as `undistort_pixel` does.
        let mut block = [T::vec2(T::ZERO, T::ZERO); DOMAIN_BLOCK];
        let mut border = border_pixels::<T>(size);
        loop {
            let mut len = 0;
            for (slot, p) in block.iter_mut().zip(border.by_ref()) {
                *slot = p;
                len += 1;
            }
            if len == 0 {
                return true;
            }
            if self
                .undistort_pixels_in_place(&mut block[..len], &criteria)
                .status()
                .is_err()
            {
                return false;
            }
        }
    }

    /// Whether every corner of the image (and so all of it) lies well inside the disk that
    /// the model maps its valid disk onto at least: a check in constant time that decides
    /// [`Camera::image_in_domain`] for most cameras without solving the border.
    ///
    /// On the circle `|x| = r` of the valid radius the model moves a point to
    /// `x·R(r²) + t(x)`, whose tangential part is at most `4(|p1| + |p2|)·r²` long; it maps
    /// the valid disk one-to-one and orientation-preserving onto a region whose boundary is
    /// the image of that circle, so the region holds the disk of radius
    /// `m = r·R(r²) − 4(|p1| + |p2|)·r²` around the origin (the boundary winds once around
    /// every point nearer than `m`), and so does any smaller disk around the principal point
    /// in place of the valid one. A distorted point well inside it (here within
    /// [`INNER_DISK_SHARE`] of `m`) has its preimage in the valid disk, where the inverse
    /// finds it.
    fn corners_inside_inner_disk(&self, size: ImageSize) -> bool {
        let corners = size.corner_pixels_of::<T>().map(|corner| {
            let (x, y) = T::xy(self.to_normalized(corner));
            x * x + y * y
        });
        let farthest = corners
            .iter()
            .fold(T::ZERO, |a, &b| if b > a { b } else { a });
        // Any disk inside the valid one will do: an unbounded valid radius is cut to twice
        // the corners' distance.
        let inner = self.inner_disk_radius(T::from_f64(4.0) * farthest);
        // A NaN fails both comparisons.
        let limit = T::from_f64(INNER_DISK_SHARE) * inner;
        inner > T::ZERO && farthest < limit * limit
    }

    /// The radius `m = r·R(r²) − 4(|p1| + |p2|)·r²` of the disk that the valid disk, cut to
    /// squared radius `bound`, maps onto at least (see
    /// [`Camera::corners_inside_inner_disk`]); not positive when there is none.
    fn inner_disk_radius(&self, bound: T) -> T {
        let r2 = self.valid_radius_squared();
        let r2 = if r2 < bound { r2 } else { bound };
        let d = self.distortion();
        let radial = T::ONE + r2 * (d.k1 + r2 * (d.k2 + r2 * d.k3));
        let tangential = T::from_f64(4.0) * (d.p1.abs() + d.p2.abs()) * r2;
        r2.sqrt() * radial - tangential
    }

    /// This camera with its five coefficients scaled by the largest factor `s` in `[0, 1]`
    /// (found by bisection to within [`SCALE_INTO_DOMAIN_TOLERANCE`]) for which the whole
    /// image of `size` lies in the valid domain, and `s`. A camera already in the domain comes
    /// back unchanged with `s = 1`; zero distortion (`s = 0`) is always valid. For estimates
    /// (a network's, say) whose distortion folds inside the image.
    ///
    /// # Errors
    /// [`crate::Error::InvalidArgument`] when a scaled coefficient is not finite (it cannot be
    /// for a valid camera: kept for the signature).
    pub fn scaled_into_domain(&self, size: ImageSize) -> Result<(Camera<T>, T), crate::Error> {
        if self.image_in_domain(size) {
            return Ok((*self, T::ONE));
        }
        let d = *self.distortion();
        let scaled = |s: T| {
            self.with_distortion(Distortion {
                k1: d.k1 * s,
                k2: d.k2 * s,
                k3: d.k3 * s,
                p1: d.p1 * s,
                p2: d.p2 * s,
            })
        };
        let (mut lo, mut hi) = (T::ZERO, T::ONE);
        let tolerance = T::from_f64(SCALE_INTO_DOMAIN_TOLERANCE);
        while hi - lo > tolerance {
            let mid = (lo + hi) * T::HALF;
            if scaled(mid)?.image_in_domain(size) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Ok((scaled(lo)?, lo))
    }
}

#[cfg(any(feature = "refine", feature = "synth"))]
impl Camera<f64> {
    /// Whether the valid domain holds the image grown by `margin` pixels on every side.
    pub(crate) fn covers_with_margin(&self, size: ImageSize, margin: u32) -> bool {
        self.with_margin(size, margin)
            .is_some_and(|(c, grown)| c.image_in_domain(grown))
    }

    /// The image grown by `margin` pixels on each side, and the camera of that larger image
    /// (its principal point moved by the margin); `None` when the sizes overflow.
    pub(crate) fn with_margin(
        &self,
        size: ImageSize,
        margin: u32,
    ) -> Option<(Camera<f64>, ImageSize)> {
        let k = self.intrinsics();
        let m = f64::from(margin);
        let shifted = Camera::new(
            crate::Intrinsics {
                cx: k.cx + m,
                cy: k.cy + m,
                ..*k
            },
            *self.distortion(),
        )
        .ok()?;
        let grown = ImageSize::new(
            size.width().checked_add(2 * margin)?,
            size.height().checked_add(2 * margin)?,
        )
        .ok()?;
        Some((shifted, grown))
    }
}

/// The share of the inner disk ([`Camera::image_in_domain`]'s constant-time check) within
/// which the corners must lie: a margin for rounding and for the inverse's iterations
/// near the fold.
const INNER_DISK_SHARE: f64 = 0.99;

/// Border pixels [`Camera::image_in_domain`] solves at a time, in a stack buffer.
const DOMAIN_BLOCK: usize = 64;

/// How close [`Camera::scaled_into_domain`] brings its factor to the largest valid one.
pub const SCALE_INTO_DOMAIN_TOLERANCE: f64 = 1e-3;

/// Every pixel centre on the border of an image, each once.
pub(crate) fn border_pixels<T: Real>(size: ImageSize) -> impl Iterator<Item = T::Vec2> {
    let (w, h) = (size.width(), size.height());
    let at = |u: u32, v: u32| T::vec2(T::from_u32(u), T::from_u32(v));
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

#[cfg(test)]
mod tests {
    use super::*;

    /// `-(s - a)(s - b)(s - c)` expanded: `d0 = abc > 0` for the cases below.
    fn with_roots(a: f64, b: f64, c: f64) -> [f64; 4] {
        [a * b * c, -(a * b + b * c + a * c), a + b + c, -1.0]
    }

    #[test]
    fn the_cubic_s_smallest_positive_root_is_found_to_the_precision() {
        // (coefficients d0..d3, the smallest positive root or infinity)
        let cases = [
            (with_roots(0.5, 2.0, 3.0), 0.5),
            (with_roots(-1.0, -2.0, 0.7), 0.7),
            (with_roots(3.0, 0.9, 4.0), 0.9),
            (with_roots(1.2, 1.2, 5.0), 1.2), // a double root, touched
            ([1.0, -2.0, 0.0, 0.0], 0.5),     // linear
            ([1.0, 0.0, -4.0, 0.0], 0.5),     // quadratic
            ([1.0, 0.3, 0.1, 0.01], f64::INFINITY),
            ([1.0, -0.3, 0.0, 0.05], f64::INFINITY), // a positive minimum
            // 1 - 1.2 s + 0.15 s²: the smaller root of the quadratic formula.
            ([1.0, -1.2, 0.15, 0.0], (1.2 - 0.84f64.sqrt()) / 0.3),
            ([1.0, 0.0, 0.0, -1e-6], 100.0),
            ([1.0, -1e6, 0.0, 0.0], 1e-6),
        ];
        for (k, (d, expected)) in cases.into_iter().enumerate() {
            let found = smallest_positive_root(d[0], d[1], d[2], d[3]);
            if expected.is_infinite() {
                assert!(found.is_infinite(), "case {k}: {found}");
            } else {
                // A double root is only determined to about the square root of the precision.
                let tolerance = if k == 3 { 1e-7 } else { 4.0 * f64::EPSILON };
                assert!(
                    (found - expected).abs() <= tolerance * expected,
                    "case {k}: {found}"
                );
            }
            let d32 = d.map(|v| v as f32);
            let found32 = smallest_positive_root(d32[0], d32[1], d32[2], d32[3]);
            if expected.is_infinite() {
                assert!(found32.is_infinite(), "f32 case {k}: {found32}");
            } else {
                let tolerance = if k == 3 { 1e-3 } else { 1e-5 };
                let error = (f64::from(found32) - expected).abs();
                assert!(error <= tolerance * expected, "f32 case {k}: {found32}");
            }
        }
    }

    /// The constant-time check never says yes where solving the border says no, for f64
    /// and f32 cameras from mild to folding, tangential terms up to the paper's; and it
    /// decides a fair share of them.
    fn inner_disk_agrees_with_the_border<T: Real>() {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut uniform = |lo: f64, hi: f64| {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            lo + (hi - lo) * ((state >> 11) as f64 / (1u64 << 53) as f64)
        };
        let (mut decided, mut inside, mut tried) = (0, 0, 0);
        for _ in 0..3000 {
            let size =
                ImageSize::new(uniform(16.0, 120.0) as u32, uniform(16.0, 120.0) as u32).unwrap();
            let (w, h) = (f64::from(size.width()), f64::from(size.height()));
            let f = 0.5 * w / (0.5 * uniform(30.0, 150.0)).to_radians().tan();
            let t = |v: f64| T::from_f64(v);
            let Ok(camera) = Camera::new(
                crate::Intrinsics {
                    fx: t(f),
                    fy: t(f * uniform(0.9, 1.1)),
                    cx: t(uniform(0.3, 0.7) * w),
                    cy: t(uniform(0.3, 0.7) * h),
                },
                Distortion {
                    k1: t(uniform(-1.0, 1.0)),
                    k2: t(uniform(-1.0, 1.0)),
                    k3: t(uniform(-1.0, 1.0)),
                    p1: t(uniform(-0.03, 0.03)),
                    p2: t(uniform(-0.03, 0.03)),
                },
            ) else {
                continue;
            };
            tried += 1;
            // The inverse finds every point at the share of the inner disk, in 32
            // directions, for the valid disk cut to radius 2 (any smaller disk will do).
            let inner = camera.inner_disk_radius(t(4.0));
            if inner > T::ZERO {
                for i in 0..32 {
                    let angle = f64::from(i) * core::f64::consts::TAU / 32.0;
                    let rho = t(INNER_DISK_SHARE) * inner;
                    let point = T::vec2(rho * t(angle.cos()), rho * t(angle.sin()));
                    let pixel = camera.to_pixel(point);
                    assert!(
                        camera
                            .undistort_pixel(pixel, &crate::Criteria::default())
                            .is_ok(),
                        "{camera:?}: no preimage found at {point:?}"
                    );
                }
            }
            let solved = camera.border_undistorts(size);
            inside += usize::from(solved);
            if camera.corners_inside_inner_disk(size) {
                decided += 1;
                assert!(solved, "{camera:?} at {size:?}");
            }
        }
        assert!(tried > 2500, "{tried} cameras");
        assert!(
            2 * decided > inside,
            "{decided} of the {inside} of {tried} inside"
        );
    }

    #[test]
    fn the_inner_disk_check_agrees_with_solving_the_border() {
        inner_disk_agrees_with_the_border::<f64>();
        inner_disk_agrees_with_the_border::<f32>();
    }
}
