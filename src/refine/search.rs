//! A start from the evidence alone: the one-parameter division model
//! `x_u = x_d / (1 + λ r_d²)` (in the first estimate's normalized coordinates, so only its
//! focal length and principal point are used) is tried over a grid of corner displacements,
//! each candidate's undistorted edge curves are cut into straight pieces and joined into
//! lines, and the candidate whose lines are longest wins: a distortion-aware vote in the
//! spirit of Alemán-Flores, Alvarez, Gomez and Santana-Cedrés ("Automatic Lens Distortion
//! Correction Using One-Parameter Division Models", IPOL 2014). The winner is converted to
//! Brown-Conrady k1, k2, k3 by least squares over the image.
//!
//! The division model is used for the vote because it undistorts in closed form and is
//! one-to-one for every barrel candidate, so no candidate needs the iterative inverse or a
//! domain check.

use glam::DVec2;

use super::segments::{lines_of, Segment, SegmentRule};
use crate::{Camera, Distortion, ImageSize};

/// Corner displacements tried, as fractions of the width (positive: barrel, the corner
/// moves out when undistorted).
pub(crate) const COARSE_FROM: f64 = -0.04;
pub(crate) const COARSE_TO: f64 = 0.12;
const COARSE_STEP: f64 = 0.01;
/// The fine search around the best coarse candidate.
const FINE_STEP: f64 = 0.002;
/// The vote takes every so many points of each curve: pieces are judged by their
/// geometry, which a third of the points still show.
const POINT_STRIDE: usize = 3;
/// Grid of distorted points the Brown-Conrady fit runs over, per side.
const FIT_GRID: usize = 24;

/// A candidate of the search and its support.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Candidate {
    /// The corner displacement, as a fraction of the width.
    pub corner_fraction: f64,
    /// The division parameter in normalized units.
    pub lambda: f64,
    /// Σ (line length / diagonal)² over the lines it straightens.
    pub support: f64,
}

/// The support of a set of lines: long lines count for much more than the pieces they
/// would break into under a wrong camera.
pub(crate) fn support(lines: &[Segment], diagonal: f64) -> f64 {
    lines.iter().map(|l| (l.length_px / diagonal).powi(2)).sum()
}

/// The division-model candidate whose lines have the most support, with the first
/// estimate's focal length and principal point.
pub(crate) fn best_division(
    curves: &[Vec<DVec2>],
    first: &Camera<f64>,
    size: ImageSize,
    rule: &SegmentRule,
) -> Candidate {
    let k = first.intrinsics();
    let (w, h) = (f64::from(size.width()), f64::from(size.height()));
    let diagonal = w.hypot(h);
    let corner = farthest_corner_radius(first, size);
    let curves: Vec<Vec<DVec2>> = curves
        .iter()
        .map(|c| c.iter().step_by(POINT_STRIDE).copied().collect())
        .collect();
    let rule = &SegmentRule {
        min_points: rule.min_points.div_ceil(POINT_STRIDE).max(3),
        ..*rule
    };
    let normalized: Vec<DVec2> = curves
        .iter()
        .flatten()
        .map(|&p| first.to_normalized(p))
        .collect();
    let mut ideal = vec![DVec2::ZERO; normalized.len()];
    let mut try_fraction = |fraction: f64| {
        let lambda = division_lambda(fraction, corner, w / k.fx.max(k.fy));
        for (o, x) in ideal.iter_mut().zip(&normalized) {
            let scale = 1.0 + lambda * x.length_squared();
            *o = if scale > 0.0 {
                first.to_pixel(*x / scale)
            } else {
                DVec2::NAN
            };
        }
        Candidate {
            corner_fraction: fraction,
            lambda,
            support: support(&lines_of(&curves, &ideal, rule), diagonal),
        }
    };
    let steps = ((COARSE_TO - COARSE_FROM) / COARSE_STEP).round() as usize;
    let fine = (COARSE_STEP / FINE_STEP).round() as i64;
    // Each fraction once: the coarse steps pass through zero, and the fine ones through
    // the best coarse one (a fraction tried again would score the same and not win).
    let mut tried = Vec::with_capacity(steps + 2 * fine as usize + 2);
    let mut best = try_fraction(0.0);
    tried.push(0.0);
    let mut consider = |fraction: f64, best: &mut Candidate| {
        if tried.contains(&fraction) {
            return;
        }
        tried.push(fraction);
        let c = try_fraction(fraction);
        if c.support > best.support {
            *best = c;
        }
    };
    for i in 0..=steps {
        consider(COARSE_FROM + i as f64 * COARSE_STEP, &mut best);
    }
    let centre = best.corner_fraction;
    for i in -fine..=fine {
        consider(centre + i as f64 * FINE_STEP, &mut best);
    }
    best
}

/// The division parameter that moves the corner at normalized radius `corner` out by
/// `fraction` of the width when undistorted, `width_over_focal` being the width in focal
/// lengths; not a number when no division model does.
pub(crate) fn division_lambda(fraction: f64, corner: f64, width_over_focal: f64) -> f64 {
    let undistorted = corner + fraction * width_over_focal;
    if undistorted > 0.0 {
        (corner / undistorted - 1.0) / (corner * corner)
    } else {
        f64::NAN
    }
}

