//! The plumb-line solve: Levenberg-Marquardt over a subset of (k1, k2, k3, p1, p2, cx, cy)
//! minimizing the distances of undistorted edge points to their segments' fitted lines
//! (Devernay and Faugeras, "Straight lines have to be straight", 2001), robustly (Cauchy
//! loss), with a Gaussian prior around the starting camera, and never leaving the valid
//! domain of the whole image.
//!
//! Each residual is the distance of an undistorted point from its line divided by how much
//! the undistortion magnifies a step of the distorted point across the line there: the edge
//! noise lives in the image's own pixels, and measured in undistorted pixels a camera that
//! shrinks the image's border (less barrel, more pincushion) would make every residual
//! there smaller and look straighter for it. Within one solve the magnifications are those
//! of its starting camera (so that the cost the steps see is the one they lower; the
//! rounds of cutting and solving start each solve where the last one ended), while a cost
//! that compares cameras ([`Problem::posterior_cost`], [`Problem::rms`]) takes each
//! camera's own.
//!
//! Parameters are solved for in whitened units: `θ = θ₀ + σ ⊙ u`, where `θ₀` is the prior
//! (the network's camera) and `σ` the prior's standard deviations, so the prior's residuals
//! are `u` itself. Derivatives of an undistorted point `x` (solving `d(x; k) = y`,
//! `y = (q - c) / f`) follow from the implicit function theorem:
//! `∂x/∂k = -J⁻¹ ∂d/∂k`, `∂x/∂c = -J⁻¹ / f`.

use glam::{DMat2, DVec2};

use super::segments::{fit_line, sagitta, Segment};
use crate::parameters::Parameter;
use crate::{Camera, Criteria, Distortion, ImageSize, Intrinsics};

/// The parameters the solve can free, in its order: all the network's but the H-FOV (k1,
/// k2, k3, p1, p2, cx, cy).
pub(crate) const FREED: [Parameter; PARAMETERS] = {
    let mut freed = [Parameter::K1; PARAMETERS];
    let mut i = 0;
    while i < PARAMETERS {
        freed[i] = Parameter::ALL[i + 1];
        i += 1;
    }
    freed
};

/// Number of parameters the solve can free.
pub(crate) const PARAMETERS: usize = 7;

/// The position of `p` in the solve's vectors ([`FREED`]); the H-FOV has none and is not
/// passed here.
pub(crate) const fn slot(p: Parameter) -> usize {
    p.index() - 1
}

/// Which parameters a solve frees, in the order of [`FREED`].
pub(crate) type Free = [bool; PARAMETERS];

/// k1 and k2 only.
pub(crate) const RADIAL_PAIR: Free = [true, true, false, false, false, false, false];
/// All seven.
pub(crate) const ALL: Free = [true; PARAMETERS];

/// Marquardt's damping bounds and steps.
const INITIAL_DAMPING: f64 = 1e-3;
const MAX_DAMPING: f64 = 1e10;
const DAMPING_FACTOR: f64 = 10.0;
/// The smallest magnification a residual is divided by (see the module docs): a camera
/// about to fold has none across its fold.
const MIN_MAGNIFICATION: f64 = 1e-6;
/// A step that lowers the cost by less than this (relative) ends the solve.
const RELATIVE_DECREASE: f64 = 1e-7;

/// What the solve works with.
pub(crate) struct Problem<'a> {
    pub segments: &'a [Segment],
    pub size: ImageSize,
    /// The solution's valid domain must cover the image grown by this many pixels on
    /// each side.
    pub domain_margin_px: u32,
    /// The prior mean and starting camera's fx, fy.
    pub prior: &'a Camera<f64>,
    /// Prior standard deviations of the seven parameters.
    pub sigma: [f64; PARAMETERS],
    /// Assumed noise of an edge point, pixels.
    pub edge_noise_px: f64,
    /// Cauchy scale, in multiples of the edge noise.
    pub cauchy_scale: f64,
    /// Independent points a segment counts as, at most: the errors of neighbouring edge
    /// points are correlated (blur, texture, rendering), so a long segment knows less
    /// than its point count suggests.
    pub points_per_segment: f64,
}

