//! The inverse model: undistorting points by damped Newton on the full 2-D model.
//!
//! OpenCV's `undistortPoints` runs five unchecked fixed-point steps by default and returns
//! whatever they reach, garbage outside the valid domain (OpenCV issues 6091, 20736, 27916;
//! Kornia 4285). Here every step is a Newton step with the analytic Jacobian, shortened
//! (halved) until it stays inside the valid domain and lowers the residual, and each result
//! says how the solve ended.
//!
//! Layer: the core. Uses [`crate::camera`], [`crate::model`] and [`crate::domain`].

mod radial_start;

use radial_start::RadialStart;

use crate::batch::{map_chunks_in_place, map_chunks_into, Chunk, ChunkKernel, LANES};
use crate::dispatch::simd_dispatched;
use crate::error::ensure_capacity;
use crate::model::Local;
use crate::{Camera, Error, Real};

/// When the inverse stops.
///
/// A solve converges when its residual meets `tolerance_px`. The residual is computed to a
/// few ulps of the distortion's displacement, so for points displaced by hundreds of pixels
/// or more (far outside real images) 1e-12 px can lie below what `f64` resolves; a solve
/// that stalls there, at its rounding floor, also counts as converged and reports its
/// residual.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Criteria<T: Real = f64> {
    /// Most Newton steps before giving up.
    pub max_iterations: u32,
    /// Target residual `|distort(x) - target|`, in pixels of the camera.
    pub tolerance_px: T,
}

impl<T: Real> Default for Criteria<T> {
    /// 1e-12 px in f64, 1e-4 px in f32; 100 steps (typically 3 to 6 are used).
    fn default() -> Self {
        Criteria {
            max_iterations: DEFAULT_MAX_ITERATIONS,
            tolerance_px: T::UNDISTORT_TOLERANCE_PX,
        }
    }
}

/// Default of [`Criteria::max_iterations`].
const DEFAULT_MAX_ITERATIONS: u32 = 100;
/// How many times a Newton step is halved before the solve counts as stalled.
const MAX_STEP_HALVINGS: u32 = 60;
/// Halvings that bring any finite start to the centre of the domain.
const MAX_PULLS_TO_CENTRE: u32 = 2200;
/// Plain Newton steps a chunk of the batch inverse takes in lockstep before its
/// unfinished points go to the damped solver.
const LOCKSTEP_ITERATIONS: u32 = 8;
/// Batches at least this long fit a [`RadialStart`] (a pass over the targets and a small
/// least-squares fit) before solving;
/// shorter ones start each point at its target.
const FITTED_START_MIN_POINTS: usize = 512;
/// Points per block of a long batch: the reach pass over a block leaves it in cache (128 KiB
/// in f64) for the solve that follows.
const START_BLOCK: usize = 8192;
/// A stalled solve whose iterate is this close to the fold (relative to `r_max²`, or by the
/// Jacobian determinant) is reported as outside the domain rather than as not converged.
const NEAR_FOLD: f64 = 0.05;
/// Ulps of the residual's terms that rounding may leave in it; see `rounding_floor_px`.
const ROUNDING_FLOOR_ULPS: f64 = 8.0;

/// The outcome of one inverse solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Undistortion<T: Real = f64> {
    /// The undistorted point, in the units of the call (normalized or pixels).
    pub point: T::Vec2,
    /// Whether the residual met the tolerance, or the rounding floor of the precision where
    /// that lies above the tolerance (see [`Criteria`]).
    pub converged: bool,
    /// Newton steps taken.
    pub iterations: u32,
    /// Final residual `|distort(point) - target|` in pixels.
    pub residual_px: T,
}

impl<T: Real> Undistortion<T> {
    /// The point if the solve converged.
    ///
    /// # Errors
    /// [`Error::NotConverged`] otherwise.
    pub fn into_point(self) -> Result<T::Vec2, Error> {
        if self.converged {
            Ok(self.point)
        } else {
            Err(Error::NotConverged)
        }
    }
}

