//! The paper's adaptive distortion ranges (Deep-BrownConrady, section III-C).
//!
//! A coefficient's range is the interval of values for which a point of interest (the
//! top-left pixel by default) moves at most a budget of pixels, with the coefficients chosen
//! so far held fixed. Each distorted coordinate is affine in any single coefficient, so the
//! displacement is convex in it and the range is one interval, found here by bisection.
//!
//! Layer: the core. Uses [`crate::camera`], [`crate::model`] and [`crate::domain`].

use crate::{Camera, Distortion, Error, ImageSize, Real};

/// One of the five coefficients.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Coefficient {
    /// Radial r².
    K1,
    /// Radial r⁴.
    K2,
    /// Radial r⁶.
    K3,
    /// Tangential p1.
    P1,
    /// Tangential p2.
    P2,
}

impl Coefficient {
    /// All five, in OpenCV's order.
    pub const ALL: [Coefficient; 5] = [
        Coefficient::K1,
        Coefficient::K2,
        Coefficient::K3,
        Coefficient::P1,
        Coefficient::P2,
    ];

    /// The coefficient's value in `d`.
    #[must_use]
    pub fn get<T: Real>(self, d: &Distortion<T>) -> T {
        match self {
            Coefficient::K1 => d.k1,
            Coefficient::K2 => d.k2,
            Coefficient::K3 => d.k3,
            Coefficient::P1 => d.p1,
            Coefficient::P2 => d.p2,
        }
    }

    /// `d` with this coefficient set to `value`.
    #[must_use]
    pub fn set<T: Real>(self, mut d: Distortion<T>, value: T) -> Distortion<T> {
        *match self {
            Coefficient::K1 => &mut d.k1,
            Coefficient::K2 => &mut d.k2,
            Coefficient::K3 => &mut d.k3,
            Coefficient::P1 => &mut d.p1,
            Coefficient::P2 => &mut d.p2,
        } = value;
        d
    }
}

/// How far a point of interest may move.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShiftBudget<T: Real = f64> {
    /// Largest allowed displacement `|distort(p) - p|`, pixels.
    pub max_shift_px: T,
    /// The ideal pixel `p` it applies to.
    pub point_of_interest: T::Vec2,
}

impl<T: Real> ShiftBudget<T> {
    /// A budget for the top-left pixel (0, 0), the paper's choice.
    #[must_use]
    pub fn at_top_left(max_shift_px: T) -> Self {
        ShiftBudget {
            max_shift_px,
            point_of_interest: T::vec2(T::ZERO, T::ZERO),
        }
    }
}

/// When the bisection stops.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BisectionCriteria<T: Real = f64> {
    /// Stop when the displacement at an end is within this of the budget, pixels.
    pub tolerance_px: T,
    /// Most bisection (and bracketing) steps per end.
    pub max_iterations: u32,
}

impl<T: Real> Default for BisectionCriteria<T> {
    /// 1e-9 px in f64, 1e-3 px in f32; 2000 steps (enough to bracket any finite `f64`).
    fn default() -> Self {
        BisectionCriteria {
            tolerance_px: T::INTERVAL_TOLERANCE_PX,
            max_iterations: 2000,
        }
    }
}

/// A coefficient range `[lo, hi]`, and how close each end came to the budget.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interval<T: Real = f64> {
    /// Lower end; `-∞` when the coefficient does not move the point of interest.
    pub lo: T,
    /// Upper end; `+∞` when the coefficient does not move the point of interest.
    pub hi: T,
    /// `budget - displacement(lo)` in pixels (≥ 0; ∞ at an infinite end).
    pub lo_slack_px: T,
    /// `budget - displacement(hi)` in pixels (≥ 0; ∞ at an infinite end).
    pub hi_slack_px: T,
}

impl<T: Real> Interval<T> {
    /// Whether both ends are finite.
    #[must_use]
    pub fn is_bounded(&self) -> bool {
        self.lo.is_finite() && self.hi.is_finite()
    }
}

