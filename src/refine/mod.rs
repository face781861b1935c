//! Plumb-line refinement (feature `refine`): the straight lines of the scene, seen through the
//! lens, make a first estimate of the camera (the network's, say) exact.
//!
//! 1. Edge points with sub-pixel positions along the exact gradient direction; those on or
//!    near the image's own frame (the border, uniform strips along it, dark regions that
//!    reach it) are dropped. The rest are chained into curves by edge orientation, so that
//!    a flip of contrast does not break them; the two sides of thin ridges are chained
//!    apart, and their curves kept only when long and nearly straight (the gaps between
//!    planks, mortar joints, window bars; not hair, whiskers or wires).
//! 2. A start from the evidence alone, a one-parameter division model: where the image's
//!    lines, each straightened by its own division model, agree on one, a little more than
//!    it; otherwise the model, over a grid of corner displacements, whose undistorted curves
//!    form the longest straight lines. It is kept unless the first estimate straightens
//!    more (or, for a real lens, the first estimate without its tangential terms).
//! 3. The curves are undistorted with the current camera, cut into straight pieces whose
//!    points lie within a tolerance of a line, and pieces on one line are joined across
//!    gaps (a chessboard row broken at every corner is one line); lines long enough are
//!    the evidence. The tolerances widen with how much the image's long edges wander
//!    about straight over a few dozen pixels (mortar, siding, enlarged photographs), so
//!    that such lines stay whole (`src/refine/wobble.rs`).
//! 4. Levenberg-Marquardt moves k1, k2, k3, p1, p2 and the principal point to make the
//!    lines straight, with a Gaussian prior around the first estimate so that weak
//!    evidence cannot run away (a parameter the lines do not determine stays near its first
//!    value), never leaving the valid domain of the whole image. As in Devernay and
//!    Faugeras (2001), cutting and solving alternate with a shrinking tolerance. Lines
//!    that stay bent after the solve (curved in the scene: brick joints, hand-made edges)
//!    weigh less: the solve is repeated with the edge noise scaled by how much more their
//!    sagittas spread than straight lines' do, which also widens the reported uncertainty.
//!    When the lines voted against the first estimate, this runs twice, with the prior
//!    centred on the vote's camera and on the first estimate, and the solution with the
//!    lower cost under the first estimate's prior wins (for a real lens, under the nearer
//!    of that prior and the one without tangential terms): a first estimate that bends the
//!    lines the wrong way cannot hold them back, nor can a coarse vote discard what it
//!    knows.
//! 5. The refined camera is kept only when it lowers the residual of lines judged the same
//!    for both cameras (those straight through either).
//!
//! Straightness cannot tell the focal length from the distortion's scale: the focal length
//! comes from the vanishing points of orthogonal line families where the image has them
//! (a tilted chessboard, a Manhattan scene), and is the first estimate's
//! otherwise.
//! Without enough evidence the first estimate comes back unchanged, with the reason
//! ([`RefineOutcome`]).
//!
//! Layer: std (feature `refine`). Uses the core, [`crate::parameters`] and the private gray
//! conversion; the estimator (`estimator`, feature `onnx`) calls it.

mod chains;
mod consensus;
mod edges;
mod focal;
mod frame;
mod lines;
mod reading;
mod search;
mod segments;
mod solve;
mod wobble;

use glam::DVec2;

#[cfg(feature = "image")]
pub use reading::read_lens_image;
#[cfg(feature = "onnx")]
pub(crate) use reading::{read_lens_curves, read_lens_gray};
pub use reading::{read_lens_u8, LensReading, LENS_FEATURES, NOMINAL_HFOV_DEG, READING_FRACTIONS};

#[cfg(feature = "image")]
use crate::gray::luma_from_image;
use crate::gray::luma_from_u8;
use crate::parameters::Parameter;
use crate::{Camera, Criteria, Distortion, Error, ImageSize};
use segments::{straight_segments, SegmentRule};
use solve::{slot, Problem, ALL, FREED, PARAMETERS, RADIAL_PAIR};