/// How a batch of inverse solves went. Failed points were written as NaN.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BatchReport<T: Real = f64> {
    /// Points that were NaN or infinite.
    pub invalid: usize,
    /// Points outside the valid domain.
    pub out_of_domain: usize,
    /// Points whose solve did not meet the tolerance.
    pub not_converged: usize,
    /// Largest residual among the converged points, pixels.
    pub max_residual_px: T,
    /// Most Newton steps any point took.
    pub max_iterations: u32,
}

impl<T: Real> BatchReport<T> {
    /// `Ok` when every point converged, else the most telling error: invalid input first,
    /// then out of domain, then not converged.
    ///
    /// # Errors
    /// As described.
    pub fn status(&self) -> Result<(), Error> {
        if self.invalid > 0 {
            Err(Error::invalid(
                "points",
                "contains a point that is NaN or infinite",
            ))
        } else if self.out_of_domain > 0 {
            Err(Error::OutOfDomain)
        } else if self.not_converged > 0 {
            Err(Error::NotConverged)
        } else {
            Ok(())
        }
    }

    /// Adds another report's counts (its residual already final, in pixels).
    pub(crate) fn merge(&mut self, other: &BatchReport<T>) {
        self.invalid += other.invalid;
        self.out_of_domain += other.out_of_domain;
        self.not_converged += other.not_converged;
        if other.max_residual_px > self.max_residual_px {
            self.max_residual_px = other.max_residual_px;
        }
        self.max_iterations = self.max_iterations.max(other.max_iterations);
    }

    /// Counts one solve and returns the point to write: the answer, or NaN on failure.
    /// `max_residual_px` holds the squared residual until the batch ends.
    fn record(&mut self, outcome: &Result<Undistortion<T>, Error>) -> T::Vec2 {
        let nan = T::vec2(T::NAN, T::NAN);
        match outcome {
            Ok(s) if s.converged => {
                let sq = s.residual_px * s.residual_px;
                if sq > self.max_residual_px {
                    self.max_residual_px = sq;
                }
                self.max_iterations = self.max_iterations.max(s.iterations);
                s.point
            }
            Ok(s) => {
                self.not_converged += 1;
                self.max_iterations = self.max_iterations.max(s.iterations);
                nan
            }
            Err(Error::OutOfDomain) => {
                self.out_of_domain += 1;
                nan
            }
            Err(_) => {
                self.invalid += 1;
                nan
            }
        }
    }
}

impl<T: Real> Camera<T> {
    /// Undistorts a normalized distorted point: finds the normalized ideal point `x` in the
    /// valid domain with `distort(x) = target`.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] when the target is not finite; [`Error::OutOfDomain`] when
    /// no point of the valid domain maps onto it. A solve that runs out of iterations is
    /// `Ok` with `converged == false`.
    pub fn undistort_normalized(
        &self,
        target: T::Vec2,
        criteria: &Criteria<T>,
    ) -> Result<Undistortion<T>, Error> {
        let (tx, ty) = T::xy(target);
        self.solve(tx, ty, criteria)
    }

    /// Distorted pixel → ideal pixel; the inverse of [`Camera::distort_pixel`].
    ///
    /// # Errors
    /// As [`Camera::undistort_normalized`].
    pub fn undistort_pixel(
        &self,
        distorted: T::Vec2,
        criteria: &Criteria<T>,
    ) -> Result<Undistortion<T>, Error> {
        let mut solution = self.undistort_normalized(self.to_normalized(distorted), criteria)?;
        solution.point = self.to_pixel(solution.point);
        Ok(solution)
    }

    /// Undistorts a batch of distorted pixels into `output` (which may be longer). Points that
    /// fail are written as NaN and counted in the report; the others are still written.
    ///
    /// Chunks of points first take plain Newton steps in lockstep (vectorized); a point
    /// whose result is not a converged point of the valid domain is then solved again, alone,
    /// by the damped solver of [`Camera::undistort_pixel`], from its target. Batches of 512
    /// points or more start the lockstep steps from the radial inverse fitted over their
    /// targets (within about 0.1 px for the benchmark's strong lens: two steps instead of four
    /// reach 1e-12 px), in blocks of 8192 points, refitted when a block reaches farther than
    /// the fit; shorter ones start at the targets. Every answer meets the criteria
    /// either way, and agrees with the damped solver's to far below a pixel (1e-9 px in the
    /// property tests).
    ///
    /// # Errors
    /// [`Error::BufferTooSmall`] when `output` is shorter than `input`. Per-point failures
    /// are not errors here: see [`BatchReport::status`].
    pub fn undistort_pixels(
        &self,
        input: &[T::Vec2],
        output: &mut [T::Vec2],
        criteria: &Criteria<T>,
    ) -> Result<BatchReport<T>, Error> {
        undistort_pixels_dispatched(self, input, output, criteria)
    }