/// A solve's result.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Solution {
    pub camera: Camera<f64>,
    /// Whitened offsets from the prior.
    pub u: [f64; PARAMETERS],
    pub iterations: u32,
    /// Standard deviation of the corner positions after the solve, relative to the prior's.
    pub posterior_ratio: f64,
    /// Root-mean-square standard deviation of the ideal positions of the image corners
    /// after the solve, pixels.
    pub corner_sd_px: f64,
    /// Posterior standard deviation of each parameter, relative to its prior's (1 for a
    /// parameter held fixed).
    pub posterior_sd: [f64; PARAMETERS],
}

/// The cost at one point of the search, with what computing it undistorted.
struct Evaluation {
    cost: f64,
    camera: Camera<f64>,
    /// The segment points undistorted through `camera`.
    solved: Vec<DVec2>,
}

/// Line residuals and their derivatives with respect to `u`, for one camera.
struct Linearization {
    residuals: Vec<f64>,
    /// Weight of each residual: a segment counts as at most
    /// `Problem::points_per_segment` independent points.
    weights: Vec<f64>,
    /// What each residual was divided by (see the module docs).
    magnifications: Vec<f64>,
    /// Derivatives of the residuals, the magnifications held fixed.
    jacobian: Vec<[f64; PARAMETERS]>,
}