/// Edge points on either side of a ridge at most this wide (pixels) are chained apart
/// from the others: thin lines in photos are mostly hair, whiskers, wires, twigs and
/// grass, which are rarely straight in the world (on chessboards in front of a furry
/// texture they doubled the error of the refined camera), but they are also the gaps
/// between planks and boards, mortar joints and window bars, often the longest straight
/// lines a photo has. Their curves are evidence only when long and nearly straight
/// ([`RIDGE_MIN_EXTENT_FRACTION`], [`RIDGE_MAX_BEND`]).
const THIN_RIDGE_PX: f32 = 4.0;
/// Shortest curve along a thin ridge that is evidence, end to end, as a fraction of the
/// image diagonal: a whisker or a hair is rarely this long, a plank's gap often is. Chosen
/// on the tuning seeds 1 and 2 of `refine_starts` (0.1 and 0.2 tried; `models/README.md`).
const RIDGE_MIN_EXTENT_FRACTION: f64 = 0.2;
/// Farthest a curve along a thin ridge may stray from the chord between its ends, as a
/// fraction of the chord, to be evidence: a straight line through the corners of a
/// 1280×720 image whose corners move by 5 % of the width (k1 alone, H-FOV 70°) bends by
/// 1.9 % of its chord, along either side.
const RIDGE_MAX_BEND: f64 = 0.04;
/// Fewest points in an edge curve and in a straight piece of one.
const MIN_CURVE_POINTS: usize = 8;
/// Shortest straight piece that may join a line, as a fraction of the image diagonal (a
/// chessboard square of a board across a third of a 640 px image is about 20 px).
const MIN_PIECE_FRACTION: f64 = 0.012;
/// Widest gap a line bridges between its pieces, as a fraction of the image diagonal.
const MAX_GAP_FRACTION: f64 = 0.05;
/// The cutting tolerance of the evidence search, pixels (this and the other tolerances for
/// clean edges: wider for edges that wander, [`wobble::tolerance_scale`]).
const SEARCH_TOLERANCE_PX: f64 = 1.0;
/// Most points a line contributes to the solve.
const MAX_SEGMENT_POINTS: usize = 64;
/// Edge points are undistorted to a millionth of a pixel: far below their own precision.
const SOLVE_CRITERIA: Criteria = Criteria {
    max_iterations: 100,
    tolerance_px: 1e-6,
};
/// The margins of valid domain around the image (fractions of its width) that a refined
/// camera keeps: the widest of them the first estimate has. No wider than 5 %: strong
/// barrel lenses, real ones among them, fold not far beyond the image corners, and a
/// first estimate without distortion (valid everywhere) once demanded 25 %, which kept
/// the search's start and the solve from ever reaching them (`models/README.md`).
const DOMAIN_MARGIN_FRACTIONS: [f64; 2] = [0.05, 0.0];
/// Most straight pieces in the solve (the longest are kept).
const MAX_SEGMENTS: usize = 100;
/// The first cutting tolerance, as a fraction of the image diagonal; it halves at each
/// round down to [`MIN_TOLERANCE_PX`].
const FIRST_TOLERANCE_FRACTION: f64 = 2e-3;
/// Rounds of cutting and solving.
const ROUNDS: usize = 6;
/// The tolerance never goes below this, pixels: edge points are not that exact (for clean
/// edges; [`wobble::tolerance_scale`] times it for edges that wander).
const MIN_TOLERANCE_PX: f64 = 0.5;
/// Assumed standard deviation of a sub-pixel edge point, pixels.
const EDGE_NOISE_PX: f64 = 0.5;
/// Independent edge points a straight piece counts as, at most (see
/// `solve::Problem::points_per_segment`).
const POINTS_PER_SEGMENT: f64 = 16.0;
/// The spread of sagittas (their median absolute value × 1.4826, pixels) that straight
/// scene lines keep through the right camera: rendered chessboards and streets at their
/// true cameras show about 0.03-0.1 px, the re-imaged photographs of `refine_starts`
/// 0.1-0.35 px. Lines that stay more bent than this after the solve are curved in the
/// scene as well as by the lens (brick joints, hand-made or natural edges), and the solve
/// is repeated with the edge noise scaled up by the excess, so that they move the camera
/// less and its reported uncertainty grows. Chosen on the tuning seeds 1 and 2 of
/// `refine_starts` (0.05, 0.07 and 0.1 tried; `models/README.md`).
const STRAIGHT_SAGITTA_PX: f64 = 0.07;
/// Cauchy loss scale, in multiples of the edge noise.
const CAUCHY_SCALE: f64 = 2.0;
/// Tangential terms displace the corners less than radial ones in practice: their prior
/// is this fraction of the radial one.
const TANGENTIAL_PRIOR_SHARE: f64 = 0.3;
/// A refinement has found something when it lowers the line residual of the judging
/// evidence (the lines straight within [`JUDGE_TOLERANCE_PX`] through either camera) to
/// this fraction of the first estimate's. Where edges wander (mortar, decking), their
/// wander dominates that residual, and a camera that straightens the lines lowers it by
/// only a percent or two: 0.97 turned such solutions away (`no_improvement` with
/// confidence 0.5-0.8 on most brick and deck views). 0.99 was chosen on the tuning seeds 1
/// and 2 of `refine_starts` (0.98, 0.995 and 1 tried; 1 lets the true camera drift, to
/// 0.0056 on `photos-hd`; `models/README.md`).
const MIN_IMPROVEMENT: f64 = 0.99;
/// The cutting tolerance of the judging evidence, pixels.
const JUDGE_TOLERANCE_PX: f64 = 0.5;
/// The gain (log-likelihood over no distortion, [`consensus::Reading`]) from which the
/// lens the lines agree on replaces the vote's. Where it was 3 or more, the reading was
/// within 0.002-0.012 of the width of the truth on average (tuning seeds of
/// `refine_starts`; `models/README.md`); the vote overshoots, and on cluttered photographs
/// runs to the top of its grid.
const MIN_CONSENSUS_GAIN: f64 = 3.0;
/// The solve starts this far (fraction of the width) above the lens the lines agree on:
/// it converges better from a start a little stronger than the lens than from the lens
/// itself (the vote's overshoot did better than an accurate start, `models/README.md`).
/// 0.03 was chosen on tuning seed 1 of `refine_starts` (0.01, 0.02 and 0.03 tried:
/// alike, but below 0.03 a start at the true camera was left on `photos-hd`).
const START_ABOVE_CONSENSUS: f64 = 0.03;
/// A parameter whose posterior standard deviation is at most this fraction of its prior's
/// counts as determined by the lines.
const DETERMINED_SD: f64 = 0.5;

/// A refined parameter this many prior standard deviations from the first estimate is not
/// believed ([`RefineOutcome::Inconsistent`]).
pub const MAX_PRIOR_SIGMAS: f64 = 5.0;

