//! Joining straight pieces into the lines of the scene: a chessboard row broken at every
//! corner (where its contrast flips and the gradient vanishes), a lane marking broken by
//! its dashes, a building edge broken by a sign are each one line, so that the solve sees
//! their whole length and curvature.
//!
//! Pieces are judged in undistorted pixels (through the camera or candidate being tried):
//! a piece joins a line when both its ends lie within the tolerance of the line, the gap
//! between them is at most the widest allowed, and the line refitted through all its
//! points still holds every one of them within the tolerance. Lines are kept in cells of
//! orientation, so that a piece is compared only with the lines it could belong to.

use std::collections::HashMap;

use glam::DVec2;

use super::segments::{fit_line, Line};

/// Orientation cells of the line grid, radians.
const ANGLE_CELL: f64 = 2.0 * core::f64::consts::PI / 180.0;

/// A straight piece of an edge curve.
#[derive(Clone, Debug)]
pub(crate) struct Piece {
    /// Distorted edge points, in order.
    pub points: Vec<DVec2>,
    /// The same undistorted.
    pub ideal: Vec<DVec2>,
}

/// A line of joined pieces.
#[derive(Clone, Debug)]
pub(crate) struct JoinedLine {
    /// Distorted edge points, in order along the line.
    pub points: Vec<DVec2>,
    /// End-to-end length after undistortion, pixels.
    pub length_px: f64,
}

struct Group {
    points: Vec<DVec2>,
    ideal: Vec<DVec2>,
    line: Line,
    /// Extent along the line's direction, from its centroid.
    lo: f64,
    hi: f64,
    cell: i64,
}

impl Group {
    fn new(points: Vec<DVec2>, ideal: Vec<DVec2>, line: Line) -> Group {
        let (lo, hi) = extent(&line, &ideal);
        let cell = cell_of(&line);
        Group {
            points,
            ideal,
            line,
            lo,
            hi,
            cell,
        }
    }
}

/// Most joining passes: each pass also joins the lines of the previous one, which were
/// started from pieces far apart on one line before the pieces between them arrived.
const MAX_PASSES: usize = 4;

/// Joins `pieces` into lines (see the module docs); each piece ends up in exactly one line.
pub(crate) fn join_collinear(
    pieces: Vec<Piece>,
    tolerance_px: f64,
    max_gap_px: f64,
) -> Vec<JoinedLine> {
    let mut lines = pieces;
    for _ in 0..MAX_PASSES {
        let count = lines.len();
        lines = join_pass(lines, tolerance_px, max_gap_px);
        if lines.len() == count {
            break;
        }
    }
    lines
        .into_iter()
        .map(|line| JoinedLine {
            length_px: (line.ideal[line.ideal.len() - 1] - line.ideal[0]).length(),
            points: line.points,
        })
        .collect()
}

/// One pass of joining: pieces, longest first, join the line they fit or start one.
fn join_pass(mut pieces: Vec<Piece>, tolerance_px: f64, max_gap_px: f64) -> Vec<Piece> {
    let length = |p: &Piece| (p.ideal[p.ideal.len() - 1] - p.ideal[0]).length();
    pieces.sort_by(|a, b| length(b).total_cmp(&length(a)));
    let cells = (core::f64::consts::PI / ANGLE_CELL).round() as i64;
    let mut groups: Vec<Group> = Vec::new();
    let mut grid: HashMap<i64, Vec<usize>> = HashMap::new();
    for piece in pieces {
        let (a, b) = (piece.ideal[0], piece.ideal[piece.ideal.len() - 1]);
        let line = fit_line(&piece.ideal);
        // A line that holds both ends of the piece within the tolerance differs from the
        // piece's own orientation by at most about atan(2 tolerance / length).
        let spread = (2.0 * tolerance_px / (b - a).length().max(1e-9)).atan();
        let reach = ((spread / ANGLE_CELL).ceil() as i64 + 1).min(cells / 2);
        let home = cell_of(&line);
        let mut best: Option<(f64, usize)> = None;
        for d in -reach..=reach {
            // Orientations wrap at π.
            let Some(members) = grid.get(&(home + d).rem_euclid(cells)) else {
                continue;
            };
            for &g in members {
                let group = &groups[g];
                let off = group
                    .line
                    .distance(a)
                    .abs()
                    .max(group.line.distance(b).abs());
                if off > tolerance_px {
                    continue;
                }
                let t = group.line.normal.perp();
                let (sa, sb) = (
                    t.dot(a - group.line.centroid),
                    t.dot(b - group.line.centroid),
                );
                let gap = (sa.min(sb) - group.hi).max(group.lo - sa.max(sb));
                // A piece inside the line's extent fills one of its gaps.
                if gap > max_gap_px {
                    continue;
                }
                if best.is_none_or(|(d, _)| off < d) {
                    best = Some((off, g));
                }
            }
        }
        if let Some((_, g)) = best {
            let group = &groups[g];
            let mut ideal = group.ideal.clone();
            ideal.extend_from_slice(&piece.ideal);
            let merged = fit_line(&ideal);
            if ideal
                .iter()
                .all(|&p| merged.distance(p).abs() <= tolerance_px)
            {
                let old = group.cell;
                let mut points = group.points.clone();
                points.extend_from_slice(&piece.points);
                groups[g] = Group::new(points, ideal, merged);
                if groups[g].cell != old {
                    if let Some(members) = grid.get_mut(&old) {
                        members.retain(|&m| m != g);
                    }
                    grid.entry(groups[g].cell).or_default().push(g);
                }
                continue;
            }
        }
        let group = Group::new(piece.points, piece.ideal, line);
        grid.entry(group.cell).or_default().push(groups.len());
        groups.push(group);
    }
    groups
        .into_iter()
        .map(|g| {
            // Points in order along the line, so that thinning keeps them evenly spread and
            // the ends are the first and last.
            let t = g.line.normal.perp();
            let mut order: Vec<(f64, DVec2, DVec2)> = g
                .ideal
                .iter()
                .zip(&g.points)
                .map(|(&p, &q)| (t.dot(p - g.line.centroid), q, p))
                .collect();
            order.sort_by(|a, b| a.0.total_cmp(&b.0));
            Piece {
                points: order.iter().map(|o| o.1).collect(),
                ideal: order.iter().map(|o| o.2).collect(),
            }
        })
        .collect()
}

