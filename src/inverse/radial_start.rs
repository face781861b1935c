//! A start for the batch inverse close to its answer, so that Newton needs fewer steps.
//!
//! The radial part maps a radius `r` to `ρ = r·R(r²)`, increasing on the valid disk. Once per
//! batch, its inverse is fitted over the batch's targets as `r ≈ ρ·q(ρ²/ρ_hi²)`, with `q` a
//! polynomial of degree [`DEGREE`] fitted by least squares at [`NODES`] radii. A target's
//! start is its radial inverse, corrected once for the tangential terms evaluated there.
//!
//! For the strong benchmark lens the start lies within 0.1 px of the answer over the whole
//! 1920×1080 image, and two Newton steps reach 1e-12 px where four were needed from the
//! target itself. The start only saves steps: every answer is still checked against the
//! criteria, and a point that does not converge from it is solved again from its target by
//! the damped solver.

use crate::{Distortion, Real};

/// Degree of the fitted polynomial `q`.
const DEGREE: usize = 4;
/// Coefficients of `q`.
const TERMS: usize = DEGREE + 1;
/// Radii at which the inverse is fitted, evenly spaced in `r` over the batch's reach.
const NODES: usize = 24;
/// Bisection steps that find the radius whose image is the batch's reach (to 2⁻⁵⁰ of it).
const REACH_BISECTIONS: u32 = 50;
/// Doublings of the radius tried when the valid disk is unbounded.
const MAX_DOUBLINGS: u32 = 64;
/// The fit stops at this fraction of the valid radius: at the fold the inverse has a
/// square-root singularity that no polynomial follows, and targets beyond it have no answer.
const FOLD_MARGIN: f64 = 0.9;

/// The fitted radial inverse of one batch: `r ≈ ρ·q(min(ρ² / ρ_hi², 1))`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct RadialStart<T> {
    /// Coefficients of `q`, lowest degree first.
    q: [T; TERMS],
    /// `1 / ρ_hi²`.
    inv_reach_sq: T,
}

impl<T: Real> RadialStart<T> {
    /// Fits the inverse over normalized target radii up to `√reach_sq`, within the valid disk
    /// of radius² `valid_radius_sq`, in `T` (least squares by Householder QR, which `f32`
    /// conditions allow where the normal equations would not).
    ///
    /// `None` when there is nothing to fit (no reach, no valid disk) or the fit fails; the
    /// batch then starts each point at its target.
    pub fn fit(d: &Distortion<T>, valid_radius_sq: T, reach_sq: T) -> Option<Self> {
        let reach = reach_sq.sqrt();
        let valid = valid_radius_sq.sqrt();
        if !(reach > T::ZERO && reach.is_finite() && valid > T::ZERO) {
            return None;
        }
        let (k1, k2, k3) = (d.k1, d.k2, d.k3);
        let image = |r: T| {
            let s = r * r;
            r * (T::ONE + s * (k1 + s * (k2 + s * k3)))
        };
        let r_hi = radius_reaching(image, reach, T::from_f64(FOLD_MARGIN) * valid)?;
        let rho_hi = image(r_hi);
        if !(rho_hi > T::ZERO && rho_hi.is_finite()) {
            return None;
        }
        let inv_reach_sq = T::ONE / (rho_hi * rho_hi);
        // Least squares for Σ (ρ·q(σ) - r)² over the nodes.
        let mut a = [[T::ZERO; TERMS]; NODES];
        let mut b = [T::ZERO; NODES];
        let step = r_hi / T::from_usize(NODES);
        for (j, (row, target)) in a.iter_mut().zip(&mut b).enumerate() {
            let r = step * T::from_usize(j + 1);
            let rho = image(r);
            let sigma = rho * rho * inv_reach_sq;
            let mut power = rho;
            for value in row.iter_mut() {
                *value = power;
                power *= sigma;
            }
            *target = r;
        }
        Some(RadialStart {
            q: least_squares(a, b)?,
            inv_reach_sq,
        })
    }

    /// The start for normalized target `(tx, ty)`.
    #[inline(always)]
    pub fn start(&self, d: &Distortion<T>, tx: T, ty: T) -> (T, T) {
        let (x, y) = self.radial_inverse(tx, ty);
        let (ax, ay) = d.tangential_xy(x, y);
        self.radial_inverse(tx - ax, ty - ay)
    }