/// How [`refine_u8`] looks for lines and how far it trusts them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RefineOptions {
    /// Standard deviation of the Gaussian smoothing before edge detection, pixels.
    pub edge_sigma: f64,
    /// Smoothed gradient magnitude (grey levels per pixel) a curve must reach somewhere;
    /// curves continue down to half of it.
    pub edge_threshold: f64,
    /// Fewest straight pieces for a refinement.
    pub min_lines: usize,
    /// Shortest straight piece, as a fraction of the image diagonal.
    pub min_line_length: f64,
    /// Standard deviation of the prior: how far the first estimate may have the image
    /// corners wrong, as a fraction of the width (network estimates are off by about 0.03).
    pub prior_sigma: f64,
    /// Below this confidence the first estimate is returned. The default, 0.15, keeps the
    /// solutions of small chessboards and few lines, whose reported expected error is large
    /// and true (`models/README.md`); a refinement that does not straighten the judged
    /// lines is turned away whatever its confidence ([`RefineOutcome::NoImprovement`]).
    pub min_confidence: f64,
    /// Most Levenberg-Marquardt iterations per round.
    pub max_iterations: u32,
    /// Whether the camera is a real lens, whose tangential terms are of order 1e-3: the
    /// first estimate's tangential terms are then doubted (a network's can be ten times
    /// that), and a camera without them is as likely a priori. Turn it off for cameras
    /// drawn as the paper's sampler draws them, with tangential terms up to 0.02 and more.
    pub real_lens_prior: bool,
    /// The prior's standard deviation of each of k1, k2, k3, p1, p2 and the principal
    /// point's cx, cy (pixels), as a network that predicts its uncertainty gives them
    /// ([`crate::estimator::Estimate::sigma`]); `None` (the default) derives them all from
    /// [`RefineOptions::prior_sigma`].
    pub parameter_sigma: Option<[f64; 7]>,
}

impl Default for RefineOptions {
    fn default() -> Self {
        RefineOptions {
            edge_sigma: 1.0,
            edge_threshold: 6.0,
            min_lines: 4,
            min_line_length: 0.05,
            prior_sigma: 0.03,
            min_confidence: 0.15,
            max_iterations: 30,
            real_lens_prior: true,
            parameter_sigma: None,
        }
    }
}

impl RefineOptions {
    /// Whether `other` finds the same curves in an image ([`image_curves`] reads only the
    /// edge settings and the shortest line).
    #[cfg(feature = "onnx")]
    pub(crate) fn finds_curves_like(&self, other: &RefineOptions) -> bool {
        self.edge_sigma == other.edge_sigma
            && self.edge_threshold == other.edge_threshold
            && self.min_line_length == other.min_line_length
    }

    /// Every setting within its documented range.
    pub(crate) fn validate(&self) -> Result<(), Error> {
        let positive = |v: f64| v.is_finite() && v > 0.0;
        if !positive(self.edge_sigma) || self.edge_sigma > 10.0 {
            return Err(Error::invalid("edge_sigma", "must be in (0, 10]"));
        }
        if !positive(self.edge_threshold) {
            return Err(Error::invalid("edge_threshold", "must be finite and > 0"));
        }
        if self.min_lines == 0 {
            return Err(Error::invalid("min_lines", "must be at least 1"));
        }
        if !positive(self.min_line_length) || self.min_line_length > 1.0 {
            return Err(Error::invalid("min_line_length", "must be in (0, 1]"));
        }
        if !positive(self.prior_sigma) {
            return Err(Error::invalid("prior_sigma", "must be finite and > 0"));
        }
        if self
            .parameter_sigma
            .is_some_and(|sigma| !sigma.iter().all(|&s| positive(s)))
        {
            return Err(Error::invalid("parameter_sigma", "must be finite and > 0"));
        }
        if !(0.0..=1.0).contains(&self.min_confidence) {
            return Err(Error::invalid("min_confidence", "must be in [0, 1]"));
        }
        if self.max_iterations == 0 {
            return Err(Error::invalid("max_iterations", "must be at least 1"));
        }
        Ok(())
    }
}

/// How a refinement ended.
#[non_exhaustive]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RefineOutcome {
    /// The lines moved the camera.
    Refined,
    /// Fewer straight pieces than [`RefineOptions::min_lines`]: the first estimate stands.
    TooFewLines,
    /// The lines did not pin the camera down ([`RefineOptions::min_confidence`]): the first
    /// estimate stands.
    WeakEvidence,
    /// Straightening barely lowered the line residual (on lines judged the same for both
    /// cameras, [`LineEvidence::rms_before_px`]): the first estimate stands.
    NoImprovement,
    /// The lines disagree with the first estimate: the refined camera lies more than
    /// [`MAX_PRIOR_SIGMAS`] prior deviations from it. The first estimate stands.
    Inconsistent,
}

impl RefineOutcome {
    /// A short snake-case name (`refined`, `too_few_lines`, `weak_evidence`,
    /// `no_improvement`, `inconsistent`), as the `calibrate` example's JSON writes it.
    #[must_use]
    pub fn name(&self) -> &'static str {
        match self {
            RefineOutcome::Refined => "refined",
            RefineOutcome::TooFewLines => "too_few_lines",
            RefineOutcome::WeakEvidence => "weak_evidence",
            RefineOutcome::NoImprovement => "no_improvement",
            RefineOutcome::Inconsistent => "inconsistent",
        }
    }
}

