//! Each line's own lens, and the lens most lines agree on: the image's lines are cut as they
//! stand (through no camera, with a tolerance loose enough to keep a bent line whole), each
//! gets the one-parameter division model that makes it straightest, and the division
//! models are pooled by a robust likelihood. In the spirit of Bukhari and Dailey
//! ("Automatic Radial Distortion Estimation from a Single Image", JMIV 2013), who fit
//! each arc's circle; the line is straightened directly here, which needs no circle fit.
//!
//! Unlike the vote ([`super::search`]), no candidate cuts the evidence it is judged by,
//! and the support does not grow with a candidate's barrel. Its gain over no distortion
//! says whether the lines agree: on chessboards and streets they do, on cluttered
//! photographs they mostly do not (`models/README.md`, "Each line's own division
//! parameter").

use glam::DVec2;

use super::search::{division_lambda, farthest_corner_radius, COARSE_FROM, COARSE_TO};
use super::segments::{lines_of, Moments, SegmentRule};
use crate::{Camera, ImageSize};

/// The tolerance the image's lines are cut with, as a fraction of the diagonal (3.2 px at
/// 640×480, 5.9 px at 1280×720): loose, so that a line the lens bends stays in a few long
/// pieces (the one value tried).
const CUT_FRACTION: f64 = 0.004;
/// Most lines read (the longest).
const MAX_LINES: usize = 400;
/// The corner displacements (fractions of the width) a line's own lens is sought over:
/// wider than the consensus's range, so that a line's best lens at its end is known to lie
/// beyond it.
const LINE_RANGE: (f64, f64) = (-0.08, 0.25);
/// Golden-section steps per line: the range shrinks to 0.618⁴⁰ of itself.
const LINE_STEPS: usize = 40;
/// A line counts when its own lens leaves its points within this share (RMS) of the
/// tolerance of the rule [`read`] is given, before that rule is loosened to cut: corners,
/// curves of the scene and edges that wander are no lines.
const STRAIGHT_SHARE: f64 = 0.5;
/// Edge noise, pixels, for each line's uncertainty.
const EDGE_NOISE_PX: f64 = super::EDGE_NOISE_PX;
/// How far apart two lines' lenses may be and still agree, beyond their uncertainties
/// (fraction of the width): real lenses are not exactly division models.
const KERNEL: f64 = 0.01;
/// The share of lines the pooling expects to be straight in the scene.
const INLIER_SHARE: f64 = 0.5;
/// Steps of the consensus's grid over [`COARSE_FROM`, `COARSE_TO`].
const GRID: usize = 400;

/// What the lines agree on.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Reading {
    /// The corner displacement, as a fraction of the width (positive: barrel).
    pub corner_fraction: f64,
    /// The pooled log-likelihood over no distortion: 0 when the lines agree on none.
    pub gain: f64,
}

/// The lens the lines of `curves` agree on, with `first`'s focal length and principal
/// point; `rule` cuts the lines (its tolerance loosened to [`CUT_FRACTION`]) and, with its
/// own tolerance, says which are straight under their own lens ([`STRAIGHT_SHARE`]).
pub(crate) fn read(
    curves: &[Vec<DVec2>],
    first: &Camera<f64>,
    size: ImageSize,
    rule: &SegmentRule,
) -> Reading {
    pool(&own_lenses(curves, first, size, rule).lenses)
}

/// The lines of an image and their own lenses.
pub(crate) struct OwnLenses {
    /// Lines cut (at most [`MAX_LINES`]).
    pub cut: usize,
    /// The (corner displacement, standard deviation) of each line straight under its own
    /// lens.
    pub lenses: Vec<(f64, f64)>,
}