/// [`division_lambda`] for `fraction` with `first`'s focal length and principal point.
pub(crate) fn division_at(fraction: f64, first: &Camera<f64>, size: ImageSize) -> f64 {
    let k = first.intrinsics();
    division_lambda(
        fraction,
        farthest_corner_radius(first, size),
        f64::from(size.width()) / k.fx.max(k.fy),
    )
}

/// The Brown-Conrady camera (k1, k2, k3; the first estimate's intrinsics, no tangential
/// terms) nearest to the division model `lambda` over the image, by least squares on
/// `x_d = x_u (1 + k1 r_u² + k2 r_u⁴ + k3 r_u⁶)`; `None` when the fit fails or its valid
/// domain does not hold the image.
pub(crate) fn brown_from_division(
    lambda: f64,
    first: &Camera<f64>,
    size: ImageSize,
) -> Option<Camera<f64>> {
    let (w, h) = (f64::from(size.width() - 1), f64::from(size.height() - 1));
    let mut a = [[0.0f64; 3]; 3];
    let mut b = [0.0f64; 3];
    for i in 0..FIT_GRID {
        for j in 0..FIT_GRID {
            let p = DVec2::new(
                w * i as f64 / (FIT_GRID - 1) as f64,
                h * j as f64 / (FIT_GRID - 1) as f64,
            );
            let xd = first.to_normalized(p);
            let xu = xd / (1.0 + lambda * xd.length_squared());
            let r2 = xu.length_squared();
            let basis = [r2, r2 * r2, r2 * r2 * r2];
            for (target, along) in [(xd.x - xu.x, xu.x), (xd.y - xu.y, xu.y)] {
                for m in 0..3 {
                    b[m] += basis[m] * along * target;
                    for n in 0..3 {
                        a[m][n] += basis[m] * basis[n] * along * along;
                    }
                }
            }
        }
    }
    let k = crate::numeric::cholesky_solve(&a, &b, &[true; 3])?;
    let camera = first
        .with_distortion(Distortion {
            k1: k[0],
            k2: k[1],
            k3: k[2],
            ..Distortion::NONE
        })
        .ok()?;
    camera.image_in_domain(size).then_some(camera)
}

/// The normalized radius of the image corner farthest from the principal point.
pub(crate) fn farthest_corner_radius(camera: &Camera<f64>, size: ImageSize) -> f64 {
    size.corner_pixels()
        .iter()
        .map(|&c| camera.to_normalized(c).length())
        .fold(1e-6, f64::max)
}

/// A cutting rule for 640×480 test scenes of clean edges.
#[cfg(test)]
pub(crate) fn test_rule() -> SegmentRule {
    SegmentRule {
        tolerance_px: 0.7,
        min_points: 8,
        min_piece_px: 10.0,
        max_gap_px: 40.0,
        min_length_px: 40.0,
        max_points: 64,
        max_segments: 1000,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Criteria;

    #[test]
    fn the_brown_fit_of_a_division_model_matches_it_over_the_image() {
        let size = ImageSize::new(640, 480).unwrap();
        let first = Camera::from_hfov(80.0, size, 322.0, 241.0).unwrap();
        for lambda in [-0.1, -0.04, 0.03] {
            let brown = brown_from_division(lambda, &first, size).unwrap();
            let mut worst = 0.0f64;
            for i in 0..=16 {
                for j in 0..=12 {
                    let p = DVec2::new(639.0 * f64::from(i) / 16.0, 479.0 * f64::from(j) / 12.0);
                    let xd = first.to_normalized(p);
                    let want = first.to_pixel(xd / (1.0 + lambda * xd.length_squared()));
                    let got = brown
                        .undistort_pixel(p, &Criteria::default())
                        .unwrap()
                        .point;
                    worst = worst.max((got - want).length());
                }
            }
            assert!(worst < 0.5, "λ {lambda}: {worst} px");
        }
    }

    #[test]
    fn the_search_finds_the_distortion_of_straight_lines() {
        let size = ImageSize::new(640, 480).unwrap();
        let pinhole = Camera::from_hfov(80.0, size, 319.5, 239.5).unwrap();
        let truth = pinhole
            .with_distortion(Distortion {
                k1: -0.08,
                k2: 0.02,
                ..Distortion::NONE
            })
            .unwrap();
        // A grid of scene lines, each broken into 40 px pieces with 10 px gaps, seen
        // through the lens.
        let piece = |from: DVec2, dir: DVec2| -> Vec<DVec2> {
            (0..40)
                .map(|u| truth.distort_pixel(from + dir * f64::from(u)))
                .collect()
        };
        let mut curves = Vec::new();
        for j in 0..7 {
            for k in 0..12 {
                let from = DVec2::new(20.0 + 50.0 * f64::from(k), 40.0 + 66.0 * f64::from(j));
                curves.push(piece(from, DVec2::X));
            }
        }
        for i in 0..8 {
            for k in 0..9 {
                let from = DVec2::new(40.0 + 80.0 * f64::from(i), 20.0 + 50.0 * f64::from(k));
                curves.push(piece(from, DVec2::Y));
            }
        }
        let best = best_division(&curves, &pinhole, size, &test_rule());
        let want = crate::synth::corner_displacement(&truth, size).unwrap() / 640.0;
        assert!(
            (best.corner_fraction - want).abs() < 0.004,
            "found {best:?}, truth {want}"
        );
    }
}