/// The extent of `points` along `line`, from its centroid.
fn extent(line: &Line, points: &[DVec2]) -> (f64, f64) {
    let t = line.normal.perp();
    points
        .iter()
        .map(|&p| t.dot(p - line.centroid))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), s| {
            (lo.min(s), hi.max(s))
        })
}

/// The orientation cell of a line: its normal's angle modulo π.
fn cell_of(line: &Line) -> i64 {
    let angle = line
        .normal
        .y
        .atan2(line.normal.x)
        .rem_euclid(core::f64::consts::PI);
    ((angle / ANGLE_CELL).floor() as i64)
        .rem_euclid((core::f64::consts::PI / ANGLE_CELL).round() as i64)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn piece(a: DVec2, b: DVec2, n: usize) -> Piece {
        let ideal: Vec<DVec2> = (0..n)
            .map(|i| a + (b - a) * (i as f64 / (n - 1) as f64))
            .collect();
        Piece {
            points: ideal.clone(),
            ideal,
        }
    }

    #[test]
    fn pieces_of_one_line_join_across_gaps_and_parallel_lines_do_not() {
        // A board row broken at every corner: ten pieces 20 px long, 4 px gaps, at 30°.
        let dir = DVec2::new(30f64.to_radians().cos(), 30f64.to_radians().sin());
        let normal = dir.perp();
        let mut pieces = Vec::new();
        for row in 0..3 {
            let origin = DVec2::new(100.0, 50.0) + normal * (25.0 * f64::from(row));
            for k in 0..10 {
                let s = 24.0 * f64::from(k);
                pieces.push(piece(origin + dir * s, origin + dir * (s + 20.0), 12));
            }
        }
        // One far off the rows, and one on the first row's line beyond the widest gap.
        pieces.push(piece(
            DVec2::new(400.0, 400.0),
            DVec2::new(430.0, 380.0),
            12,
        ));
        let origin = DVec2::new(100.0, 50.0);
        pieces.push(piece(origin + dir * 600.0, origin + dir * 620.0, 12));
        let lines = join_collinear(pieces, 1.0, 60.0);
        let mut lengths: Vec<f64> = lines.iter().map(|l| l.length_px).collect();
        lengths.sort_by(|a, b| b.total_cmp(a));
        assert_eq!(lines.len(), 5, "{lengths:?}");
        for length in &lengths[..3] {
            assert!((length - 236.0).abs() < 1e-6, "{lengths:?}");
        }
        assert_eq!(lines.iter().map(|l| l.points.len()).sum::<usize>(), 32 * 12);
    }

    #[test]
    fn a_bend_is_not_joined() {
        // Two pieces meeting at 3°: their joint line would leave the tolerance.
        let a = piece(DVec2::new(0.0, 0.0), DVec2::new(100.0, 0.0), 20);
        let turn = DVec2::new(3f64.to_radians().cos(), 3f64.to_radians().sin());
        let b = piece(
            DVec2::new(104.0, 0.0),
            DVec2::new(104.0, 0.0) + turn * 100.0,
            20,
        );
        assert_eq!(join_collinear(vec![a, b], 1.0, 60.0).len(), 2);
    }
}
