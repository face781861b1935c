//! Joining straight pieces into the lines of the scene: a chessboard row broken at every
//! corner (where its contrast flips and the gradient vanishes), a lane marking broken by
//! its dashes, a building edge broken by a sign are each one line, so that the solve sees
//! their whole length and curvature.
//!
//! Pieces are judged in undistorted pixels (through the camera or candidate being tried):
//! a piece joins a line when both its ends lie within the tolerance of the line, the gap
//! between them is at most the widest allowed, and the line refitted through all its
//! points still holds every one of them within the tolerance. Lines are kept in cells of
//! orientation and offset, as in a Hough transform, so that a piece is compared only with
//! the lines it could belong to.

use glam::DVec2;

use super::segments::{Line, Moments};

/// An empty link of [`Grid`]'s lists.
const NONE: u32 = u32::MAX;

/// Orientation cells of the line grid, radians.
const ANGLE_CELL: f64 = 2.0 * core::f64::consts::PI / 180.0;

/// A straight piece of an edge curve.
#[derive(Clone, Debug)]
pub(crate) struct Piece {
    /// Distorted edge points; the first and last are the two ends.
    pub points: Vec<DVec2>,
    /// The same undistorted.
    pub ideal: Vec<DVec2>,
    /// `Moments::of(&ideal)` and its line, where already worked out (by the split that
    /// made the piece, or a joining pass that left it as it was).
    pub fit: Option<(Moments, Line)>,
}

impl Piece {
    /// `Moments::of(&self.ideal)` and its line.
    fn fit(&self) -> (Moments, Line) {
        self.fit.unwrap_or_else(|| {
            let moments = Moments::of(&self.ideal);
            (moments, moments.line())
        })
    }

    /// The two ends, undistorted.
    fn ends(&self) -> (DVec2, DVec2) {
        (self.ideal[0], self.ideal[self.ideal.len() - 1])
    }

    /// End-to-end length, undistorted.
    fn length(&self) -> f64 {
        let (a, b) = self.ends();
        (b - a).length()
    }
}

/// A line of joined pieces.
#[derive(Clone, Debug)]
pub(crate) struct JoinedLine {
    /// Distorted edge points, piece after piece as they joined.
    pub points: Vec<DVec2>,
    /// End-to-end length after undistortion, pixels.
    pub length_px: f64,
}

struct Group {
    points: Vec<DVec2>,
    ideal: Vec<DVec2>,
    moments: Moments,
    line: Line,
    /// Extent along the line's direction, from its centroid.
    lo: f64,
    hi: f64,
    cell: (i64, i64),
    /// Whether a piece joined it (its points are no longer the first piece's alone).
    joined: bool,
}

impl Group {
    fn new(piece: Piece, (moments, line): (Moments, Line), grid: &Grid) -> Group {
        let Piece { points, ideal, .. } = piece;
        let (lo, hi) = extent(&line, &ideal);
        let cell = grid.key(&line);
        Group {
            points,
            ideal,
            moments,
            line,
            lo,
            hi,
            cell,
            joined: false,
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
            length_px: line.length(),
            points: line.points,
        })
        .collect()
}