/// The lines a refinement used.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LineEvidence {
    /// Edge curves found.
    pub curves: usize,
    /// Straight pieces of them used in the last round.
    pub lines: usize,
    /// Edge points of those pieces in the solve.
    pub points: usize,
    /// Robust RMS distance of the undistorted points from their lines through the first
    /// estimate, pixels, over the judging evidence: the lines straight within half a pixel
    /// (more for edges that wander, see [`LineEvidence::edge_wobble_px`]) through the first
    /// estimate or through the refined camera, the same for both.
    pub rms_before_px: f64,
    /// The same through the refined camera.
    pub rms_after_px: f64,
    /// How far the image's long edges wander about straight over about 33 px (the lower
    /// quartile of their RMS distance from a line fitted there), pixels: a few hundredths
    /// for rendered or sharp edges, 0.1-0.2 for mortar, siding or an enlarged photograph.
    /// Above 0.06 px the curves are cut into straight pieces with proportionally wider
    /// tolerances (up to four times), so that such lines stay whole.
    pub edge_wobble_px: f64,
}

/// A refinement's result.
#[derive(Clone, Debug, PartialEq)]
pub struct Refinement {
    /// The refined camera, or the first estimate when the outcome is not
    /// [`RefineOutcome::Refined`]. The whole image lies in its valid domain.
    pub camera: Camera<f64>,
    /// How it ended.
    pub outcome: RefineOutcome,
    /// The lines used (filled as far as the refinement got).
    pub evidence: LineEvidence,
    /// How much the lines narrowed the image corners' uncertainty, in `[0, 1]`: 0 when the
    /// answer is all prior, near 1 when the lines alone decide it.
    pub confidence: f64,
    /// The error to expect of [`Refinement::camera`] at the image corners, as a fraction of
    /// the width (the unit of the paper's error maps): the root-mean-square standard
    /// deviation of the corners' ideal positions after the solve when refined (with the
    /// edge noise scaled up when the lines stay more bent than straight lines do), or under the
    /// prior alone ([`RefineOptions::prior_sigma`]) when the first estimate stands. How well
    /// it predicts the actual error is measured in `models/README.md`.
    pub expected_error: f64,
    /// The parameters the lines determined (of `k1`, `k2`, `k3`, `p1`, `p2`, `cx`, `cy`):
    /// those whose posterior standard deviation is at most half the prior's. All seven are
    /// refined; the others stay close to the first estimate. `fx` and `fy` are added when
    /// the vanishing points of two or three orthogonal line families gave the focal length
    /// (otherwise it is the first estimate's). Empty when the first estimate stands.
    pub determined_parameters: Vec<&'static str>,
    /// Levenberg-Marquardt iterations, all rounds.
    pub iterations: u32,
}

impl Refinement {
    /// Whether the lines moved the camera.
    #[must_use]
    pub fn refined(&self) -> bool {
        self.outcome == RefineOutcome::Refined
    }
}

/// Refines `initial`, a first estimate of the camera that took an 8-bit photo (`channels`
/// 1, 3 or 4, rows `stride` samples apart), from the photo's straight lines.
///
/// # Errors
/// [`Error::InvalidArgument`] for a bad layout, bad options, or an `initial` camera in
/// whose valid domain the image does not lie.
pub fn refine_u8(
    initial: &Camera<f64>,
    pixels: &[u8],
    width: u32,
    height: u32,
    stride: usize,
    channels: u32,
    options: &RefineOptions,
) -> Result<Refinement, Error> {
    let (gray, size) = luma_from_u8(pixels, width, height, stride, channels)?;
    refine_gray(initial, &gray, size, options)
}

/// [`refine_u8`] for an `image` crate image (feature `image`).
///
/// # Errors
/// As [`refine_u8`].
#[cfg(feature = "image")]
pub fn refine_image(
    initial: &Camera<f64>,
    image: &image::DynamicImage,
    options: &RefineOptions,
) -> Result<Refinement, Error> {
    let (gray, size) = luma_from_image(image)?;
    refine_gray(initial, &gray, size, options)
}

/// [`refine_u8`] on a luma plane (grey levels in `[0, 255]`, row-major).
pub(crate) fn refine_gray(
    initial: &Camera<f64>,
    gray: &[f32],
    size: ImageSize,
    options: &RefineOptions,
) -> Result<Refinement, Error> {
    check(initial, size, options)?;
    refine_curves(initial, &image_curves(gray, size, options), size, options)
}

/// The errors of [`refine_gray`] that come before any work.
fn check(initial: &Camera<f64>, size: ImageSize, options: &RefineOptions) -> Result<(), Error> {
    options.validate()?;
    if !initial.image_in_domain(size) {
        return Err(Error::invalid(
            "initial",
            "the image must lie in the camera's valid domain",
        ));
    }
    Ok(())
}