impl Problem<'_> {
    /// The prior's seven values.
    fn theta0(&self) -> [f64; PARAMETERS] {
        solved_values(self.prior)
    }

    /// The whitened offsets of `camera` (its focal lengths are not solved for).
    pub fn offsets(&self, camera: &Camera<f64>) -> [f64; PARAMETERS] {
        let t = solved_values(camera);
        let t0 = self.theta0();
        core::array::from_fn(|j| (t[j] - t0[j]) / self.sigma[j])
    }

    /// The camera at whitened offsets `u`.
    pub fn camera(&self, u: &[f64; PARAMETERS]) -> Option<Camera<f64>> {
        let t0 = self.theta0();
        let t: [f64; PARAMETERS] = core::array::from_fn(|j| t0[j] + self.sigma[j] * u[j]);
        let k = self.prior.intrinsics();
        Camera::new(
            Intrinsics {
                fx: k.fx,
                fy: k.fy,
                cx: t[slot(Parameter::Cx)],
                cy: t[slot(Parameter::Cy)],
            },
            Distortion {
                k1: t[slot(Parameter::K1)],
                k2: t[slot(Parameter::K2)],
                k3: t[slot(Parameter::K3)],
                p1: t[slot(Parameter::P1)],
                p2: t[slot(Parameter::P2)],
            },
        )
        .ok()
    }

    /// Residuals (distorted pixels, see the module docs) of every segment point, and their
    /// derivatives; `None` when a point cannot be undistorted.
    fn linearize(&self, camera: &Camera<f64>, with_jacobian: bool) -> Option<Linearization> {
        let solved = self.undistorted(camera)?;
        Some(self.linearize_at(camera, &solved, with_jacobian, None))
    }

    /// Every segment point undistorted through `camera` (ideal pixels, in segment order),
    /// all at once through the vectorized inverse; `None` when one cannot be.
    fn undistorted(&self, camera: &Camera<f64>) -> Option<Vec<DVec2>> {
        let mut solved: Vec<DVec2> = self
            .segments
            .iter()
            .flat_map(|s| s.points.iter().copied())
            .collect();
        camera
            .undistort_pixels_in_place(&mut solved, &super::SOLVE_CRITERIA)
            .status()
            .ok()?;
        Some(solved)
    }

    /// [`Problem::linearize`] from the points [`Problem::undistorted`] gave for `camera`.
    /// `fixed`: the magnifications to divide by (those of another camera), instead of
    /// `camera`'s own.
    fn linearize_at(
        &self,
        camera: &Camera<f64>,
        solved: &[DVec2],
        with_jacobian: bool,
        fixed: Option<&[f64]>,
    ) -> Linearization {
        let k = camera.intrinsics();
        let mut residuals = Vec::with_capacity(solved.len());
        let mut weights = Vec::with_capacity(solved.len());
        let mut magnifications = Vec::with_capacity(solved.len());
        let mut jacobian = Vec::with_capacity(if with_jacobian { solved.len() } else { 0 });
        let mut ideal = Vec::new();
        let mut inverses: Vec<DMat2> = Vec::new();
        let mut raw = Vec::new();
        let mut derivatives: Vec<[DVec2; PARAMETERS]> = Vec::new();
        let (f, f_inverse) = (DVec2::new(k.fx, k.fy), DVec2::new(1.0 / k.fx, 1.0 / k.fy));
        let mut start = 0;
        for segment in self.segments {
            ideal.clear();
            inverses.clear();
            derivatives.clear();
            for &p in &solved[start..start + segment.points.len()] {
                let x = camera.to_normalized(p);
                ideal.push(DVec2::new(k.fx * x.x, k.fy * x.y));
                // The Jacobian's inverse serves the derivatives and the own magnifications.
                if with_jacobian || fixed.is_none() {
                    let inverse = camera.distortion().jacobian(x).inverse();
                    if fixed.is_none() {
                        inverses.push(inverse);
                    }
                    if with_jacobian {
                        derivatives.push(self.point_derivatives(camera, x, &inverse));
                    }
                }
            }
            start += segment.points.len();
            let line = fit_line(&ideal);
            raw.clear();
            raw.extend(ideal.iter().map(|&p| line.distance(p)));
            // A step δq of the distorted point moves the ideal one by F J⁻¹ F⁻¹ δq (J the
            // distortion's Jacobian, F the focal lengths), and its distance from the line
            // by (F⁻¹ J⁻ᵀ F n)·δq.
            let n = line.normal;
            let first = residuals.len();
            match fixed {
                Some(m) => magnifications.extend_from_slice(&m[first..first + raw.len()]),
                None => magnifications.extend(inverses.iter().map(|inverse| {
                    (f_inverse * (inverse.transpose() * (f * n)))
                        .length()
                        .max(MIN_MAGNIFICATION)
                })),
            }
            residuals.extend(raw.iter().zip(&magnifications[first..]).map(|(r, m)| r / m));
            let weight = (self.points_per_segment / ideal.len().max(1) as f64).min(1.0);
            weights.extend(core::iter::repeat_n(weight, ideal.len()));
            if with_jacobian {
                self.line_jacobian(&line, &ideal, &raw, &derivatives, &mut jacobian);
                for (row, m) in jacobian[first..].iter_mut().zip(&magnifications[first..]) {
                    row.iter_mut().for_each(|v| *v /= m);
                }
            }
        }
        Linearization {
            residuals,
            weights,
            magnifications,
            jacobian,
        }
    }

    /// Derivatives of the residuals `rᵢ = n·(Pᵢ - P̄)` of one segment, the line refitted as
    /// the points move: with `sᵢ = t·(Pᵢ - P̄)` along the line and `dQᵢ = dPᵢ - dP̄`, the
    /// line turns by `dφ = Σ(sᵢ n·dQᵢ + rᵢ t·dQᵢ) / Σ(sᵢ² - rᵢ²)` and
    /// `drᵢ = n·dQᵢ - sᵢ dφ`.
    fn line_jacobian(
        &self,
        line: &super::segments::Line,
        ideal: &[DVec2],
        residuals: &[f64],
        derivatives: &[[DVec2; PARAMETERS]],
        out: &mut Vec<[f64; PARAMETERS]>,
    ) {
        let (n, t) = (line.normal, line.normal.perp());
        let count = derivatives.len() as f64;
        let mean: [DVec2; PARAMETERS] =
            core::array::from_fn(|j| derivatives.iter().map(|d| d[j]).sum::<DVec2>() / count);
        let along: Vec<f64> = ideal.iter().map(|&p| t.dot(p - line.centroid)).collect();
        let spread: f64 = along
            .iter()
            .zip(residuals)
            .map(|(s, r)| s * s - r * r)
            .sum();
        let turn: [f64; PARAMETERS] = core::array::from_fn(|j| {
            let numerator: f64 = derivatives
                .iter()
                .zip(along.iter().zip(residuals))
                .map(|(d, (s, r))| {
                    let dq = d[j] - mean[j];
                    s * n.dot(dq) + r * t.dot(dq)
                })
                .sum();
            if spread > 0.0 {
                numerator / spread
            } else {
                0.0
            }
        });
        out.extend(
            derivatives
                .iter()
                .zip(&along)
                .map(|(d, s)| core::array::from_fn(|j| n.dot(d[j] - mean[j]) - s * turn[j])),
        );
    }

    /// `∂(f ⊙ x)/∂u` of an undistorted normalized point `x`.
    /// `inverse` is the inverse of the distortion's Jacobian at `x`.
    fn point_derivatives(
        &self,
        camera: &Camera<f64>,
        x: DVec2,
        inverse: &DMat2,
    ) -> [DVec2; PARAMETERS] {
        let k = camera.intrinsics();
        let (xx, yy, xy) = (x.x * x.x, x.y * x.y, x.x * x.y);
        let r2 = xx + yy;
        let model = [
            x * r2,
            x * (r2 * r2),
            x * (r2 * r2 * r2),
            DVec2::new(2.0 * xy, r2 + 2.0 * yy),
            DVec2::new(r2 + 2.0 * xx, 2.0 * xy),
            DVec2::new(1.0 / k.fx, 0.0),
            DVec2::new(0.0, 1.0 / k.fy),
        ];
        core::array::from_fn(|j| {
            let dx = -(*inverse * model[j]) * self.sigma[j];
            DVec2::new(k.fx * dx.x, k.fy * dx.y)
        })
    }

    fn robust(&self, r: f64) -> (f64, f64) {
        let z = r / self.edge_noise_px;
        let c2 = self.cauchy_scale * self.cauchy_scale;
        let cost = c2 * (z * z / c2).ln_1p();
        let weight = 1.0 / (1.0 + z * z / c2);
        (cost, weight)
    }

    /// `u` itself when its camera covers the image (with the margin); otherwise its
    /// coefficients scaled down until it does ([`Camera::scaled_into_domain`]); `None` when
    /// there is no camera at `u`.
    fn pulled_into_domain(&self, u: &[f64; PARAMETERS]) -> Option<[f64; PARAMETERS]> {
        let camera = self.camera(u)?;
        let (shifted, grown) = camera.with_margin(self.size, self.domain_margin_px)?;
        let (scaled, factor) = shifted.scaled_into_domain(grown).ok()?;
        if factor == 1.0 {
            return Some(*u);
        }
        // The scaled coefficients at the unshifted principal point.
        Some(self.offsets(&camera.with_distortion(*scaled.distortion()).ok()?))
    }

    /// The robust cost at `u`, whose camera is known to cover the image (`fixed` as in
    /// [`Problem::linearize_at`]).
    fn cost_inside(&self, u: &[f64; PARAMETERS], fixed: Option<&[f64]>) -> Option<Evaluation> {
        let camera = self.camera(u)?;
        let solved = self.undistorted(&camera)?;
        let lin = self.linearize_at(&camera, &solved, false, fixed);
        Some(Evaluation {
            cost: self.cost_of(&lin, u),
            camera,
            solved,
        })
    }

    /// The cost of residuals `lin` at `u`: the lines' robust, weighted residuals and the
    /// prior's penalty.
    fn cost_of(&self, lin: &Linearization, u: &[f64; PARAMETERS]) -> f64 {
        let lines: f64 = lin
            .residuals
            .iter()
            .zip(&lin.weights)
            .map(|(&r, w)| w * self.robust(r).0)
            .sum();
        lines + u.iter().map(|v| v * v).sum::<f64>()
    }

    /// The cost the solve minimizes (the lines' robust, weighted residuals and the prior's
    /// penalty) at `camera`, or `None` when a point cannot be undistorted.
    pub fn posterior_cost(&self, camera: &Camera<f64>) -> Option<f64> {
        Some(self.cost_inside(&self.offsets(camera), None)?.cost)
    }

    /// The robust root-mean-square line residual through `camera`, pixels (the Cauchy
    /// loss's equivalent), or `None` when a point cannot be undistorted.
    pub fn rms(&self, camera: &Camera<f64>) -> Option<f64> {
        let lin = self.linearize(camera, false)?;
        let n = lin.residuals.len().max(1) as f64;
        let cost: f64 = lin.residuals.iter().map(|&r| self.robust(r).0).sum();
        Some((cost / n).sqrt() * self.edge_noise_px)
    }

    /// The sagitta of each segment through `camera` ([`super::segments::sagitta`] of its
    /// ideal points), pixels; `None` when a point cannot be undistorted.
    pub fn sagittas(&self, camera: &Camera<f64>) -> Option<Vec<f64>> {
        let solved = self.undistorted(camera)?;
        let k = camera.intrinsics();
        let mut start = 0;
        let mut ideal = Vec::new();
        Some(
            self.segments
                .iter()
                .map(|segment| {
                    let n = segment.points.len();
                    ideal.clear();
                    ideal.extend(solved[start..start + n].iter().map(|&p| {
                        let x = camera.to_normalized(p);
                        DVec2::new(k.fx * x.x, k.fy * x.y)
                    }));
                    start += n;
                    sagitta(&ideal)
                })
                .collect(),
        )
    }

    /// Number of line residuals.
    pub fn points(&self) -> usize {
        self.segments.iter().map(|s| s.points.len()).sum()
    }

    /// Solves over the `free` parameters, starting from the camera at `start`, with the
    /// magnifications of the starting camera (see the module docs).
    pub fn solve(
        &self,
        start: &[f64; PARAMETERS],
        free: &Free,
        max_iterations: u32,
    ) -> Option<Solution> {
        // The parameters held fixed keep their starting values.
        let mut u = *start;
        let mut camera = self.camera(&u)?;
        if !camera.covers_with_margin(self.size, self.domain_margin_px) {
            return None;
        }
        let solved = self.undistorted(&camera)?;
        // The starting camera's magnifications, for every cost and step of this solve.
        let at_start = self.linearize_at(&camera, &solved, false, None);
        let mut cost = self.cost_of(&at_start, &u);
        let fixed = Some(at_start.magnifications.as_slice());
        let mut damping = INITIAL_DAMPING;
        let mut iterations = 0;
        let mut normal = self.normal_equations(&camera, &solved, &u, free, fixed);
        while iterations < max_iterations && damping < MAX_DAMPING {
            iterations += 1;
            let (a, g) = &normal;
            let mut damped = *a;
            for j in 0..PARAMETERS {
                damped[j][j] += damping * a[j][j].max(1e-12);
            }
            let step = solve_symmetric(&damped, &g.map(|v| -v), free);
            let step: [f64; PARAMETERS] = core::array::from_fn(|j| u[j] + step[j]);
            // A step out of the valid domain is pulled back to its edge.
            let candidate = self.pulled_into_domain(&step);
            match candidate.and_then(|c| self.cost_inside(&c, fixed).map(|e| (c, e))) {
                Some((candidate, e)) if e.cost < cost => {
                    let decrease = (cost - e.cost) / cost.max(f64::MIN_POSITIVE);
                    u = candidate;
                    cost = e.cost;
                    camera = e.camera;
                    damping = (damping / DAMPING_FACTOR).max(1e-12);
                    // The candidate's undistorted points serve its normal equations too.
                    normal = self.normal_equations(&camera, &e.solved, &u, free, fixed);
                    if decrease < RELATIVE_DECREASE {
                        break;
                    }
                }
                _ => damping *= DAMPING_FACTOR,
            }
        }
        let (corner_sd_px, prior_sd_px) = self.corner_spread(&normal.0, free, &camera);
        let posterior_ratio = if prior_sd_px > 0.0 {
            corner_sd_px / prior_sd_px
        } else {
            1.0
        };
        let posterior_sd = core::array::from_fn(|j| {
            if !free[j] {
                return 1.0;
            }
            let mut unit = [0.0; PARAMETERS];
            unit[j] = 1.0;
            solve_symmetric(&normal.0, &unit, free)[j].max(0.0).sqrt()
        });
        Some(Solution {
            camera,
            u,
            iterations,
            posterior_ratio,
            corner_sd_px,
            posterior_sd,
        })
    }

    /// Gauss-Newton normal equations `(JᵀWJ + I, JᵀWr + u)` over the free parameters.
    fn normal_equations(
        &self,
        camera: &Camera<f64>,
        solved: &[DVec2],
        u: &[f64; PARAMETERS],
        free: &Free,
        fixed: Option<&[f64]>,
    ) -> ([[f64; PARAMETERS]; PARAMETERS], [f64; PARAMETERS]) {
        let lin = self.linearize_at(camera, solved, true, fixed);
        let mut a = [[0.0; PARAMETERS]; PARAMETERS];
        let mut g = [0.0; PARAMETERS];
        let inv_noise = 1.0 / self.edge_noise_px;
        for ((r, row), weight) in lin.residuals.iter().zip(&lin.jacobian).zip(&lin.weights) {
            let w = weight * self.robust(*r).1;
            let z = r * inv_noise;
            for i in 0..PARAMETERS {
                if !free[i] {
                    continue;
                }
                let ji = row[i] * inv_noise;
                g[i] += w * z * ji;
                for j in i..PARAMETERS {
                    if free[j] {
                        a[i][j] += w * ji * row[j] * inv_noise;
                    }
                }
            }
        }
        let upper = a;
        for (i, row) in a.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate().take(i) {
                *v = upper[j][i];
            }
        }
        for i in 0..PARAMETERS {
            if free[i] {
                a[i][i] += 1.0;
                g[i] += u[i];
            }
        }
        (a, g)
    }

    /// The root-mean-square standard deviations of the corners' ideal positions after the
    /// solve (with `information`, prior included) and before it (the prior alone), pixels.
    pub fn corner_spread(
        &self,
        information: &[[f64; PARAMETERS]; PARAMETERS],
        free: &Free,
        camera: &Camera<f64>,
    ) -> (f64, f64) {
        let criteria = Criteria::default();
        let (mut prior, mut posterior) = (0.0, 0.0);
        for corner in self.size.corner_pixels() {
            let Ok(s) = camera.undistort_normalized(camera.to_normalized(corner), &criteria) else {
                continue;
            };
            // The ideal pixel is `f ⊙ x + c`: the principal point moves it too.
            let inverse = camera.distortion().jacobian(s.point).inverse();
            let mut d = self.point_derivatives(camera, s.point, &inverse);
            let (cx, cy) = (slot(Parameter::Cx), slot(Parameter::Cy));
            d[cx].x += self.sigma[cx];
            d[cy].y += self.sigma[cy];
            for axis in 0..2 {
                let gradient: [f64; PARAMETERS] =
                    core::array::from_fn(|j| if free[j] { d[j].to_array()[axis] } else { 0.0 });
                let spread = solve_symmetric(information, &gradient, free);
                prior += gradient.iter().map(|v| v * v).sum::<f64>();
                posterior += gradient
                    .iter()
                    .zip(&spread)
                    .map(|(a, b)| a * b)
                    .sum::<f64>();
            }
        }
        // Root mean square over the corners' two axes, pixels (the whitened units make
        // the gradients pixels per prior deviation).
        let samples = (4 * 2) as f64;
        (
            (posterior.max(0.0) / samples).sqrt(),
            (prior / samples).sqrt(),
        )
    }
}

