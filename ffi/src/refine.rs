//! Plumb-line refinement: a first estimate of the camera made exact with the photo's
//! straight lines.

use brown_conrady::refine::{refine_u8, RefineOptions, RefineOutcome, Refinement};

use crate::guard::{boundary, check_pointer, input, output, photo, Failure};
use crate::{bc_camera, bc_status};

/// How [`bc_refine_u8`] and `bc_estimator_estimate_refined_u8` look for lines and how far
/// they trust them. Start from `bc_refine_options_default`; every field is validated.
/// The camera is taken for a real lens, whose tangential terms are of order 1e-3: the first
/// estimate's are doubted (Rust's `RefineOptions::real_lens_prior`).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct bc_refine_options {
    /// Standard deviation of the smoothing before edge detection, pixels (0, 10].
    pub edge_sigma: f64,
    /// Gradient magnitude, grey levels per pixel, an edge curve must reach (curves continue
    /// down to half of it).
    pub edge_threshold: f64,
    /// Fewest straight pieces for a refinement (at least 1).
    pub min_lines: u32,
    /// Shortest straight piece, as a fraction of the image diagonal, (0, 1].
    pub min_line_length: f64,
    /// How far the first estimate may have the image corners wrong, as a fraction of the
    /// width: the prior's standard deviation.
    pub prior_sigma: f64,
    /// Below this confidence, in [0, 1], the first estimate is returned.
    pub min_confidence: f64,
    /// Most Levenberg-Marquardt iterations per round (at least 1).
    pub max_iterations: u32,
}

/// How a refinement ended. The numbers are part of the ABI.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum bc_refine_outcome {
    /// The lines moved the camera.
    BC_REFINE_APPLIED = 0,
    /// Too few straight pieces: the first estimate stands.
    BC_REFINE_TOO_FEW_LINES = 1,
    /// The lines did not pin the camera down: the first estimate stands.
    BC_REFINE_WEAK_EVIDENCE = 2,
    /// Straightening barely lowered the line residual: the first estimate stands.
    BC_REFINE_NO_IMPROVEMENT = 3,
    /// The lines disagree with the first estimate beyond its prior: it stands.
    BC_REFINE_INCONSISTENT = 4,
}

/// What a refinement used and how it ended.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct bc_refine_report {
    /// How it ended; the camera written is the first estimate unless `BC_REFINE_APPLIED`.
    pub outcome: bc_refine_outcome,
    /// Edge curves found.
    pub curves: u32,
    /// Straight pieces used.
    pub lines: u32,
    /// Edge points in the solve.
    pub points: u32,
    /// Robust RMS distance of the undistorted points from their lines through the first
    /// estimate, pixels.
    pub rms_before_px: f64,
    /// The same through the answer.
    pub rms_after_px: f64,
    /// How much the lines narrowed the corners' uncertainty, in [0, 1].
    pub confidence: f64,
    /// The first estimate: the network's camera for `bc_estimator_estimate_refined_u8`,
    /// the caller's `initial` for `bc_refine_u8`.
    pub first_estimate: bc_camera,
}

impl bc_refine_options {
    fn from_options(o: &RefineOptions) -> Self {
        bc_refine_options {
            edge_sigma: o.edge_sigma,
            edge_threshold: o.edge_threshold,
            min_lines: u32::try_from(o.min_lines).unwrap_or(u32::MAX),
            min_line_length: o.min_line_length,
            prior_sigma: o.prior_sigma,
            min_confidence: o.min_confidence,
            max_iterations: o.max_iterations,
        }
    }

    /// The Rust options (validated by the refinement itself).
    pub(crate) fn to_options(self) -> RefineOptions {
        RefineOptions {
            edge_sigma: self.edge_sigma,
            edge_threshold: self.edge_threshold,
            min_lines: self.min_lines as usize,
            min_line_length: self.min_line_length,
            prior_sigma: self.prior_sigma,
            min_confidence: self.min_confidence,
            max_iterations: self.max_iterations,
            ..RefineOptions::default()
        }
    }
}