/// Each line of `curves` (cut as [`read`] says) with its own lens, where it has one.
pub(crate) fn own_lenses(
    curves: &[Vec<DVec2>],
    first: &Camera<f64>,
    size: ImageSize,
    rule: &SegmentRule,
) -> OwnLenses {
    let diagonal = f64::from(size.width()).hypot(f64::from(size.height()));
    let cut = SegmentRule {
        tolerance_px: (CUT_FRACTION * diagonal).max(rule.tolerance_px),
        max_segments: MAX_LINES,
        ..*rule
    };
    let flat: Vec<DVec2> = curves.iter().flatten().copied().collect();
    let k = first.intrinsics();
    let focal = k.fx.max(k.fy);
    let lens = Lens {
        focal,
        corner: farthest_corner_radius(first, size),
        width_over_focal: f64::from(size.width()) / focal,
    };
    let mut normalized = Vec::new();
    let lines = lines_of(curves, &flat, &cut);
    let lenses = lines
        .iter()
        .filter_map(|line| {
            normalized.clear();
            normalized.extend(line.points.iter().map(|&p| first.to_normalized(p)));
            own_lens(&normalized, lens, STRAIGHT_SHARE * rule.tolerance_px)
        })
        .collect();
    OwnLenses {
        cut: lines.len(),
        lenses,
    }
}

/// What a line's division models are measured with: the focal length (pixels), the
/// normalized radius of the farthest corner and the width in focal lengths.
#[derive(Clone, Copy)]
struct Lens {
    focal: f64,
    corner: f64,
    width_over_focal: f64,
}

/// The corner displacement whose division model makes the `normalized` points of a line
/// straightest, and its standard deviation; `None` when no lens in [`LINE_RANGE`] makes
/// them straight within `tolerance_px`, or the best lies at its end.
fn own_lens(normalized: &[DVec2], lens: Lens, tolerance_px: f64) -> Option<(f64, f64)> {
    let f = lens.focal;
    let mut ideal = Vec::with_capacity(normalized.len());
    let n = normalized.len() as f64;
    // Σ of the squared distances of the undistorted points from their line, in pixels of
    // the image (the undistorted ones shrunk by the line's mean enlargement).
    let mut cost = |fraction: f64| -> f64 {
        let lambda = division_lambda(fraction, lens.corner, lens.width_over_focal);
        ideal.clear();
        let mut enlargement = 0.0;
        for x in normalized {
            let scale = 1.0 + lambda * x.length_squared();
            if !scale.is_finite() || scale <= 0.0 {
                return f64::INFINITY;
            }
            ideal.push(*x * (f / scale));
            enlargement += 1.0 / scale;
        }
        let rms = Moments::of(&ideal).rms_residual() * n / enlargement;
        rms * rms * n
    };
    let golden = 0.5 * (5f64.sqrt() - 1.0);
    let (mut a, mut b) = LINE_RANGE;
    let (mut c, mut d) = (b - golden * (b - a), a + golden * (b - a));
    let (mut fc, mut fd) = (cost(c), cost(d));
    for _ in 0..LINE_STEPS {
        if fc < fd {
            (b, d, fd) = (d, c, fc);
            c = b - golden * (b - a);
            fc = cost(c);
        } else {
            (a, c, fc) = (c, d, fd);
            d = a + golden * (b - a);
            fd = cost(d);
        }
    }
    let best = 0.5 * (a + b);
    let at_best = cost(best);
    let h = 1e-3 * (LINE_RANGE.1 - LINE_RANGE.0);
    let rms = (at_best / n).sqrt();
    if !rms.is_finite()
        || rms > tolerance_px
        || best <= LINE_RANGE.0 + 2.0 * h
        || best >= LINE_RANGE.1 - 2.0 * h
    {
        return None;
    }
    // The cost is Σ r² with r of noise σ: var = 2σ² / its second derivative.
    let curvature = (cost(best + h) - 2.0 * at_best + cost(best - h)) / (h * h);
    (curvature > 0.0).then(|| {
        (
            best,
            (2.0 * EDGE_NOISE_PX * EDGE_NOISE_PX / curvature).sqrt(),
        )
    })
}

/// The corner displacement of most agreement among the lines' own (displacement,
/// deviation): the maximum of [`gain`] on [`GRID`] steps.
pub(crate) fn pool(lines: &[(f64, f64)]) -> Reading {
    let width = COARSE_TO - COARSE_FROM;
    let none = score(lines, 0.0);
    let mut best = Reading {
        corner_fraction: 0.0,
        gain: 0.0,
    };
    for i in 0..=GRID {
        let fraction = COARSE_FROM + width * i as f64 / GRID as f64;
        let gain = score(lines, fraction) - none;
        if gain > best.gain {
            best = Reading {
                corner_fraction: fraction,
                gain,
            };
        }
    }
    best
}