    /// [`Camera::undistort_pixels`], compiled for the instructions of the caller.
    #[inline(always)]
    pub(crate) fn undistort_batch(
        &self,
        input: &[T::Vec2],
        output: &mut [T::Vec2],
        criteria: &Criteria<T>,
    ) -> Result<BatchReport<T>, Error> {
        ensure_capacity(input.len(), output.len())?;
        let mut report = BatchReport::default();
        let mut starts = StartCache::new(input.len());
        for (src, dst) in input
            .chunks(START_BLOCK)
            .zip(output.chunks_mut(START_BLOCK))
        {
            let start = starts.for_block(self, src);
            let mut kernel = InverseKernel {
                camera: self,
                criteria,
                start,
                report: &mut report,
            };
            map_chunks_into(src, dst, &mut kernel)?;
        }
        report.max_residual_px = report.max_residual_px.sqrt();
        Ok(report)
    }

    /// Undistorts a batch of distorted pixels in place; as [`Camera::undistort_pixels`].
    #[must_use = "the report says which points failed"]
    pub fn undistort_pixels_in_place(
        &self,
        points: &mut [T::Vec2],
        criteria: &Criteria<T>,
    ) -> BatchReport<T> {
        undistort_pixels_in_place_dispatched(self, points, criteria)
    }

    /// [`Camera::undistort_pixels_in_place`], compiled for the instructions of the caller.
    #[inline(always)]
    pub(crate) fn undistort_batch_in_place(
        &self,
        points: &mut [T::Vec2],
        criteria: &Criteria<T>,
    ) -> BatchReport<T> {
        let mut report = BatchReport::default();
        let mut starts = StartCache::new(points.len());
        for block in points.chunks_mut(START_BLOCK) {
            let start = starts.for_block(self, block);
            let mut kernel = InverseKernel {
                camera: self,
                criteria,
                start,
                report: &mut report,
            };
            map_chunks_in_place(block, &mut kernel);
        }
        report.max_residual_px = report.max_residual_px.sqrt();
        report
    }

    /// The largest finite `x² + y²` of the targets' normalized coordinates (NaN and
    /// infinite targets are left to their solves), kept per lane (selects, no branches) so
    /// that the pass vectorizes.
    fn reach_squared(&self, distorted: &[T::Vec2]) -> T {
        let mut lanes = [T::ZERO; LANES];
        let (body, tail) = distorted.as_chunks::<LANES>();
        for points in body {
            for (lane, &p) in lanes.iter_mut().zip(points) {
                *lane = farther_finite(*lane, self.normalized_radius_sq(p));
            }
        }
        for &p in tail {
            lanes[0] = farther_finite(lanes[0], self.normalized_radius_sq(p));
        }
        lanes.iter().fold(T::ZERO, |m, &s| farther_finite(m, s))
    }

    /// `x² + y²` of a pixel's normalized coordinates.
    #[inline(always)]
    fn normalized_radius_sq(&self, pixel: T::Vec2) -> T {
        let (u, v) = T::xy(pixel);
        let (x, y) = self.normalized_xy(u, v);
        x * x + y * y
    }