/// One pass of joining: pieces, longest first, join the line they fit or start one.
fn join_pass(mut pieces: Vec<Piece>, tolerance_px: f64, max_gap_px: f64) -> Vec<Piece> {
    pieces.sort_by(|a, b| b.length().total_cmp(&a.length()));
    let mut groups: Vec<Group> = Vec::new();
    let mut grid = Grid::new(&pieces, tolerance_px);
    let mut candidates = Vec::new();
    for piece in pieces {
        let (a, b) = piece.ends();
        let (moments, line) = piece.fit();
        // A line that holds both ends of the piece within the tolerance differs from the
        // piece's own orientation by at most about atan(2 tolerance / length).
        let spread = (2.0 * tolerance_px / (b - a).length().max(1e-9)).atan();
        let reach = ((spread / ANGLE_CELL).ceil() as i64 + 1).min(grid.angle_cells / 2);
        let home = grid.key(&line).0;
        let mut best: Option<(f64, usize)> = None;
        grid.candidates(a, b, home, reach, &mut candidates);
        for &g in &candidates {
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
        if let Some((_, g)) = best {
            let group = &mut groups[g];
            let joined = group.moments.join(&moments);
            let merged = joined.line();
            if group
                .ideal
                .iter()
                .chain(&piece.ideal)
                .all(|&p| merged.distance(p).abs() <= tolerance_px)
            {
                let old = group.cell;
                group.points.extend_from_slice(&piece.points);
                group.ideal.extend_from_slice(&piece.ideal);
                group.moments = joined;
                group.line = merged;
                group.joined = true;
                (group.lo, group.hi) = extent(&merged, &group.ideal);
                group.cell = grid.key(&merged);
                if group.cell != old {
                    grid.remove(old, g);
                    grid.insert(group.cell, g);
                }
                continue;
            }
        }
        let group = Group::new(piece, (moments, line), &grid);
        grid.insert(group.cell, groups.len());
        groups.push(group);
    }
    groups
        .into_iter()
        .map(|mut g| {
            // The points stay in the order their pieces joined; the line's two extreme
            // points move to the ends, where the next pass (and the length) reads them.
            let t = g.line.normal.perp();
            let along = |p: &DVec2| t.dot(*p - g.line.centroid);
            let (mut first, mut last) = (0, 0);
            let (mut lo, mut hi) = (along(&g.ideal[0]), along(&g.ideal[0]));
            for (i, p) in g.ideal.iter().enumerate() {
                let s = along(p);
                if s < lo {
                    (first, lo) = (i, s);
                }
                if s > hi {
                    (last, hi) = (i, s);
                }
            }
            let n = g.ideal.len();
            let mut moved = false;
            for (from, to) in [(first, 0), (if last == 0 { first } else { last }, n - 1)] {
                g.ideal.swap(from, to);
                g.points.swap(from, to);
                moved |= from != to;
            }
            // A line of one piece, its points where they were, keeps the piece's fit.
            let fit = (!g.joined && !moved).then_some((g.moments, g.line));
            Piece {
                points: g.points,
                ideal: g.ideal,
                fit,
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

/// Lines by (orientation, offset) cell. A line's orientation cell holds its normal's angle
/// modulo π; its offset is measured along the normal of that cell's centre, from the
/// centre of the points' bounding box, so that the point of a piece that lies on the line
/// has an offset within one cell of the line's.
struct Grid {
    origin: DVec2,
    offset_cell: f64,
    angle_cells: i64,
    /// Offset cells on each side of the origin.
    half_offsets: i64,
    /// The first and last line of each cell, `(angle · (2 · half_offsets + 1) +
    /// half_offsets + offset)`, [`NONE`] when it is empty: a cell's lines are a list in the
    /// order they entered it, linked through `next`, instead of a vector per cell (about
    /// 10 000 cells at 1080p, each set up and dropped once per pass).
    first: Vec<u32>,
    last: Vec<u32>,
    /// The line after each line in its cell, by line.
    next: Vec<u32>,
    /// The unit normal at the centre of each orientation cell.
    normals: Vec<DVec2>,
}

impl Grid {
    fn new(pieces: &[Piece], tolerance_px: f64) -> Grid {
        let (lo, hi) = pieces
            .iter()
            .flat_map(|p| <[DVec2; 2]>::from(p.ends()))
            .fold((DVec2::INFINITY, DVec2::NEG_INFINITY), |(lo, hi), p| {
                (lo.min(p), hi.max(p))
            });
        let (origin, reach) = if lo.x <= hi.x {
            (0.5 * (lo + hi), (hi - lo).length())
        } else {
            (DVec2::ZERO, 0.0)
        };
        // Along a line whose normal is within half a cell of the cell's centre, the offset
        // changes by at most sin(half a cell) per pixel.
        let offset_cell = (reach * (0.5 * ANGLE_CELL).sin() + tolerance_px).max(1.0);
        let angle_cells = (core::f64::consts::PI / ANGLE_CELL).round() as i64;
        // Every offset of a point in the bounding box, with a cell to spare on each side.
        let half_offsets = (0.5 * reach / offset_cell).ceil() as i64 + 2;
        let normals = (0..angle_cells)
            .map(|cell| {
                let angle = (cell as f64 + 0.5) * ANGLE_CELL;
                DVec2::new(angle.cos(), angle.sin())
            })
            .collect();
        Grid {
            origin,
            offset_cell,
            angle_cells,
            half_offsets,
            first: vec![NONE; (angle_cells * (2 * half_offsets + 1)) as usize],
            last: vec![NONE; (angle_cells * (2 * half_offsets + 1)) as usize],
            next: Vec::with_capacity(pieces.len()),
            normals,
        }
    }

    fn index(&self, (angle, offset): (i64, i64)) -> usize {
        let offset = offset.clamp(-self.half_offsets, self.half_offsets);
        (angle * (2 * self.half_offsets + 1) + self.half_offsets + offset) as usize
    }

    fn normal_of_cell(&self, cell: i64) -> DVec2 {
        self.normals[cell as usize]
    }

    fn offset_cell_of(&self, cell: i64, p: DVec2) -> i64 {
        (self.normal_of_cell(cell).dot(p - self.origin) / self.offset_cell).floor() as i64
    }

    fn key(&self, line: &Line) -> (i64, i64) {
        let angle = line
            .normal
            .y
            .atan2(line.normal.x)
            .rem_euclid(core::f64::consts::PI);
        let cell = ((angle / ANGLE_CELL).floor() as i64).rem_euclid(self.angle_cells);
        (cell, self.offset_cell_of(cell, line.centroid))
    }

    /// Puts `group` last in the cell of `key`.
    fn insert(&mut self, key: (i64, i64), group: usize) {
        let (i, g) = (self.index(key), group as u32);
        if self.next.len() <= group {
            self.next.resize(group + 1, NONE);
        }
        self.next[group] = NONE;
        match self.last[i] {
            NONE => self.first[i] = g,
            tail => self.next[tail as usize] = g,
        }
        self.last[i] = g;
    }

    /// Takes `group` out of the cell of `key`, the others keeping their order.
    fn remove(&mut self, key: (i64, i64), group: usize) {
        let (i, g) = (self.index(key), group as u32);
        let (mut before, mut at) = (NONE, self.first[i]);
        while at != NONE && at != g {
            (before, at) = (at, self.next[at as usize]);
        }
        if at == NONE {
            return;
        }
        let after = self.next[at as usize];
        match before {
            NONE => self.first[i] = after,
            b => self.next[b as usize] = after,
        }
        if self.last[i] == g {
            self.last[i] = before;
        }
    }

    /// Appends the lines of the cell at `index` to `out`, in their order.
    fn extend_with_cell(&self, index: usize, out: &mut Vec<usize>) {
        let mut at = self.first[index];
        while at != NONE {
            out.push(at as usize);
            at = self.next[at as usize];
        }
    }

    /// Writes into `out` the lines that a piece from `a` to `b`, of orientation cell
    /// `home`, may join: those within `reach` orientation cells whose offsets are near the
    /// piece's ends.
    fn candidates(&self, a: DVec2, b: DVec2, home: i64, reach: i64, out: &mut Vec<usize>) {
        out.clear();
        for d in -reach..=reach {
            // Orientations wrap at π.
            let cell = (home + d).rem_euclid(self.angle_cells);
            let (oa, ob) = (self.offset_cell_of(cell, a), self.offset_cell_of(cell, b));
            let (lo, hi) = (
                (oa.min(ob) - 1).max(-self.half_offsets),
                (oa.max(ob) + 1).min(self.half_offsets),
            );
            for offset in lo..=hi {
                self.extend_with_cell(self.index((cell, offset)), out);
            }
        }
    }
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
            fit: None,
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
