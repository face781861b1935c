//! Straight pieces of curves: each chain is undistorted (with the current camera or a
//! candidate of the evidence search) and split (at the point farthest from its chord, as
//! Douglas-Peucker splits) until every piece fits a line within a tolerance; pieces that lie
//! on one line are then joined across gaps ([`super::lines`]), and long enough lines are
//! the line evidence.

use core::cmp::Ordering;

use glam::DVec2;

use super::lines::{join_collinear, Piece};
use crate::Camera;

/// A straight line of the scene as the edges show it: its distorted edge points, pixels.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Segment {
    pub points: Vec<DVec2>,
    /// End-to-end length after undistortion, pixels.
    pub length_px: f64,
}

/// Pieces join a line when the line holds them within this multiple of the cutting
/// tolerance: long edges of real scenes wander by more over their length than their pieces
/// do over theirs (a chessboard row, a kerb, a plank), and joined they carry the curvature.
/// 1.5 was chosen on the tuning seeds 1 and 2 of `refine_starts` (1 and 2 tried;
/// `models/README.md`).
const JOIN_TOLERANCE_FACTOR: f64 = 1.5;

/// How curves are cut into straight pieces and the pieces joined into lines.
#[derive(Clone, Copy, Debug)]
pub(crate) struct SegmentRule {
    /// Largest distance of an undistorted point from the piece's fitted line, pixels (from
    /// the joined line's, [`JOIN_TOLERANCE_FACTOR`] times it).
    pub tolerance_px: f64,
    /// Fewest edge points in a piece.
    pub min_points: usize,
    /// Shortest piece that may join a line, end to end after undistortion, pixels.
    pub min_piece_px: f64,
    /// Widest gap a line may bridge between two of its pieces, pixels.
    pub max_gap_px: f64,
    /// Shortest line, end to end after undistortion, pixels.
    pub min_length_px: f64,
    /// Most points kept per line (every so many of its points).
    pub max_points: usize,
    /// Most lines kept (the longest).
    pub max_segments: usize,
}

/// The straight lines of `curves` (distorted edge points in order) seen through `camera`.
pub(crate) fn straight_segments(
    curves: &[Vec<DVec2>],
    camera: &Camera<f64>,
    rule: &SegmentRule,
) -> Vec<Segment> {
    let criteria = super::SOLVE_CRITERIA;
    let distorted: Vec<DVec2> = curves.iter().flatten().copied().collect();
    let mut ideal = vec![DVec2::ZERO; distorted.len()];
    // Points that cannot be undistorted come back as NaN (and cut their curves below).
    let _ = camera.undistort_pixels(&distorted, &mut ideal, &criteria);
    lines_of(curves, &ideal, rule)
}

/// The straight lines of `curves` whose points, flattened in order, undistort to `ideal`
/// (NaN where a point cannot be undistorted).
pub(crate) fn lines_of(curves: &[Vec<DVec2>], ideal: &[DVec2], rule: &SegmentRule) -> Vec<Segment> {
    let mut pieces = Vec::new();
    let mut stack = Vec::new();
    let mut start = 0;
    for curve in curves {
        let end = (start + curve.len()).min(ideal.len());
        let own = &ideal[start.min(end)..end];
        // Runs of points that could be undistorted, each split on its own.
        let mut i = 0;
        while i < own.len() {
            let run = own[i..].iter().take_while(|p| p.is_finite()).count();
            split_run(
                (&curve[i..i + run], &own[i..i + run]),
                rule,
                &mut stack,
                &mut pieces,
            );
            i += run + 1;
        }
        start += curve.len();
    }
    let join_tolerance = JOIN_TOLERANCE_FACTOR * rule.tolerance_px;
    let mut segments: Vec<Segment> = join_collinear(pieces, join_tolerance, rule.max_gap_px)
        .into_iter()
        .filter(|line| line.length_px >= rule.min_length_px)
        .map(|line| {
            let step = line.points.len().div_ceil(rule.max_points).max(1);
            Segment {
                points: line.points.iter().step_by(step).copied().collect(),
                length_px: line.length_px,
            }
        })
        .collect();
    // The longest lines carry the most curvature.
    segments.sort_by(|a, b| b.length_px.total_cmp(&a.length_px));
    segments.truncate(rule.max_segments);
    segments
}