    /// One chunk of the batch inverse, started at the fitted radial inverse when there is
    /// one, else at the targets. `report.max_residual_px` holds the squared residual until
    /// the batch ends.
    #[inline(always)]
    fn undistort_chunk(
        &self,
        chunk: &mut Chunk<T>,
        criteria: &Criteria<T>,
        start: Option<&RadialStart<T>>,
        report: &mut BatchReport<T>,
    ) {
        let d = self.distortion();
        let (fx, fy) = (self.intrinsics().fx, self.intrinsics().fy);
        let tol_sq = criteria.tolerance_px * criteria.tolerance_px;
        let mut tx = [T::ZERO; LANES];
        let mut ty = [T::ZERO; LANES];
        // (The tail chunk's padding repeats its first point, so that the lockstep steps wait
        // for no lane that only the padding needs.)
        for i in 0..LANES {
            (tx[i], ty[i]) = self.normalized_xy(chunk.x[i], chunk.y[i]);
        }
        let (mut x, mut y) = (tx, ty);
        if let Some(start) = start {
            for i in 0..LANES {
                (x[i], y[i]) = start.start(d, tx[i], ty[i]);
            }
        }
        let mut res_sq = [T::ZERO; LANES];
        let max_steps = criteria.max_iterations.min(LOCKSTEP_ITERATIONS);
        // A lane that meets the tolerance stops moving, so the most steps any lane took is
        // the number of rounds that stepped.
        let mut steps = 0;
        loop {
            // Straight-line passes over the lanes (selects, no branches, so that they
            // vectorize): the residual; then, unless every lane has converged, the Jacobian
            // and the Newton step where the tolerance is unmet. The last round needs no
            // Jacobian.
            let mut rx = [T::ZERO; LANES];
            let mut ry = [T::ZERO; LANES];
            for i in 0..LANES {
                let (dx, dy) = d.displacement_xy(x[i], y[i]);
                rx[i] = (x[i] - tx[i]) + dx;
                ry[i] = (y[i] - ty[i]) + dy;
                res_sq[i] = fx * rx[i] * (fx * rx[i]) + fy * ry[i] * (fy * ry[i]);
            }
            if steps >= max_steps || res_sq.iter().all(|&r| r <= tol_sq) {
                break;
            }
            for i in 0..LANES {
                let (sx, sy) = newton_step(d.jacobian_xy(x[i], y[i]), rx[i], ry[i]);
                // 1 where the tolerance is unmet, else 0: a multiply, not a branch.
                let active = if res_sq[i] > tol_sq { T::ONE } else { T::ZERO };
                x[i] -= active * sx;
                y[i] -= active * sy;
            }
            steps += 1;
        }
        // On the valid disk the Jacobian is positive definite (see `domain`), so a converged
        // iterate inside it is the valid preimage; its determinant needs no check.
        let mut valid = [false; LANES];
        for i in 0..LANES {
            let inside = x[i] * x[i] + y[i] * y[i] < self.valid_radius_squared();
            valid[i] = inside & (res_sq[i] <= tol_sq);
        }
        if valid.iter().all(|&v| v) {
            // The common case, without a branch per point (the padding is real points).
            for i in 0..LANES {
                (chunk.x[i], chunk.y[i]) = self.pixel_xy(x[i], y[i]);
            }
            let worst = lane_max(&res_sq);
            if worst > report.max_residual_px {
                report.max_residual_px = worst;
            }
            report.max_iterations = report.max_iterations.max(steps);
            return;
        }
        for i in 0..chunk.len {
            if valid[i] {
                (chunk.x[i], chunk.y[i]) = self.pixel_xy(x[i], y[i]);
                if res_sq[i] > report.max_residual_px {
                    report.max_residual_px = res_sq[i];
                }
                report.max_iterations = report.max_iterations.max(steps);
            } else {
                let p = T::vec2(chunk.x[i], chunk.y[i]);
                let outcome = self.undistort_pixel(p, criteria);
                let q = report.record(&outcome);
                (chunk.x[i], chunk.y[i]) = T::xy(q);
            }
        }
    }