/// [`refine_gray`] from the image's curves, found with `options` ([`image_curves`]).
pub(crate) fn refine_curves(
    initial: &Camera<f64>,
    curves: &Curves,
    size: ImageSize,
    options: &RefineOptions,
) -> Result<Refinement, Error> {
    check(initial, size, options)?;
    let Curves {
        curves,
        edge_wobble_px,
        search_rule,
    } = curves;
    let (edge_wobble_px, search_rule) = (*edge_wobble_px, *search_rule);
    let tolerance_scale = wobble::tolerance_scale(edge_wobble_px);
    let mut result = Refinement {
        camera: *initial,
        outcome: RefineOutcome::TooFewLines,
        evidence: LineEvidence {
            curves: curves.len(),
            edge_wobble_px,
            ..LineEvidence::default()
        },
        confidence: 0.0,
        expected_error: f64::NAN,
        determined_parameters: Vec::new(),
        iterations: 0,
    };
    let (w, h) = (f64::from(size.width()), f64::from(size.height()));
    let diagonal = w.hypot(h);
    let sigma = options
        .parameter_sigma
        .unwrap_or_else(|| prior_sigmas(initial, size, options.prior_sigma * w));
    result.expected_error = problem(&[], size, 0, initial, sigma)
        .corner_spread(&IDENTITY, &ALL, initial)
        .1
        / w;
    // The refined camera keeps a margin of valid domain around the image (points just
    // outside it are undistorted too, by remaps and error maps), as far as the first
    // estimate has one.
    let margin = DOMAIN_MARGIN_FRACTIONS
        .iter()
        .map(|f| (f * w).round() as u32)
        .find(|&m| initial.covers_with_margin(size, m))
        .unwrap_or(0);
    let mut rule = search_rule;
    let judge_rule = SegmentRule {
        tolerance_px: JUDGE_TOLERANCE_PX * tolerance_scale,
        ..search_rule
    };
    let min_tolerance_px = MIN_TOLERANCE_PX * tolerance_scale;
    rule.tolerance_px = (FIRST_TOLERANCE_FRACTION * diagonal).max(min_tolerance_px);
    // Two priors are tried when the lines vote against the first estimate's distortion:
    // centred on the first estimate, and on the camera the lines voted for. A first
    // estimate that bends the lines the wrong way (a network's pincushion for a barrel
    // lens, say) must not pull the solve back to it, nor may a coarse vote throw away what
    // the first estimate knows (tangential terms, k3). The solution that makes the lines
    // straighter wins.
    let lens_like = options.real_lens_prior.then(|| without_tangential(initial));
    let voted = evidence_start(curves, initial, lens_like, size, margin, &search_rule);
    let mut attempts = Vec::with_capacity(2);
    for centre in core::iter::once(voted).chain((voted != *initial).then_some(*initial)) {
        let attempt = cut_and_solve(
            curves,
            &centre,
            size,
            margin,
            sigma,
            (rule, min_tolerance_px),
            options,
        );
        result.evidence.lines = result.evidence.lines.max(attempt.first_lines);
        result.iterations += attempt.iterations;
        if let Some(solution) = attempt.solution {
            attempts.push((centre, solution, attempt.segments));
        }
    }
    if result.evidence.lines < options.min_lines {
        return Ok(result);
    }
    // The two solutions are compared as the solve compares cameras, on the lines straight
    // through either of them, with the prior centred on whichever is the nearest of the
    // first estimate, the first estimate without its tangential terms (for a real lens) and
    // the camera the lines voted for: the vote is a hypothesis as good as the first
    // estimate, so a solution near it pays no more for its distance from a first estimate
    // that may be far off (a network's mild barrel for a strong one, or no distortion).
    // Against the first estimate's prior alone, that distance decided: from no distortion,
    // a chessboard's solution near the vote (k1 −0.064, truth −0.062) lost to the one
    // centred on no distortion (−0.036).
    // The lines straight through the chosen solution, when already worked out for this.
    let mut solution_lines = None;
    if let [(_, one, _), (_, other, _)] = attempts.as_slice() {
        let one_lines = straight_segments(curves, &one.camera, &judge_rule);
        let other_lines = straight_segments(curves, &other.camera, &judge_rule);
        let mut judging = one_lines.clone();
        judging.extend_from_slice(&other_lines);
        let judges: Vec<_> = core::iter::once(*initial)
            .chain(lens_like)
            .chain((Some(voted) != lens_like).then_some(voted))
            .collect();
        let cost = |camera| {
            judges
                .iter()
                .filter_map(|c| problem(&judging, size, margin, c, sigma).posterior_cost(camera))
                .fold(f64::INFINITY, f64::min)
        };
        if cost(&other.camera) < cost(&one.camera) {
            attempts.swap(0, 1);
            solution_lines = Some(other_lines);
        } else {
            solution_lines = Some(one_lines);
        }
    }
    let Some((prior, solution, segments)) = attempts.into_iter().next() else {
        result.outcome = RefineOutcome::NoImprovement;
        return Ok(result);
    };
    let problem = problem(&segments, size, margin, &prior, sigma);
    result.evidence.lines = segments.len();
    result.evidence.points = problem.points();
    // Both cameras are judged on the same lines: those either of them makes straight.
    let mut judging = straight_segments(curves, initial, &judge_rule);
    judging.extend(
        solution_lines.unwrap_or_else(|| straight_segments(curves, &solution.camera, &judge_rule)),
    );
    let judge = self::problem(&judging, size, margin, &prior, sigma);
    result.evidence.rms_before_px = judge.rms(initial).unwrap_or(f64::NAN);
    result.evidence.rms_after_px = judge.rms(&solution.camera).unwrap_or(f64::NAN);
    result.confidence = (1.0 - solution.posterior_ratio).clamp(0.0, 1.0);
    let plausible = solution.u.iter().all(|v| v.abs() <= MAX_PRIOR_SIGMAS);
    result.outcome = if result.confidence < options.min_confidence {
        RefineOutcome::WeakEvidence
    } else if !plausible {
        RefineOutcome::Inconsistent
    } else if result
        .evidence
        .rms_after_px
        .partial_cmp(&(MIN_IMPROVEMENT * result.evidence.rms_before_px))
        != Some(core::cmp::Ordering::Less)
    {
        RefineOutcome::NoImprovement
    } else {
        RefineOutcome::Refined
    };
    if result.refined() {
        result.camera = solution.camera;
        result.expected_error = solution.corner_sd_px / w;
        result.determined_parameters = FREED
            .iter()
            .zip(solution.posterior_sd)
            .filter(|(_, sd)| *sd <= DETERMINED_SD)
            .map(|(p, _)| p.name())
            .collect();
        // The principal point's uncertainty after the solve, pixels.
        let (cx, cy) = (slot(Parameter::Cx), slot(Parameter::Cy));
        let principal_sd = solution.posterior_sd[cx].max(solution.posterior_sd[cy]) * sigma[cx];
        if let Some(camera) =
            focal_from_vanishing_points(&segments, &solution.camera, principal_sd, size)
        {
            result.camera = camera;
            result.determined_parameters.extend(["fx", "fy"]);
        }
    }
    Ok(result)
}