/// Splits one run of distorted points and the same undistorted into straight pieces, on
/// `stack` (empty between calls; kept to spare an allocation per run).
fn split_run(
    (points, ideal): (&[DVec2], &[DVec2]),
    rule: &SegmentRule,
    stack: &mut Vec<(usize, usize)>,
    out: &mut Vec<Piece>,
) {
    stack.push((0, ideal.len()));
    while let Some((lo, hi)) = stack.pop() {
        if hi - lo < rule.min_points {
            continue;
        }
        let part = &ideal[lo..hi];
        let (first, last) = (part[0], part[part.len() - 1]);
        if (last - first).length() < rule.min_piece_px {
            continue;
        }
        let moments = Moments::of(part);
        let line = moments.line();
        // No point farther than the tolerance (a distance that is not a number is none).
        let beyond = |p: DVec2| {
            line.distance(p).abs().partial_cmp(&rule.tolerance_px) == Some(Ordering::Greater)
        };
        if !part.iter().any(|&p| beyond(p)) {
            out.push(Piece {
                points: points[lo..hi].to_vec(),
                ideal: part.to_vec(),
                fit: Some((moments, line)),
            });
            continue;
        }
        let cut = lo + farthest_from_chord(part).clamp(1, part.len() - 2);
        stack.push((lo, cut + 1));
        stack.push((cut, hi));
    }
}

/// Index of the point farthest from the line through the first and last points.
fn farthest_from_chord(points: &[DVec2]) -> usize {
    let (a, b) = (points[0], points[points.len() - 1]);
    let chord = b - a;
    let length = chord.length();
    if length == 0.0 {
        return points.len() / 2;
    }
    let normal = DVec2::new(-chord.y, chord.x) / length;
    points
        .iter()
        .enumerate()
        .map(|(i, &p)| (i, (p - a).dot(normal).abs()))
        .fold((points.len() / 2, -1.0), |best, (i, d)| {
            if d > best.1 {
                (i, d)
            } else {
                best
            }
        })
        .0
}

/// A line `normal · p = normal · centroid` fitted by total least squares.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Line {
    pub centroid: DVec2,
    /// Unit normal.
    pub normal: DVec2,
}

impl Line {
    /// Signed distance of `p` from the line.
    pub fn distance(&self, p: DVec2) -> f64 {
        (p - self.centroid).dot(self.normal)
    }
}

/// The sagitta of `points` (pixels): how far the middle of the best parabola through them
/// stands off the chord between its ends, signed along the fitted line's normal. Points on
/// a straight line give about zero, whatever their spacing; fewer than three give zero.
pub(crate) fn sagitta(points: &[DVec2]) -> f64 {
    if points.len() < 3 {
        return 0.0;
    }
    let line = fit_line(points);
    let along: Vec<f64> = points
        .iter()
        .map(|&p| line.normal.perp().dot(p - line.centroid))
        .collect();
    let n = points.len() as f64;
    // The residuals regressed on s², made orthogonal to the constant and to s (the fitted
    // line has already taken out both).
    let mean_square = along.iter().map(|s| s * s).sum::<f64>() / n;
    let s_mean = along.iter().sum::<f64>() / n;
    let ss: f64 = along.iter().map(|s| (s - s_mean).powi(2)).sum();
    let qs: f64 = along
        .iter()
        .map(|s| (s * s - mean_square) * (s - s_mean))
        .sum();
    let slope = if ss > 0.0 { qs / ss } else { 0.0 };
    let (mut qq, mut qr) = (0.0, 0.0);
    for (&s, &p) in along.iter().zip(points) {
        let q = s * s - mean_square - slope * (s - s_mean);
        qq += q * q;
        qr += q * line.distance(p);
    }
    if qq <= 0.0 {
        return 0.0;
    }
    let (lo, hi) = along
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &s| {
            (lo.min(s), hi.max(s))
        });
    let half = 0.5 * (hi - lo);
    qr / qq * half * half
}

/// The total-least-squares line through `points` (the normal is the scatter matrix's
/// eigenvector of the smaller eigenvalue).
pub(crate) fn fit_line(points: &[DVec2]) -> Line {
    Moments::of(points).line()
}

/// The sums a total-least-squares line is fitted from, so that two sets of points can be
/// joined without refitting either.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Moments {
    n: f64,
    /// The mean p̄, and the scatter Σ (p - p̄)(p - p̄)ᵀ about it: sums about the mean join
    /// stably (Chan's update) for points far from the origin.
    mean: DVec2,
    sxx: f64,
    sxy: f64,
    syy: f64,
}

impl Moments {
    /// The moments of `points`.
    pub(crate) fn of(points: &[DVec2]) -> Moments {
        let n = points.len().max(1) as f64;
        let mean = points.iter().copied().sum::<DVec2>() / n;
        let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
        for &p in points {
            let d = p - mean;
            sxx += d.x * d.x;
            sxy += d.x * d.y;
            syy += d.y * d.y;
        }
        Moments {
            n: points.len() as f64,
            mean,
            sxx,
            sxy,
            syy,
        }
    }