/// How much better the lines' own (displacement, deviation) agree on the corner
/// displacement `fraction` than on none (a log-likelihood ratio, see [`score`]).
pub(crate) fn gain(lines: &[(f64, f64)], fraction: f64) -> f64 {
    score(lines, fraction) - score(lines, 0.0)
}

/// The log-likelihood (up to a constant) of the corner displacement `fraction` given the
/// lines' own (displacement, deviation): a mixture of [`INLIER_SHARE`] normal agreement
/// and uniform disagreement over the consensus's range.
fn score(lines: &[(f64, f64)], fraction: f64) -> f64 {
    let outlier = (1.0 - INLIER_SHARE) / (COARSE_TO - COARSE_FROM);
    lines
        .iter()
        .map(|&(own, sd)| {
            let variance = sd * sd + KERNEL * KERNEL;
            let density = (-(fraction - own).powi(2) / (2.0 * variance)).exp()
                / (2.0 * core::f64::consts::PI * variance).sqrt();
            (INLIER_SHARE * density / outlier).ln_1p()
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::super::search::test_rule;
    use super::*;
    use crate::Distortion;

    /// A grid of long scene lines seen through `camera`.
    fn lines_through(camera: &Camera<f64>) -> Vec<Vec<DVec2>> {
        let mut curves = Vec::new();
        for j in 0..6 {
            let y = 30.0 + 84.0 * f64::from(j);
            curves.push(
                (0..560)
                    .map(|u| camera.distort_pixel(DVec2::new(40.0 + f64::from(u), y)))
                    .collect(),
            );
        }
        for i in 0..7 {
            let x = 30.0 + 96.0 * f64::from(i);
            curves.push(
                (0..400)
                    .map(|u| camera.distort_pixel(DVec2::new(x, 40.0 + f64::from(u))))
                    .collect(),
            );
        }
        curves
    }

    #[test]
    fn long_lines_agree_on_the_lens_they_are_seen_through() {
        let size = ImageSize::new(640, 480).unwrap();
        let pinhole = Camera::from_hfov(80.0, size, 319.5, 239.5).unwrap();
        let truth = pinhole
            .with_distortion(Distortion {
                k1: -0.08,
                k2: 0.02,
                ..Distortion::NONE
            })
            .unwrap();
        let reading = read(&lines_through(&truth), &pinhole, size, &test_rule());
        let want = crate::synth::corner_displacement(&truth, size).unwrap() / 640.0;
        // The reading is a division model, which bends the border a little differently
        // from this Brown-Conrady lens (0.0508 read for 0.0464 when written).
        assert!(
            (reading.corner_fraction - want).abs() < 0.006,
            "read {reading:?}, truth {want}"
        );
        assert!(reading.gain > 3.0, "{reading:?}");
    }

    #[test]
    fn straight_lines_agree_on_no_lens() {
        let size = ImageSize::new(640, 480).unwrap();
        let pinhole = Camera::from_hfov(80.0, size, 319.5, 239.5).unwrap();
        let reading = read(&lines_through(&pinhole), &pinhole, size, &test_rule());
        assert!(reading.corner_fraction.abs() <= 0.002, "{reading:?}");
    }

    #[test]
    fn curves_that_no_lens_straightens_carry_no_reading() {
        // Circles about the image (wheels, plates): each arc has a division model that
        // makes it straight only far outside the range, or none.
        let size = ImageSize::new(640, 480).unwrap();
        let pinhole = Camera::from_hfov(80.0, size, 319.5, 239.5).unwrap();
        let curves: Vec<Vec<DVec2>> = (0..6)
            .map(|i| {
                let centre = DVec2::new(100.0 + 90.0 * f64::from(i), 240.0);
                (0..200)
                    .map(|u| {
                        let a = f64::from(u) / 200.0 * core::f64::consts::PI;
                        centre + 40.0 * DVec2::new(a.cos(), a.sin())
                    })
                    .collect()
            })
            .collect();
        let reading = read(&curves, &pinhole, size, &test_rule());
        assert_eq!(reading.gain, 0.0, "{reading:?}");
    }
}