/// An image's edge curves and the rule its lines are cut by.
pub(crate) struct Curves {
    curves: Vec<Vec<DVec2>>,
    /// [`LineEvidence::edge_wobble_px`].
    edge_wobble_px: f64,
    /// Cuts curves into straight pieces with the search's tolerance (widened for edges
    /// that wander).
    search_rule: SegmentRule,
}

/// The edge curves of a luma plane, off its frame (step 1 of the module's list), for
/// `options` that passed [`RefineOptions::validate`].
pub(crate) fn image_curves(gray: &[f32], size: ImageSize, options: &RefineOptions) -> Curves {
    let threshold = options.edge_threshold as f32;
    let mut edges = edges::detect_edges(gray, size, options.edge_sigma as f32, 0.5 * threshold);
    let frame = frame::FrameMask::find(gray, size, options.edge_sigma as f32);
    edges.retain(|p| !frame.near(p.x, p.y));
    let ridges = edges.split_thin_ridges(THIN_RIDGE_PX);
    let mut curves = curves_of(&edges, threshold);
    curves.extend(
        curves_of(&ridges, threshold)
            .into_iter()
            .filter(|curve| long_and_nearly_straight(curve, size)),
    );
    let edge_wobble_px = wobble::edge_wobble_px(&curves, size);
    let diagonal = f64::from(size.width()).hypot(f64::from(size.height()));
    let search_rule = SegmentRule {
        tolerance_px: SEARCH_TOLERANCE_PX * wobble::tolerance_scale(edge_wobble_px),
        min_points: MIN_CURVE_POINTS,
        min_piece_px: MIN_PIECE_FRACTION * diagonal,
        max_gap_px: MAX_GAP_FRACTION * diagonal,
        min_length_px: options.min_line_length * diagonal,
        max_points: MAX_SEGMENT_POINTS,
        max_segments: MAX_SEGMENTS,
    };
    Curves {
        curves,
        edge_wobble_px,
        search_rule,
    }
}

/// The curves of `edges` (chained by [`chains::chain_edges`], strong enough somewhere to
/// pass `threshold`), as points.
fn curves_of(edges: &edges::EdgeMap, threshold: f32) -> Vec<Vec<DVec2>> {
    chains::chain_edges(edges, threshold, MIN_CURVE_POINTS)
        .iter()
        .map(|chain| {
            chain
                .iter()
                .map(|&i| {
                    let p = edges.points[i];
                    DVec2::new(f64::from(p.x), f64::from(p.y))
                })
                .collect()
        })
        .collect()
}

/// Whether a curve along a thin ridge is evidence: its ends at least
/// [`RIDGE_MIN_EXTENT_FRACTION`] of the image diagonal apart, and no point farther from the
/// chord between them than [`RIDGE_MAX_BEND`] of its length.
fn long_and_nearly_straight(curve: &[DVec2], size: ImageSize) -> bool {
    let diagonal = f64::from(size.width()).hypot(f64::from(size.height()));
    let (Some(&first), Some(&last)) = (curve.first(), curve.last()) else {
        return false;
    };
    let chord = last - first;
    let length = chord.length();
    if length < RIDGE_MIN_EXTENT_FRACTION * diagonal {
        return false;
    }
    let normal = chord.perp() / length;
    curve
        .iter()
        .all(|&p| (p - first).dot(normal).abs() <= RIDGE_MAX_BEND * length)
}

/// `camera` with the focal length the vanishing points of `lines` give (the aspect ratio
/// kept, the distortion coefficients scaled so that every pixel undistorts to the same
/// place, which leaves the lines as straight as they were); `None` when the lines do not
/// give it ([`focal::focal_from_lines`]).
fn focal_from_vanishing_points(
    lines: &[segments::Segment],
    camera: &Camera<f64>,
    principal_sd_px: f64,
    size: ImageSize,
) -> Option<Camera<f64>> {
    let image_lines: Vec<focal::ImageLine> = lines
        .iter()
        .filter_map(|line| {
            let mut ideal = line.points.clone();
            let report = camera.undistort_pixels_in_place(&mut ideal, &SOLVE_CRITERIA);
            let failed = report.invalid + report.out_of_domain + report.not_converged;
            (failed == 0)
                .then(|| focal::ImageLine::through(&ideal))
                .flatten()
        })
        .collect();
    let k = camera.intrinsics();
    let f = focal::focal_from_lines(
        &image_lines,
        DVec2::new(k.cx, k.cy),
        principal_sd_px,
        f64::from(size.width()),
        f64::from(size.height()),
    )?;
    // With fx and fy scaled by s, normalized coordinates shrink by s: k_n scales by s^2n and
    // the tangential terms by s.
    let s = f / k.fx;
    let d = camera.distortion();
    Camera::new(
        crate::Intrinsics {
            fx: k.fx * s,
            fy: k.fy * s,
            ..*k
        },
        Distortion {
            k1: d.k1 * s.powi(2),
            k2: d.k2 * s.powi(4),
            k3: d.k3 * s.powi(6),
            p1: d.p1 * s,
            p2: d.p2 * s,
        },
    )
    .ok()
    .filter(|c| c.image_in_domain(size))
}