    /// The moments of both sets together (Chan's parallel update).
    pub(crate) fn join(&self, other: &Moments) -> Moments {
        let n = self.n + other.n;
        if n == 0.0 {
            return Moments::default();
        }
        let d = other.mean - self.mean;
        let w = self.n * other.n / n;
        Moments {
            n,
            mean: self.mean + d * (other.n / n),
            sxx: self.sxx + other.sxx + w * d.x * d.x,
            sxy: self.sxy + other.sxy + w * d.x * d.y,
            syy: self.syy + other.syy + w * d.y * d.y,
        }
    }

    /// The root-mean-square distance of the points from the fitted line: the square root
    /// of the scatter's smaller eigenvalue over the count.
    pub(crate) fn rms_residual(&self) -> f64 {
        if self.n == 0.0 {
            return 0.0;
        }
        let half_trace = 0.5 * (self.sxx + self.syy);
        let det = self.sxx * self.syy - self.sxy * self.sxy;
        let smaller = half_trace - (half_trace * half_trace - det).max(0.0).sqrt();
        (smaller.max(0.0) / self.n).sqrt()
    }

    /// The fitted line.
    pub(crate) fn line(&self) -> Line {
        // Direction of the larger eigenvalue: angle θ with tan 2θ = 2 sxy / (sxx - syy).
        let angle = 0.5 * (2.0 * self.sxy).atan2(self.sxx - self.syy);
        Line {
            centroid: self.mean,
            normal: DVec2::new(-angle.sin(), angle.cos()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Distortion, ImageSize};

    #[test]
    fn the_sagitta_of_an_arc_is_its_height_over_the_chord() {
        // An arc of radius 500 px over a 200 px chord stands 500 - √(500² - 100²) off it.
        let (radius, half) = (500.0f64, 100.0f64);
        let arc: Vec<DVec2> = (0..=40)
            .map(|i| {
                let x = -half + 2.0 * half * f64::from(i) / 40.0;
                DVec2::new(x + 7.0, (radius * radius - x * x).sqrt() - radius + 3.0)
            })
            .collect();
        let expected = radius - (radius * radius - half * half).sqrt();
        let measured = sagitta(&arc).abs();
        assert!(
            (measured - expected).abs() < 0.02 * expected,
            "{measured} vs {expected}"
        );
        // Turned and on a straight line, it is zero.
        let straight: Vec<DVec2> = (0..30)
            .map(|i| DVec2::new(2.0 + 0.6 * f64::from(i), 5.0 + 0.8 * f64::from(i)))
            .collect();
        assert!(sagitta(&straight).abs() < 1e-9);
        assert_eq!(sagitta(&straight[..2]), 0.0);
    }

    #[test]
    fn the_fitted_line_holds_its_points() {
        let points: Vec<DVec2> = (0..20)
            .map(|i| DVec2::new(3.0 + 0.6 * f64::from(i), 1.0 - 0.8 * f64::from(i)))
            .collect();
        let line = fit_line(&points);
        assert!(points.iter().all(|&p| line.distance(p).abs() < 1e-12));
    }

    #[test]
    fn a_distorted_line_is_one_piece_through_its_own_camera_and_several_through_a_pinhole() {
        let size = ImageSize::new(640, 480).unwrap();
        let pinhole = Camera::from_hfov(90.0, size, 319.5, 239.5).unwrap();
        let camera = pinhole
            .with_distortion(Distortion {
                k1: -0.3,
                ..Distortion::NONE
            })
            .unwrap();
        // A scene line near the top, seen through the lens.
        let curve: Vec<DVec2> = (0..=600)
            .map(|i| camera.distort_pixel(DVec2::new(20.0 + f64::from(i), 60.0)))
            .collect();
        let rule = SegmentRule {
            tolerance_px: 0.5,
            min_points: 10,
            min_piece_px: 20.0,
            max_gap_px: 0.0,
            min_length_px: 20.0,
            max_points: 64,
            max_segments: 100,
        };
        let own = straight_segments(std::slice::from_ref(&curve), &camera, &rule);
        assert_eq!(own.len(), 1);
        assert!(own[0].points.len() <= 64);
        let through_pinhole = straight_segments(&[curve], &pinhole, &rule);
        assert!(
            through_pinhole.len() > 2,
            "{} pieces",
            through_pinhole.len()
        );
    }
}
