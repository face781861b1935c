//! The focal length from vanishing points: lines of one direction in the scene meet, once
//! undistorted, at one vanishing point, and two orthogonal directions with vanishing points
//! `v₁`, `v₂` give `f² = −(v₁ − c)·(v₂ − c)` about the principal point `c` (square pixels).
//! A planar grid (a chessboard) has two such families, a Manhattan scene (streets,
//! rooms) three.
//!
//! Families are found one after the other: every pair of the longest lines proposes a
//! vanishing point, the one whose lines (those pointing at it within their own angular
//! precision) are longest in total wins, is refitted by least squares on them, and its
//! lines are taken out. A focal length is believed only when the image says it twice:
//! with three families, two of their three pairs agree; with two, the two halves of each
//! family (every other line) give the same answer. Where they disagree, or a vanishing
//! point lies so far out that it says nothing about the focal length (a face-on board),
//! there is no estimate.

use glam::{DVec2, DVec3};

use super::segments::{fit_line, Line};

/// Longest lines that propose vanishing points (all pairs of them are tried).
const PROPOSERS: usize = 24;
/// Fewest lines in a family.
const MIN_FAMILY: usize = 4;
/// Most families looked for.
const MAX_FAMILIES: usize = 3;
/// Assumed precision of a line's end points, pixels: a line of length `L` points at its
/// vanishing point within about `2 · this / L` radians.
const END_PRECISION_PX: f64 = 0.75;
/// Angular precision below which no line is trusted, radians.
const MIN_ANGLE: f64 = 1e-3;
/// A vanishing point farther from the principal point than this many image diagonals is
/// too far to say anything about the focal length.
const MAX_VANISHING_DIAGONALS: f64 = 12.0;
/// Two estimates of the focal length agree when within this fraction of each other.
const AGREEMENT: f64 = 0.06;
/// Plausible horizontal fields of view, degrees.
const HFOV_RANGE_DEG: (f64, f64) = (15.0, 160.0);

/// A straight line of the image, undistorted: its fitted line and its length.
#[derive(Clone, Copy, Debug)]
pub(crate) struct ImageLine {
    line: Line,
    length: f64,
}

impl ImageLine {
    /// The line through undistorted points (`None` for fewer than two or a line of zero
    /// length).
    pub fn through(points: &[DVec2]) -> Option<ImageLine> {
        let (&first, &last) = (points.first()?, points.last()?);
        let line = fit_line(points);
        let t = line.normal.perp();
        let (lo, hi) = points
            .iter()
            .map(|&p| t.dot(p - line.centroid))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), s| {
                (lo.min(s), hi.max(s))
            });
        let length = (hi - lo).max((last - first).length());
        (length > 0.0 && line.normal.is_finite()).then_some(ImageLine { line, length })
    }

    /// The homogeneous line in `frame` coordinates.
    fn homogeneous(&self, frame: &Frame) -> DVec3 {
        let c = frame.to(self.line.centroid);
        DVec3::new(
            self.line.normal.x,
            self.line.normal.y,
            -self.line.normal.dot(c),
        )
    }

    /// Whether the line points at `v` (homogeneous, in `frame` coordinates) within its
    /// precision.
    fn points_at(&self, v: DVec3, frame: &Frame) -> bool {
        let c = frame.to(self.line.centroid);
        let toward = DVec2::new(v.x, v.y) - v.z * c;
        let norm = toward.length();
        if norm == 0.0 || !norm.is_finite() {
            return false;
        }
        let sine = self.line.normal.dot(toward).abs() / norm;
        let precision = (2.0 * END_PRECISION_PX / self.length).max(MIN_ANGLE);
        sine <= precision
    }
}

/// Coordinates centred on the principal point and scaled by the image diagonal, in which
/// vanishing points are fitted (for conditioning).
struct Frame {
    centre: DVec2,
    scale: f64,
}

impl Frame {
    fn to(&self, p: DVec2) -> DVec2 {
        (p - self.centre) / self.scale
    }
}