/// One solve: its last solution (none when the first failed), the lines of its last cut,
/// how many lines the first cut found, and its iterations.
struct Attempt {
    solution: Option<solve::Solution>,
    segments: Vec<segments::Segment>,
    first_lines: usize,
    iterations: u32,
}

/// Cuts the curves into lines through `prior` and solves with the prior centred on it,
/// cutting and solving again with a shrinking tolerance (from `rule`'s, halving down to
/// `min_tolerance_px`) as the camera improves; the last solve is on the last cut.
fn cut_and_solve(
    curves: &[Vec<DVec2>],
    prior: &Camera<f64>,
    size: ImageSize,
    margin: u32,
    sigma: [f64; PARAMETERS],
    (mut rule, min_tolerance_px): (SegmentRule, f64),
    options: &RefineOptions,
) -> Attempt {
    let first = straight_segments(curves, prior, &rule);
    let mut attempt = Attempt {
        solution: None,
        first_lines: first.len(),
        segments: first,
        iterations: 0,
    };
    if attempt.first_lines < options.min_lines {
        return attempt;
    }
    for round in 0..ROUNDS {
        // The first, loosest cut still holds curves that are not lines: only k1 and k2 move.
        let free = if round == 0 { RADIAL_PAIR } else { ALL };
        let start = attempt
            .solution
            .map_or([0.0; PARAMETERS], |s: solve::Solution| s.u);
        let Some(solution) = problem(&attempt.segments, size, margin, prior, sigma).solve(
            &start,
            &free,
            options.max_iterations,
        ) else {
            break;
        };
        attempt.iterations += solution.iterations;
        attempt.solution = Some(solution);
        if rule.tolerance_px <= min_tolerance_px {
            break;
        }
        rule.tolerance_px = (0.5 * rule.tolerance_px).max(min_tolerance_px);
        let cut = straight_segments(curves, &solution.camera, &rule);
        if cut.len() < options.min_lines {
            break;
        }
        attempt.segments = cut;
    }
    if let Some(solution) = attempt.solution {
        let lines = problem(&attempt.segments, size, margin, prior, sigma);
        let scale = noise_scale(&lines, &solution.camera);
        if scale > 1.0 {
            let scaled = Problem {
                edge_noise_px: EDGE_NOISE_PX * scale,
                ..lines
            };
            if let Some(rescaled) = scaled.solve(&solution.u, &ALL, options.max_iterations) {
                attempt.iterations += rescaled.iterations;
                attempt.solution = Some(rescaled);
            }
        }
    }
    attempt
}

/// How much more bent than straight scene lines `lines` stay through `camera`: their
/// sagittas' robust spread over [`STRAIGHT_SAGITTA_PX`], at least 1.
fn noise_scale(lines: &Problem<'_>, camera: &Camera<f64>) -> f64 {
    let Some(mut sagittas) = lines.sagittas(camera) else {
        return 1.0;
    };
    if sagittas.is_empty() {
        return 1.0;
    }
    sagittas.iter_mut().for_each(|s| *s = s.abs());
    sagittas.sort_by(f64::total_cmp);
    let spread = 1.4826 * sagittas[sagittas.len() / 2];
    (spread / STRAIGHT_SAGITTA_PX).max(1.0)
}

/// The camera to start the solve from and to centre its prior on, whichever straightens
/// most of the lines: the first estimate, `lens_like` (the first estimate without its
/// tangential terms, for a real lens), or the Brown-Conrady fit of a division model, which
/// has no tangential terms. That model is the one the lines vote for ([`search`]), unless
/// the lines agree on their own lenses ([`consensus`]): then it is a little stronger than
/// what they agree on.
fn evidence_start(
    curves: &[Vec<DVec2>],
    initial: &Camera<f64>,
    lens_like: Option<Camera<f64>>,
    size: ImageSize,
    margin: u32,
    rule: &SegmentRule,
) -> Camera<f64> {
    let diagonal = f64::from(size.width()).hypot(f64::from(size.height()));
    let reading = consensus::read(curves, initial, size, rule);
    let lambda = if reading.gain >= MIN_CONSENSUS_GAIN {
        search::division_at(
            reading.corner_fraction + START_ABOVE_CONSENSUS,
            initial,
            size,
        )
    } else {
        search::best_division(curves, initial, size, rule).lambda
    };
    let division = search::brown_from_division(lambda, initial, size);
    let score =
        |camera: &Camera<f64>| search::support(&straight_segments(curves, camera, rule), diagonal);
    let mut best = (*initial, score(initial));
    for candidate in [lens_like, division]
        .into_iter()
        .flatten()
        .filter(|c| c.covers_with_margin(size, margin))
    {
        let support = score(&candidate);
        if support > best.1 {
            best = (candidate, support);
        }
    }
    best.0
}

/// `camera` with its tangential terms set to zero; `camera` itself if that camera is
/// invalid.
fn without_tangential(camera: &Camera<f64>) -> Camera<f64> {
    camera
        .with_distortion(Distortion {
            p1: 0.0,
            p2: 0.0,
            ..*camera.distortion()
        })
        .unwrap_or(*camera)
}