    #[inline(always)]
    fn radial_inverse(&self, x: T, y: T) -> (T, T) {
        let sigma = (x * x + y * y) * self.inv_reach_sq;
        let sigma = if sigma < T::ONE { sigma } else { T::ONE };
        let mut q = self.q[DEGREE];
        for k in (0..DEGREE).rev() {
            q = q * sigma + self.q[k];
        }
        (x * q, y * q)
    }
}

/// The radius in `(0, limit]` whose image is `reach`, or `limit` itself when that disk maps
/// inside `reach`; `image` is increasing there.
fn radius_reaching<T: Real>(image: impl Fn(T) -> T, reach: T, limit: T) -> Option<T> {
    let mut hi = limit;
    if !hi.is_finite() {
        hi = T::ONE;
        let mut doublings = 0;
        while image(hi) < reach {
            doublings += 1;
            if doublings > MAX_DOUBLINGS {
                return None;
            }
            hi = hi + hi;
        }
    } else if image(hi) <= reach {
        return Some(hi);
    }
    let mut lo = T::ZERO;
    for _ in 0..REACH_BISECTIONS {
        let mid = (lo + hi) / T::TWO;
        if image(mid) < reach {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(hi)
}

/// The least-squares solution of the overdetermined `a·x ≈ b` (`M ≥ N` rows) by Householder
/// QR; `None` when `a`'s columns are numerically dependent or a value is not finite.
fn least_squares<T: Real, const M: usize, const N: usize>(
    mut a: [[T; N]; M],
    mut b: [T; M],
) -> Option<[T; N]> {
    let mut diagonal = [T::ZERO; N];
    for j in 0..N {
        // The reflection that takes column j's entries from row j down onto row j.
        let norm = (j..M)
            .map(|i| a[i][j] * a[i][j])
            .fold(T::ZERO, |s, v| s + v)
            .sqrt();
        if !(norm > T::ZERO && norm.is_finite()) {
            return None;
        }
        let alpha = if a[j][j] > T::ZERO { -norm } else { norm };
        a[j][j] -= alpha;
        let h: [T; M] = core::array::from_fn(|i| if i < j { T::ZERO } else { a[i][j] });
        let v_sq = h.iter().fold(T::ZERO, |s, &v| s + v * v);
        // x ← x − 2·h·(h·x)/(h·h), on column k of a and on b.
        let reflect = |x: &mut [T; M]| {
            let dot = h
                .iter()
                .zip(x.iter())
                .fold(T::ZERO, |s, (&u, &v)| s + u * v);
            let f = T::TWO * dot / v_sq;
            for (xi, &hi) in x.iter_mut().zip(&h) {
                *xi -= f * hi;
            }
        };
        for k in j + 1..N {
            let mut column: [T; M] = core::array::from_fn(|i| a[i][k]);
            reflect(&mut column);
            for (row, v) in a.iter_mut().zip(column) {
                row[k] = v;
            }
        }
        reflect(&mut b);
        diagonal[j] = alpha;
    }
    // R·x = (Qᵀb)[..N], R's diagonal in `diagonal` and its upper part in `a`.
    let mut x = [T::ZERO; N];
    for j in (0..N).rev() {
        let mut sum = b[j];
        for k in j + 1..N {
            sum -= a[j][k] * x[k];
        }
        x[j] = sum / diagonal[j];
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn strong() -> Distortion<f64> {
        Distortion {
            k1: -0.28,
            k2: 0.09,
            k3: -0.012,
            p1: 0.0007,
            p2: -0.0004,
        }
    }

    #[test]
    fn the_start_lies_close_to_the_answer() {
        let d = strong();
        let valid_sq = d.valid_radius().powi(2);
        let ideal = [
            (0.0, 0.0),
            (0.3, -0.2),
            (-0.9, 0.5),
            (1.0, 0.56),
            (0.05, 0.9),
        ];
        let targets = ideal.map(|(x, y)| {
            let (dx, dy) = d.displacement_xy(x, y);
            (x + dx, y + dy)
        });
        let reach_sq = targets
            .iter()
            .map(|(x, y)| x * x + y * y)
            .fold(0.0, f64::max);
        let start = RadialStart::fit(&d, valid_sq, reach_sq).expect("fits");
        for ((x, y), (tx, ty)) in ideal.into_iter().zip(targets) {
            let (sx, sy) = start.start(&d, tx, ty);
            // Normalized units: 1e-4 is a tenth of a pixel at f = 1000.
            assert!(
                (sx - x).hypot(sy - y) < 1e-4,
                "({x}, {y}) started at ({sx}, {sy})"
            );
        }
    }

    #[test]
    fn the_start_of_the_benchmark_lens_is_within_a_fifth_of_a_pixel() {
        // benches/points.rs: 1920×1080, 90° H-FOV (f = 960 px), the strong lens.
        let d = strong();
        let f = 960.0;
        let ideal: Vec<(f64, f64)> = (0..=54)
            .flat_map(|j| {
                (0..=96)
                    .map(move |i| ((i as f64 * 20.0 - 959.5) / f, (j as f64 * 20.0 - 539.5) / f))
            })
            .collect();
        let targets: Vec<(f64, f64)> = ideal
            .iter()
            .map(|&(x, y)| {
                let (dx, dy) = d.displacement_xy(x, y);
                (x + dx, y + dy)
            })
            .collect();
        let reach_sq = targets
            .iter()
            .map(|(x, y)| x * x + y * y)
            .fold(0.0, f64::max);
        let start = RadialStart::fit(&d, d.valid_radius().powi(2), reach_sq).expect("fits");
        let worst = ideal
            .iter()
            .zip(&targets)
            .map(|(&(x, y), &(tx, ty))| {
                let (sx, sy) = start.start(&d, tx, ty);
                f * (sx - x).hypot(sy - y)
            })
            .fold(0.0, f64::max);
        // Measured: 0.10 px at worst over the image.
        assert!(worst < 0.2, "{worst} px");
    }

    #[test]
    fn the_f32_fit_of_the_benchmark_lens_starts_within_a_fifth_of_a_pixel() {
        let d = strong();
        let d32 = Distortion {
            k1: d.k1 as f32,
            k2: d.k2 as f32,
            k3: d.k3 as f32,
            p1: d.p1 as f32,
            p2: d.p2 as f32,
        };
        let f = 960.0;
        let mut worst = 0.0f64;
        let mut points = Vec::new();
        for j in 0..=54 {
            for i in 0..=96 {
                let (x, y) = ((i as f64 * 20.0 - 959.5) / f, (j as f64 * 20.0 - 539.5) / f);
                let (dx, dy) = d.displacement_xy(x, y);
                points.push(((x, y), ((x + dx) as f32, (y + dy) as f32)));
            }
        }
        let reach_sq = points
            .iter()
            .map(|(_, (x, y))| x * x + y * y)
            .fold(0.0f32, f32::max);
        let start = RadialStart::fit(&d32, d32.valid_radius().powi(2), reach_sq).expect("fits");
        for ((x, y), (tx, ty)) in points {
            let (sx, sy) = start.start(&d32, tx, ty);
            worst = worst.max(f * (f64::from(sx) - x).hypot(f64::from(sy) - y));
        }
        assert!(worst < 0.2, "{worst} px");
    }

    #[test]
    fn nothing_to_fit_gives_no_start() {
        let d = strong();
        let valid_sq = d.valid_radius().powi(2);
        assert!(RadialStart::fit(&d, valid_sq, 0.0).is_none());
        assert!(RadialStart::fit(&d, valid_sq, f64::NAN).is_none());
        assert!(RadialStart::fit(&d, valid_sq, f64::INFINITY).is_none());
        assert!(RadialStart::fit(&d, 0.0, 1.0).is_none());
    }

    #[test]
    fn targets_beyond_the_valid_disk_fit_up_to_near_its_edge() {
        let d = Distortion {
            k1: -0.4,
            ..Distortion::NONE
        };
        let valid = d.valid_radius();
        let start = RadialStart::fit(&d, valid * valid, 100.0).expect("fits");
        let r = 0.5 * valid;
        let rho = r * (1.0 - 0.4 * r * r);
        let (x, _) = start.start(&d, rho, 0.0);
        // Near a fold the inverse is steep and the fit coarser, but still far closer to the
        // answer than the target itself.
        assert!(
            (x - r).abs() < 0.1 * (rho - r).abs(),
            "{x} vs {r} (target {rho})"
        );
    }
}