/// The focal length in pixels that the lines' vanishing points give about the principal
/// point `principal`, for an image `width` × `height`; `None` when the lines do not say it
/// twice (see the module docs).
pub(crate) fn focal_from_lines(
    lines: &[ImageLine],
    principal: DVec2,
    principal_sd_px: f64,
    width: f64,
    height: f64,
) -> Option<f64> {
    let frame = Frame {
        centre: principal,
        scale: width.hypot(height),
    };
    let mut rest: Vec<ImageLine> = lines.to_vec();
    rest.sort_by(|a, b| b.length.total_cmp(&a.length));
    let mut families: Vec<(DVec3, Vec<ImageLine>)> = Vec::new();
    while families.len() < MAX_FAMILIES {
        let Some((v, members)) = strongest_family(&rest, &frame) else {
            break;
        };
        rest.retain(|l| !l.points_at(v, &frame));
        families.push((v, members));
    }
    // The focal length of a pair, believed only when it barely moves as the principal
    // point moves by its uncertainty (the vanishing points do not depend on it, f does).
    let sd = principal_sd_px / frame.scale;
    let focal_of = |a: DVec3, b: DVec3| {
        let f = focal_of_pair(a, b, DVec2::ZERO)?;
        let shifts = [DVec2::X, -DVec2::X, DVec2::Y, -DVec2::Y];
        shifts
            .iter()
            .all(|&d| focal_of_pair(a, b, sd * d).is_some_and(|g| (g - f).abs() <= AGREEMENT * f))
            .then_some(f * frame.scale)
    };
    let plausible = |f: f64| {
        let hfov = 2.0 * (0.5 * width / f).atan().to_degrees();
        (HFOV_RANGE_DEG.0..=HFOV_RANGE_DEG.1).contains(&hfov)
    };
    let agree = |a: f64, b: f64| (a - b).abs() <= AGREEMENT * a.max(b);
    match families.as_slice() {
        [] | [_] => None,
        [(a, fa), (b, fb)] => {
            let whole = focal_of(*a, *b).filter(|&f| plausible(f))?;
            let half = |family: &[ImageLine], parity: usize| {
                let half: Vec<ImageLine> = family.iter().skip(parity).step_by(2).copied().collect();
                fit_vanishing(&half, &frame)
            };
            let even = focal_of(half(fa, 0)?, half(fb, 0)?)?;
            let odd = focal_of(half(fa, 1)?, half(fb, 1)?)?;
            (agree(even, whole) && agree(odd, whole)).then_some(whole)
        }
        [(a, _), (b, _), (c, _), ..] => {
            let pairs: Vec<f64> = [(a, b), (a, c), (b, c)]
                .iter()
                .filter_map(|(x, y)| focal_of(**x, **y))
                .filter(|&f| plausible(f))
                .collect();
            // The largest set of pairs that agree with one of them, if it has two or more.
            let mut best: Option<Vec<f64>> = None;
            for &f in &pairs {
                let agreeing: Vec<f64> = pairs.iter().copied().filter(|&g| agree(f, g)).collect();
                if agreeing.len() >= 2 && best.as_ref().is_none_or(|b| agreeing.len() > b.len()) {
                    best = Some(agreeing);
                }
            }
            best.map(|b| b.iter().sum::<f64>() / b.len() as f64)
        }
    }
}

/// `f` (in frame units) from two vanishing points of orthogonal directions about the
/// principal point moved by `shift`, when both are near enough and on opposite sides as
/// orthogonal directions' are.
fn focal_of_pair(a: DVec3, b: DVec3, shift: DVec2) -> Option<f64> {
    let finite = |v: DVec3| {
        let p = DVec2::new(v.x, v.y) / v.z - shift;
        (v.z != 0.0 && p.length() <= MAX_VANISHING_DIAGONALS).then_some(p)
    };
    let f2 = -finite(a)?.dot(finite(b)?);
    (f2 > 0.0).then(|| f2.sqrt())
}

/// The vanishing point proposed by two of the longest lines whose lines are longest in
/// total, refitted on them, with its lines.
fn strongest_family(lines: &[ImageLine], frame: &Frame) -> Option<(DVec3, Vec<ImageLine>)> {
    let proposers = &lines[..lines.len().min(PROPOSERS)];
    let homogeneous: Vec<DVec3> = proposers.iter().map(|l| l.homogeneous(frame)).collect();
    let mut best: Option<(f64, DVec3)> = None;
    for i in 0..homogeneous.len() {
        for j in i + 1..homogeneous.len() {
            let v = homogeneous[i].cross(homogeneous[j]);
            if v.length_squared() == 0.0 || !v.is_finite() {
                continue;
            }
            let v = v.normalize();
            let support: f64 = lines
                .iter()
                .filter(|l| l.points_at(v, frame))
                .map(|l| l.length)
                .sum();
            if best.is_none_or(|(s, _)| support > s) {
                best = Some((support, v));
            }
        }
    }
    let (_, mut v) = best?;
    // Refit on the lines that point at it, twice (the refitted point may gather more).
    for _ in 0..2 {
        let members: Vec<ImageLine> = lines
            .iter()
            .copied()
            .filter(|l| l.points_at(v, frame))
            .collect();
        v = fit_vanishing(&members, frame)?;
    }
    let members: Vec<ImageLine> = lines
        .iter()
        .copied()
        .filter(|l| l.points_at(v, frame))
        .collect();
    (members.len() >= MIN_FAMILY).then_some((v, members))
}