fn problem<'a>(
    segments: &'a [segments::Segment],
    size: ImageSize,
    margin: u32,
    prior: &'a Camera<f64>,
    sigma: [f64; PARAMETERS],
) -> Problem<'a> {
    Problem {
        segments,
        size,
        domain_margin_px: margin,
        prior,
        sigma,
        edge_noise_px: EDGE_NOISE_PX,
        cauchy_scale: CAUCHY_SCALE,
        points_per_segment: POINTS_PER_SEGMENT,
    }
}

/// The information of the prior alone, in whitened units.
const IDENTITY: [[f64; PARAMETERS]; PARAMETERS] = {
    let mut m = [[0.0; PARAMETERS]; PARAMETERS];
    let mut i = 0;
    while i < PARAMETERS {
        m[i][i] = 1.0;
        i += 1;
    }
    m
};

/// Prior standard deviations of k1, k2, k3, p1, p2, cx, cy for which each alone moves the
/// farthest image corner by `corner_px`.
fn prior_sigmas(camera: &Camera<f64>, size: ImageSize, corner_px: f64) -> [f64; PARAMETERS] {
    let k = camera.intrinsics();
    let criteria = Criteria::default();
    let radius = size
        .corner_pixels()
        .iter()
        .filter_map(|&corner| camera.undistort_pixel(corner, &criteria).ok())
        .map(|s| camera.to_normalized(s.point).length())
        .fold(0.0f64, f64::max)
        .max(1e-3);
    let f = k.fx.max(k.fy);
    let radial = |power: i32| corner_px / (f * radius.powi(power));
    let tangential = TANGENTIAL_PRIOR_SHARE * corner_px / (3.0 * f * radius * radius);
    [
        radial(3),
        radial(5),
        radial(7),
        tangential,
        tangential,
        corner_px,
        corner_px,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_long_and_nearly_straight_ridges_are_evidence() {
        let size = ImageSize::new(1280, 720).unwrap();
        // The diagonal is 1469 px: at least 294 px end to end.
        let arc = |length: f64, bend: f64| -> Vec<DVec2> {
            (0..=100)
                .map(|i| {
                    let t = f64::from(i) / 100.0;
                    // A parabola of height `bend · length` in the middle.
                    DVec2::new(
                        100.0 + length * t,
                        300.0 + 4.0 * bend * length * t * (1.0 - t),
                    )
                })
                .collect()
        };
        assert!(long_and_nearly_straight(&arc(400.0, 0.0), size));
        assert!(long_and_nearly_straight(&arc(400.0, 0.03), size));
        assert!(
            !long_and_nearly_straight(&arc(400.0, 0.06), size),
            "a whisker"
        );
        assert!(
            !long_and_nearly_straight(&arc(250.0, 0.0), size),
            "a short bar"
        );
        assert!(!long_and_nearly_straight(&[], size));
    }
}

/// Times the edge stage and the curve stage (edges, frame, thin ridges, chains:
/// [`image_curves`]) on a rendered 1920×1080 street, one thread:
/// `cargo test --release --all-features --lib stage_timing -- --ignored --nocapture`
/// (`benches/compare_refine.py` runs each and prints it beside OpenCV's blur + Canny on
/// the same image; `benches/README.md` has the figures).
#[cfg(all(test, feature = "synth"))]
mod timing {
    use super::*;

    /// The street's luma plane.
    fn street() -> (Vec<f32>, ImageSize) {
        let size = ImageSize::new(1920, 1080).unwrap();
        let sample = crate::synth::DatasetConfig::new(size, 11)
            .sample(4, &[])
            .unwrap();
        let (gray, _) =
            crate::gray::luma_from_u8(sample.image.as_raw(), 1920, 1080, 1920 * 3, 3).unwrap();
        (gray, size)
    }

    /// The best of 15 runs of `stage`, seconds, and its last result.
    fn best_of_15<T>(mut stage: impl FnMut() -> T) -> (f64, T) {
        let mut best = f64::MAX;
        let mut last = None;
        for _ in 0..15 {
            let t = std::time::Instant::now();
            let out = stage();
            best = best.min(t.elapsed().as_secs_f64());
            last = Some(out);
        }
        (best, last.unwrap())
    }

    #[test]
    #[ignore = "a measurement, run by hand"]
    fn edge_stage_timing() {
        let (gray, size) = street();
        // The default options' low threshold (half of `edge_threshold`).
        let (best, e) = best_of_15(|| edges::detect_edges(&gray, size, 1.0, 3.0));
        let n = e.points.len();
        let sum: f64 = e
            .points
            .iter()
            .map(|p| f64::from(p.x) + f64::from(p.y) * 3.0 + f64::from(p.magnitude))
            .sum();
        assert!(n > 1000, "a street has edges");
        println!(
            "edges {:.2} ms (best of 15), {n} points, checksum {sum:.6}",
            best * 1e3
        );
    }

    #[test]
    #[ignore = "a measurement, run by hand"]
    fn curve_stage_timing() {
        let (gray, size) = street();
        let options = RefineOptions::default();
        let (best, found) = best_of_15(|| image_curves(&gray, size, &options));
        let count = found.curves.len();
        let sum: f64 = found.curves.iter().flatten().map(|p| p.x + 3.0 * p.y).sum();
        assert!(count > 10, "a street has curves");
        println!(
            "curves {:.2} ms (best of 15), {count} curves, checksum {sum:.6}",
            best * 1e3
        );
    }
}