    /// Damped Newton on `distort(x) - target = 0`, in normalized coordinates.
    #[inline(always)]
    fn solve(&self, tx: T, ty: T, criteria: &Criteria<T>) -> Result<Undistortion<T>, Error> {
        if !(tx.is_finite() && ty.is_finite()) {
            return Err(Error::invalid(
                "point",
                "must be finite (not NaN or infinite)",
            ));
        }
        if self.radially_out_of_reach(tx, ty) {
            return Err(Error::OutOfDomain);
        }
        let d = self.distortion();
        let (fx, fy) = (self.intrinsics().fx, self.intrinsics().fy);
        // Squared pixel residual of the iterate (x, y) with its local model `l`.
        let residual = |x: T, y: T, l: &Local<T>| {
            let rx = fx * ((x - tx) + l.dx);
            let ry = fy * ((y - ty) + l.dy);
            (rx * rx + ry * ry, (x - tx) + l.dx, (y - ty) + l.dy)
        };

        // Start at the target itself, pulled towards the centre until inside the domain
        // (the centre always is: its Jacobian is the identity).
        let (mut x, mut y) = (tx, ty);
        let mut l = d.local(x, y);
        let mut pulls = 0;
        while !self.local_is_valid(x, y, &l) {
            // Bounded: from the largest float to the centre takes about 2100 halvings; the
            // centre is valid unless the valid radius is zero (absurd tangential terms).
            pulls += 1;
            if pulls > MAX_PULLS_TO_CENTRE {
                return Err(Error::OutOfDomain);
            }
            x *= T::HALF;
            y *= T::HALF;
            l = d.local(x, y);
        }
        let (mut res_sq, mut rx, mut ry) = residual(x, y, &l);
        let tol_sq = criteria.tolerance_px * criteria.tolerance_px;
        let mut iterations = 0;
        let mut stalled = false;
        while res_sq > tol_sq && iterations < criteria.max_iterations {
            iterations += 1;
            let (sx, sy) = newton_step((l.j00, l.j01, l.j11), rx, ry);
            let mut t = T::ONE;
            let mut accepted = false;
            for _ in 0..MAX_STEP_HALVINGS {
                let (nx, ny) = (x - t * sx, y - t * sy);
                let nl = d.local(nx, ny);
                if self.local_is_valid(nx, ny, &nl) {
                    let (n_res_sq, n_rx, n_ry) = residual(nx, ny, &nl);
                    if n_res_sq < res_sq {
                        (x, y, l, res_sq, rx, ry) = (nx, ny, nl, n_res_sq, n_rx, n_ry);
                        accepted = true;
                        break;
                    }
                }
                if t * (sx.abs() + sy.abs()) <= T::EPSILON * (x.abs() + y.abs()) {
                    break; // the step no longer moves the iterate
                }
                t *= T::HALF;
            }
            if !accepted {
                stalled = true;
                break;
            }
        }
        let residual_px = res_sq.sqrt();
        let at_floor = stalled
            && residual_px.is_finite()
            && residual_px <= self.rounding_floor_px(x, y, tx, ty);
        let converged = res_sq <= tol_sq || at_floor;
        if !converged && self.near_fold(x, y, &l) {
            return Err(Error::OutOfDomain);
        }
        Ok(Undistortion {
            point: T::vec2(x, y),
            converged,
            iterations,
            residual_px,
        })
    }

    /// The residual's rounding error at `(x, y)`: a few ulps of the largest terms summed in
    /// it, in pixels. A solve that stalls there has found the answer to the precision of
    /// `T`; only displacements of hundreds of pixels or more reach 1e-12 px this way in f64.
    fn rounding_floor_px(&self, x: T, y: T, tx: T, ty: T) -> T {
        let d = self.distortion();
        let r2 = x * x + y * y;
        let radial_terms = r2 * (d.k1.abs() + r2 * (d.k2.abs() + r2 * d.k3.abs()));
        let tangential_terms = T::from_f64(3.0) * (d.p1.abs() + d.p2.abs()) * r2;
        let magnitude = |v: T, t: T| v.abs() * radial_terms + tangential_terms + (v - t).abs();
        let k = self.intrinsics();
        let scale = k.fx * magnitude(x, tx) + k.fy * magnitude(y, ty);
        T::from_f64(ROUNDING_FLOOR_ULPS) * T::EPSILON * scale
    }

    #[inline(always)]
    fn local_is_valid(&self, x: T, y: T, l: &Local<T>) -> bool {
        x * x + y * y < self.valid_radius_squared() && l.determinant() > T::ZERO
    }