impl<T: Real> Camera<T> {
    /// The interval of `coefficient`, containing its current value, within which the point
    /// of interest moves at most the budget; the other coefficients stay as they are.
    /// At a finite end the displacement equals the budget to within the criteria's tolerance
    /// (or to the float resolution of the coefficient, when that is coarser), and it never
    /// exceeds the budget inside.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] when the budget is not positive and finite, the point of
    /// interest is not finite, or the point already moves more than the budget.
    pub fn coefficient_interval(
        &self,
        coefficient: Coefficient,
        budget: &ShiftBudget<T>,
        criteria: &BisectionCriteria<T>,
    ) -> Result<Interval<T>, Error> {
        crate::error::ensure_positive("max_shift_px", budget.max_shift_px)?;
        let (px, py) = T::xy(budget.point_of_interest);
        if !(px.is_finite() && py.is_finite()) {
            return Err(Error::invalid("point_of_interest", "must be finite"));
        }
        let current = coefficient.get(self.distortion());
        let poi = self.to_normalized(budget.point_of_interest);
        let shift = |value: T| {
            let d = coefficient.set(*self.distortion(), value);
            self.normalized_length_px(d.displacement(poi))
        };
        let current_shift = shift(current);
        if current_shift > budget.max_shift_px || !current_shift.is_finite() {
            return Err(Error::invalid(
                "max_shift_px",
                "is smaller than the point of interest's current displacement",
            ));
        }
        let (lo, lo_slack_px) = bisect_end(&shift, current, -T::ONE, budget.max_shift_px, criteria);
        let (hi, hi_slack_px) = bisect_end(&shift, current, T::ONE, budget.max_shift_px, criteria);
        Ok(Interval {
            lo,
            hi,
            lo_slack_px,
            hi_slack_px,
        })
    }

    /// The paper's "change the focal length so that no black pixels appear": the largest
    /// scale `s` such that a pinhole image with focal lengths `s·fx, s·fy` (same principal
    /// point), warped into this distorted camera, samples only inside the source image
    /// `[0, width - 1] × [0, height - 1]` at every pixel centre.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] for a principal point not strictly inside
    /// the image; [`Error::OutOfDomain`] when part of the image cannot be undistorted.
    pub fn focal_scale_without_black_pixels(&self, size: ImageSize) -> Result<T, Error> {
        let k = *self.intrinsics();
        let right = T::from_u32(size.width() - 1);
        let bottom = T::from_u32(size.height() - 1);
        if !(k.cx > T::ZERO && k.cx < right) {
            return Err(Error::invalid("cx", "must lie strictly inside the image"));
        }
        if !(k.cy > T::ZERO && k.cy < bottom) {
            return Err(Error::invalid("cy", "must lie strictly inside the image"));
        }
        // Room from the principal point to each edge, in pixels.
        let room = |offset: T, before: T, after: T| if offset > T::ZERO { after } else { before };
        let criteria = crate::Criteria::default();
        let mut scale = T::INFINITY;
        for pixel in crate::domain::border_pixels::<T>(size) {
            let ideal = self.undistort_pixel(pixel, &criteria)?.into_point()?;
            let (x, y) = T::xy(self.to_normalized(ideal));
            for (offset, f, before, after) in [
                (x, k.fx, k.cx, right - k.cx),
                (y, k.fy, k.cy, bottom - k.cy),
            ] {
                let reach = (f * offset).abs();
                if reach > T::ZERO {
                    let limit = room(offset, before, after) / reach;
                    if limit < scale {
                        scale = limit;
                    }
                }
            }
        }
        Ok(scale)
    }
}

/// Walks from `inside` (within budget) in `direction` to the value where `shift` reaches the
/// budget: brackets by doubling, then bisects. Returns the last value within budget and its
/// slack, or an infinite end when no finite value leaves the budget.
fn bisect_end<T: Real>(
    shift: &impl Fn(T) -> T,
    mut inside: T,
    direction: T,
    budget: T,
    criteria: &BisectionCriteria<T>,
) -> (T, T) {
    let start = inside;
    let mut step = T::ONE;
    let mut outside = start + direction * step;
    let mut iterations = 0;
    // Bracket: double the step until the budget is exceeded or the values overflow.
    while shift(outside) <= budget {
        inside = outside;
        step = step + step;
        outside = start + direction * step;
        iterations += 1;
        if !outside.is_finite() || iterations >= criteria.max_iterations {
            return (direction * T::INFINITY, T::INFINITY);
        }
    }
    // Bisect between the last value within budget and the first beyond it.
    let mut slack = budget - shift(inside);
    while slack > criteria.tolerance_px && iterations < criteria.max_iterations {
        iterations += 1;
        let mid = inside + (outside - inside) * T::HALF;
        if mid == inside || mid == outside {
            break; // adjacent floats: the resolution of the coefficient is reached
        }
        let s = shift(mid);
        if s <= budget {
            inside = mid;
            slack = budget - s;
        } else {
            outside = mid;
        }
    }
    (inside, slack)
}