/// The point nearest, in the least-squares sense, to all `lines` (homogeneous, unit
/// length): the eigenvector of the smallest eigenvalue of `Σ w l lᵀ`, each line weighted
/// by its length. `None` for fewer than two lines.
fn fit_vanishing(lines: &[ImageLine], frame: &Frame) -> Option<DVec3> {
    if lines.len() < 2 {
        return None;
    }
    let mut m = [[0.0f64; 3]; 3];
    for line in lines {
        let l = line.homogeneous(frame).to_array();
        for r in 0..3 {
            for c in 0..3 {
                m[r][c] += line.length * l[r] * l[c];
            }
        }
    }
    let v = smallest_eigenvector(m);
    v.is_finite().then_some(v)
}

/// The unit eigenvector of the smallest eigenvalue of a symmetric 3×3 matrix, by Jacobi
/// rotations.
fn smallest_eigenvector(mut a: [[f64; 3]; 3]) -> DVec3 {
    let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    for _ in 0..32 {
        let off = a[0][1].abs() + a[0][2].abs() + a[1][2].abs();
        let scale = a[0][0].abs() + a[1][1].abs() + a[2][2].abs();
        if off <= 1e-15 * scale.max(f64::MIN_POSITIVE) {
            break;
        }
        for (p, q) in [(0, 1), (0, 2), (1, 2)] {
            if a[p][q] == 0.0 {
                continue;
            }
            // The rotation that zeroes a[p][q]: t = tan of its angle, the smaller root of
            // t² + 2θt − 1 = 0.
            let theta = 0.5 * (a[q][q] - a[p][p]) / a[p][q];
            let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
            let c = 1.0 / (t * t + 1.0).sqrt();
            let s = t * c;
            let rotate = |x: f64, y: f64| (c * x - s * y, s * x + c * y);
            for row in a.iter_mut().chain(v.iter_mut()) {
                (row[p], row[q]) = rotate(row[p], row[q]);
            }
            let (row_p, row_q) = (a[p], a[q]);
            for (k, (&x, &y)) in row_p.iter().zip(&row_q).enumerate() {
                (a[p][k], a[q][k]) = rotate(x, y);
            }
        }
    }
    let smallest = (0..3)
        .min_by(|&i, &j| a[i][i].total_cmp(&a[j][j]))
        .unwrap_or(0);
    DVec3::new(v[0][smallest], v[1][smallest], v[2][smallest]).normalize()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The image lines of a square grid on a plane through (0, 0, 3) tilted by `tilt`,
    /// seen by a pinhole camera of focal `f` at the principal point `c`.
    fn grid_lines(f: f64, c: DVec2, tilt: (f64, f64)) -> Vec<ImageLine> {
        let project = |p: DVec3| c + f * DVec2::new(p.x, p.y) / p.z;
        let normal = DVec3::new(-tilt.0, -tilt.1, 1.0).normalize();
        let u = DVec3::new(1.0, 0.0, tilt.0).normalize();
        let w = normal.cross(u);
        let plane = |x: f64, y: f64| DVec3::new(0.0, 0.0, 3.0) + x * u + y * w;
        let mut lines = Vec::new();
        for k in -4..=4 {
            let s = 0.25 * f64::from(k);
            let row: Vec<DVec2> = (0..=20)
                .map(|i| project(plane(-1.0 + 0.1 * f64::from(i), s)))
                .collect();
            let column: Vec<DVec2> = (0..=20)
                .map(|i| project(plane(s, -1.0 + 0.1 * f64::from(i))))
                .collect();
            lines.extend(ImageLine::through(&row));
            lines.extend(ImageLine::through(&column));
        }
        lines
    }

    #[test]
    fn a_tilted_grid_gives_the_focal_length() {
        let c = DVec2::new(320.0, 240.0);
        for (f, tilt) in [
            (500.0, (0.4, 0.3)),
            (800.0, (-0.5, 0.2)),
            (350.0, (0.3, -0.45)),
        ] {
            let got = focal_from_lines(&grid_lines(f, c, tilt), c, 1.0, 640.0, 480.0)
                .unwrap_or_else(|| panic!("no focal length for f {f}"));
            assert!((got - f).abs() < 1e-6 * f, "f {f}: got {got}");
        }
    }

    #[test]
    fn a_face_on_grid_says_nothing() {
        let c = DVec2::new(320.0, 240.0);
        assert_eq!(
            focal_from_lines(&grid_lines(500.0, c, (0.0, 0.0)), c, 1.0, 640.0, 480.0),
            None
        );
    }

    #[test]
    fn the_smallest_eigenvector_is_found() {
        let a = [[4.0, 1.0, 0.5], [1.0, 3.0, 0.2], [0.5, 0.2, 0.1]];
        let v = smallest_eigenvector(a);
        let av = DVec3::new(
            a[0][0] * v.x + a[0][1] * v.y + a[0][2] * v.z,
            a[1][0] * v.x + a[1][1] * v.y + a[1][2] * v.z,
            a[2][0] * v.x + a[2][1] * v.y + a[2][2] * v.z,
        );
        let lambda = av.dot(v);
        assert!(
            (av - lambda * v).length() < 1e-12 && lambda < 0.1,
            "{v} {lambda}"
        );
    }
}