    /// Without tangential terms the valid image is exactly the disk the fold circle maps to:
    /// a target on or beyond it has no valid preimage.
    #[inline(always)]
    fn radially_out_of_reach(&self, tx: T, ty: T) -> bool {
        let d = self.distortion();
        let s = self.valid_radius_squared();
        if d.p1 != T::ZERO || d.p2 != T::ZERO || !s.is_finite() {
            return false;
        }
        let radial = T::ONE + s * (d.k1 + s * (d.k2 + s * d.k3));
        tx * tx + ty * ty >= s * radial * radial
    }

    fn near_fold(&self, x: T, y: T, l: &Local<T>) -> bool {
        let margin = T::from_f64(NEAR_FOLD);
        x * x + y * y > (T::ONE - margin) * self.valid_radius_squared() || l.determinant() < margin
    }
}

/// [`Camera::undistort_chunk`] with its arguments, for the chunk loops.
struct InverseKernel<'a, T: Real> {
    camera: &'a Camera<T>,
    criteria: &'a Criteria<T>,
    start: Option<&'a RadialStart<T>>,
    report: &'a mut BatchReport<T>,
}

impl<T: Real> ChunkKernel<Chunk<T>> for InverseKernel<'_, T> {
    #[inline(always)]
    fn apply(&mut self, chunk: &mut Chunk<T>) {
        self.camera
            .undistort_chunk(chunk, self.criteria, self.start, self.report);
    }
}

simd_dispatched! {
    fn undistort_pixels_dispatched<T: Real>(
        camera: &Camera<T>,
        input: &[T::Vec2],
        output: &mut [T::Vec2],
        criteria: &Criteria<T>,
    ) -> Result<BatchReport<T>, Error> {
        camera.undistort_batch(input, output, criteria)
    }

    fn undistort_pixels_in_place_dispatched<T: Real>(
        camera: &Camera<T>,
        points: &mut [T::Vec2],
        criteria: &Criteria<T>,
    ) -> BatchReport<T> {
        camera.undistort_batch_in_place(points, criteria)
    }
}

/// The fitted starts of a batch, block by block: a block is solved right after its reach
/// pass, while it is still in cache, and the fit is redone only when a block reaches farther
/// than the fit does.
struct StartCache<T: Real> {
    /// Whether the batch is long enough to fit at all.
    enabled: bool,
    /// The squared reach the current fit covers.
    reach_sq: T,
    start: Option<RadialStart<T>>,
}

impl<T: Real> StartCache<T> {
    fn new(batch_len: usize) -> Self {
        StartCache {
            enabled: batch_len >= FITTED_START_MIN_POINTS,
            reach_sq: T::ZERO,
            start: None,
        }
    }

    /// The start for `block` of the batch (see [`RadialStart`]).
    #[inline(never)]
    fn for_block(&mut self, cam: &Camera<T>, block: &[T::Vec2]) -> Option<&RadialStart<T>> {
        if !self.enabled {
            return None;
        }
        let reach_sq = cam.reach_squared(block);
        if reach_sq > self.reach_sq {
            self.reach_sq = reach_sq;
            self.start = RadialStart::fit(cam.distortion(), cam.valid_radius_squared(), reach_sq);
        }
        self.start.as_ref()
    }
}

/// The largest of the lanes (none NaN), by halving: no chain of dependent comparisons.
#[inline(always)]
fn lane_max<T: Real>(lanes: &[T; LANES]) -> T {
    let mut m = *lanes;
    let mut half = LANES / 2;
    while half > 0 {
        for i in 0..half {
            if m[i + half] > m[i] {
                m[i] = m[i + half];
            }
        }
        half /= 2;
    }
    m[0]
}

/// `s` if it is finite and beyond `max`, else `max` (a select, so loops over it vectorize).
#[inline(always)]
fn farther_finite<T: Real>(max: T, s: T) -> T {
    if s > max && s < T::INFINITY {
        s
    } else {
        max
    }
}

/// The Newton step `J⁻¹·r` for the symmetric Jacobian `(j00, j01, j11)`; shared by both
/// solvers so that their full steps are the same to the bit.
#[inline(always)]
fn newton_step<T: Real>((j00, j01, j11): (T, T, T), rx: T, ry: T) -> (T, T) {
    let inv = T::ONE / (j00 * j11 - j01 * j01);
    ((j11 * rx - j01 * ry) * inv, (j00 * ry - j01 * rx) * inv)
}