impl bc_refine_report {
    pub(crate) fn new(refinement: &Refinement, first: &bc_camera) -> Self {
        let e = &refinement.evidence;
        let count = |n: usize| u32::try_from(n).unwrap_or(u32::MAX);
        bc_refine_report {
            outcome: match refinement.outcome {
                RefineOutcome::Refined => bc_refine_outcome::BC_REFINE_APPLIED,
                RefineOutcome::TooFewLines => bc_refine_outcome::BC_REFINE_TOO_FEW_LINES,
                RefineOutcome::WeakEvidence => bc_refine_outcome::BC_REFINE_WEAK_EVIDENCE,
                RefineOutcome::NoImprovement => bc_refine_outcome::BC_REFINE_NO_IMPROVEMENT,
                // `Inconsistent`, and any outcome added later: the first estimate stands.
                _ => bc_refine_outcome::BC_REFINE_INCONSISTENT,
            },
            curves: count(e.curves),
            lines: count(e.lines),
            points: count(e.points),
            rms_before_px: e.rms_before_px,
            rms_after_px: e.rms_after_px,
            confidence: refinement.confidence,
            first_estimate: *first,
        }
    }
}

/// The options behind a possibly NULL pointer: the defaults for NULL.
///
/// # Safety
/// A non-NULL `options` points to a `bc_refine_options`.
pub(crate) unsafe fn options_or_default(
    options: *const bc_refine_options,
) -> Result<RefineOptions, Failure> {
    if options.is_null() {
        return Ok(RefineOptions::default());
    }
    Ok(input!(options).to_options())
}

/// Writes the report where `report` points, unless it is NULL.
///
/// # Safety
/// A non-NULL `report` points to writable memory for a `bc_refine_report`.
pub(crate) unsafe fn write_report(
    report: *mut bc_refine_report,
    value: bc_refine_report,
) -> Result<(), Failure> {
    if !report.is_null() {
        check_pointer(report as *const bc_refine_report, "report")?;
        // SAFETY: non-null and aligned (checked); the caller passes writable memory.
        unsafe { *report = value };
    }
    Ok(())
}

/// Writes the default refinement options into `*out`.
///
/// # Safety
/// `out` points to a writable `bc_refine_options`.
#[no_mangle]
pub unsafe extern "C" fn bc_refine_options_default(out: *mut bc_refine_options) -> bc_status {
    boundary(|| {
        let out = output!(out);
        *out = bc_refine_options::from_options(&RefineOptions::default());
        Ok(())
    })
}

/// Refines `*initial`, a first estimate of the camera that took an 8-bit photo of
/// `width × height` pixels (`channels` 1, 3 or 4 interleaved samples, rows `stride` bytes
/// apart), with the photo's straight lines, into `*out`. `options` NULL means the defaults;
/// `report` may be NULL. Where the lines do not suffice `*out` is `*initial` and the
/// report says why. Nothing is written on failure: `BC_INVALID_ARGUMENT` for bad options,
/// a bad layout, or an `initial` camera in whose valid domain the image does not lie.
///
/// # Safety
/// `initial` points to a `bc_camera`; `pixels` to at least
/// `(height - 1) · stride + width · channels` bytes; `options` is NULL or points to a
/// `bc_refine_options`; `out` to a writable `bc_camera`; `report` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn bc_refine_u8(
    initial: *const bc_camera,
    pixels: *const u8,
    width: u32,
    height: u32,
    stride: usize,
    channels: u32,
    options: *const bc_refine_options,
    out: *mut bc_camera,
    report: *mut bc_refine_report,
) -> bc_status {
    boundary(|| {
        let first = input!(initial);
        let camera = first.to_camera()?;
        // SAFETY: the caller's contract.
        let options = unsafe { options_or_default(options)? };
        let out = output!(out);
        // SAFETY: the caller's contract: the photo's bytes at `pixels`.
        let data = unsafe { photo(pixels, width, height, stride, channels)? };
        let refinement = refine_u8(&camera, data, width, height, stride, channels, &options)?;
        // SAFETY: the caller's contract.
        unsafe { write_report(report, bc_refine_report::new(&refinement, &first))? };
        *out = bc_camera::from_camera(&refinement.camera);
        Ok(())
    })
}