/// The values of the seven parameters the solve works on, in its order.
fn solved_values(camera: &Camera<f64>) -> [f64; PARAMETERS] {
    let d = camera.distortion();
    let k = camera.intrinsics();
    [d.k1, d.k2, d.k3, d.p1, d.p2, k.cx, k.cy]
}

/// Solves `a x = b` over the free indices by Cholesky (the others are 0). A matrix that is
/// not positive definite gives a zero step.
fn solve_symmetric(
    a: &[[f64; PARAMETERS]; PARAMETERS],
    b: &[f64; PARAMETERS],
    free: &Free,
) -> [f64; PARAMETERS] {
    crate::numeric::cholesky_solve(a, b, free).unwrap_or([0.0; PARAMETERS])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_slots_name_the_freed_parameters() {
        for (i, p) in FREED.iter().enumerate() {
            assert_eq!(slot(*p), i);
        }
        assert!(!FREED.contains(&Parameter::Hfov));
        let names = FREED.map(Parameter::name);
        assert_eq!(names, ["k1", "k2", "k3", "p1", "p2", "cx", "cy"]);
    }
    use crate::Distortion;

    /// Points of straight scene lines seen through `camera`, one segment per line.
    fn line_segments(camera: &Camera<f64>, size: ImageSize) -> Vec<Segment> {
        let (w, h) = (f64::from(size.width()), f64::from(size.height()));
        let mut segments = Vec::new();
        for i in 0..6 {
            let t = (f64::from(i) + 0.5) / 6.0;
            for (a, b) in [
                (DVec2::new(0.05 * w, t * h), DVec2::new(0.95 * w, t * h)),
                (DVec2::new(t * w, 0.05 * h), DVec2::new(t * w, 0.95 * h)),
            ] {
                let points = (0..40)
                    .map(|k| camera.distort_pixel(a + (b - a) * (f64::from(k) / 39.0)))
                    .collect();
                segments.push(Segment {
                    points,
                    length_px: (b - a).length(),
                });
            }
        }
        segments
    }

    /// A 640×360 camera, the segments of straight lines seen through it with
    /// distortion `truth`, and a prior camera with distortion `prior`.
    struct Fixture {
        size: ImageSize,
        segments: Vec<Segment>,
        prior: Camera<f64>,
    }

    impl Fixture {
        fn new(truth: Distortion, prior: Distortion) -> Fixture {
            let size = ImageSize::new(640, 360).unwrap();
            let pinhole = Camera::from_hfov(80.0, size, 325.0, 176.0).unwrap();
            let segments = line_segments(&pinhole.with_distortion(truth).unwrap(), size);
            let prior = pinhole.with_distortion(prior).unwrap();
            Fixture {
                size,
                segments,
                prior,
            }
        }

        /// The problem with edge noise `noise` px and a Cauchy scale of `cauchy` noises.
        fn problem(&self, noise: f64, cauchy: f64, points_per_segment: f64) -> Problem<'_> {
            Problem {
                segments: &self.segments,
                size: self.size,
                domain_margin_px: 0,
                prior: &self.prior,
                sigma: [0.1, 0.1, 0.1, 0.01, 0.01, 20.0, 20.0],
                edge_noise_px: noise,
                cauchy_scale: cauchy,
                points_per_segment,
            }
        }
    }

    #[test]
    fn exact_lines_lead_back_to_the_true_distortion() {
        let truth = Distortion {
            k1: -0.21,
            k2: 0.06,
            p1: 0.004,
            p2: -0.003,
            ..Distortion::NONE
        };
        let prior = Distortion {
            k1: -0.1,
            ..Distortion::NONE
        };
        let fixture = Fixture::new(truth, prior);
        // Exact points: tiny noise, no robust down-weighting, every point counts.
        let problem = fixture.problem(0.01, 100.0, 1e9);
        let before = problem.rms(&fixture.prior).unwrap();
        let pair = problem.solve(&[0.0; PARAMETERS], &RADIAL_PAIR, 50).unwrap();
        let all = problem.solve(&pair.u, &ALL, 100).unwrap();
        let after = problem.rms(&all.camera).unwrap();
        let d = all.camera.distortion();
        assert!(before > 0.5, "{before}");
        assert!(after < 0.05, "{before} -> {after} px, {d:?}");
        assert!(
            (d.k1 + 0.21).abs() < 0.01 && (d.k2 - 0.06).abs() < 0.01,
            "{d:?}"
        );
        assert!(all.posterior_ratio < 0.5);
    }

    #[test]
    fn residuals_are_in_the_images_own_pixels() {
        // A strong barrel lens magnifies its border when undistorted; a point moved half
        // a distorted pixel off its line must still be half a pixel off, at the centre and
        // at the border alike.
        let strong = Distortion {
            k1: -0.3,
            k2: 0.08,
            ..Distortion::NONE
        };
        let fixture = Fixture::new(strong, strong);
        let camera = fixture.prior;
        // The first of the fixture's lines (near the border) and a middle one.
        for line in [0, 6] {
            let points = &fixture.segments[line].points;
            let n = points.len();
            for k in [2, n / 2, n - 3] {
                let normal = (points[k + 1] - points[k - 1]).normalize().perp();
                let mut moved = fixture.segments.clone();
                moved[line].points[k] += 0.5 * normal;
                let mut problem = fixture.problem(0.5, 2.0, 8.0);
                problem.segments = &moved;
                let residual = problem.linearize(&camera, false).unwrap().residuals[line * n + k];
                // The refitted line takes a share of the step: 1/40 of its points moved.
                assert!(
                    (residual.abs() - 0.5).abs() < 0.05,
                    "line {line}, point {k}: {residual}"
                );
            }
        }
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let truth = Distortion {
            k1: -0.21,
            k2: 0.06,
            k3: 0.01,
            p1: 0.004,
            p2: -0.003,
        };
        let prior = Distortion {
            k1: -0.15,
            k2: 0.02,
            p1: 0.001,
            ..Distortion::NONE
        };
        let fixture = Fixture::new(truth, prior);
        let problem = fixture.problem(0.5, 2.0, 8.0);
        let u = [0.1, -0.2, 0.05, 0.1, -0.1, 0.2, 0.3];
        let at = problem
            .linearize(&problem.camera(&u).unwrap(), true)
            .unwrap();
        // The rows are the derivatives of the undistorted distances over the magnifications
        // at `u` (held fixed within a solve).
        let distances = |l: &Linearization| -> Vec<f64> {
            l.residuals
                .iter()
                .zip(&l.magnifications)
                .map(|(r, m)| r * m)
                .collect()
        };
        let h = 1e-6;
        for j in 0..PARAMETERS {
            let mut v = u;
            v[j] += h;
            let moved = problem
                .linearize(&problem.camera(&v).unwrap(), false)
                .unwrap();
            let worst = distances(&at)
                .iter()
                .zip(&distances(&moved))
                .zip(at.jacobian.iter().zip(&at.magnifications))
                .map(|((a, b), (row, m))| ((b - a) / h / m - row[j]).abs())
                .fold(0.0, f64::max);
            let scale = at
                .jacobian
                .iter()
                .map(|row| row[j].abs())
                .fold(0.0, f64::max);
            assert!(
                worst < 1e-3 * scale.max(1e-6),
                "parameter {j}: {worst} against {scale}"
            );
        }
    }

    #[test]
    fn cholesky_solves_a_free_subsystem() {
        let mut a = [[0.0; PARAMETERS]; PARAMETERS];
        for (i, row) in a.iter_mut().enumerate() {
            row[i] = 2.0 + i as f64;
        }
        a[0][1] = 0.5;
        a[1][0] = 0.5;
        let b = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0];
        let x = solve_symmetric(&a, &b, &RADIAL_PAIR);
        assert!((2.0 * x[0] + 0.5 * x[1] - 1.0).abs() < 1e-12);
        assert!((0.5 * x[0] + 3.0 * x[1] - 2.0).abs() < 1e-12);
        assert!(x[2..].iter().all(|&v| v == 0.0));
    }
}
