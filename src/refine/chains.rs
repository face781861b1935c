//! Chaining edge points into curves: each point links to its best neighbour ahead along
//! the edge (and behind), a link is kept when both ends choose each other, and the chains
//! are read off the links. A chain is kept when its strongest point reaches the high
//! threshold (Canny's hysteresis).
//!
//! Neighbours link by edge *orientation* (the gradient direction modulo π), not direction:
//! where a line's contrast flips (a chessboard row at each corner, a marking on a road
//! whose brightness changes) it stays one curve.

use super::edges::{pixel_of, EdgeMap, EdgePoint};

/// Neighbouring points whose edge orientations differ by more than this (|cosine|) do not
/// link.
const MIN_ORIENTATION_COSINE: f32 = 0.8;
/// Links longer than this (pixels) are not made.
const MAX_LINK_PX: f32 = 2.0;

/// A curve: indices into the edge map's points, in order along the edge.
pub(crate) type Chain = Vec<usize>;

/// Links the points of `edges` into chains of at least `min_points` points whose strongest
/// point has a gradient magnitude of at least `high`.
pub(crate) fn chain_edges(edges: &EdgeMap, high: f32, min_points: usize) -> Vec<Chain> {
    let n = edges.points.len();
    let (ahead, behind): (Vec<Option<usize>>, Vec<Option<usize>>) =
        (0..n).map(|i| best_neighbours(edges, i)).unzip();
    // A link is kept when the neighbour chose this point too, on either of its sides (its
    // sides are swapped where the contrast flips).
    let chose = |j: usize, i: usize| ahead[j] == Some(i) || behind[j] == Some(i);
    let links: Vec<[Option<usize>; 2]> = (0..n)
        .map(|i| [ahead[i], behind[i]].map(|l| l.filter(|&j| chose(j, i))))
        .collect();
    let degree = |i: usize| links[i].iter().flatten().count();
    let mut visited = vec![false; n];
    let mut chains = Vec::new();
    let mut walk = |start: usize, visited: &mut Vec<bool>| {
        let mut chain = Vec::new();
        let (mut previous, mut at) = (None, Some(start));
        while let Some(i) = at {
            if visited[i] {
                break;
            }
            visited[i] = true;
            chain.push(i);
            at = links[i]
                .into_iter()
                .flatten()
                .find(|&j| Some(j) != previous);
            previous = Some(i);
        }
        let strong = chain.iter().any(|&i| edges.points[i].magnitude >= high);
        if chain.len() >= min_points && strong {
            chains.push(chain);
        }
    };
    // Open chains from their ends, then what is left (closed curves).
    for start in 0..n {
        if degree(start) <= 1 && !visited[start] {
            walk(start, &mut visited);
        }
    }
    for start in 0..n {
        if !visited[start] {
            walk(start, &mut visited);
        }
    }
    chains
}

/// The nearest of the 8 neighbours of point `i` lying ahead along its edge tangent, and
/// the nearest lying behind, each with a similar edge orientation (one pass over the
/// neighbours for both).
fn best_neighbours(edges: &EdgeMap, i: usize) -> (Option<usize>, Option<usize>) {
    let p = edges.points[i];
    let (tx, ty) = (-p.ny, p.nx);
    let (px, py) = (pixel_of(p.x), pixel_of(p.y));
    let mut best: [Option<(f32, usize)>; 2] = [None; 2];
    for dy in -1..=1 {
        for dx in -1..=1 {
            if dx == 0 && dy == 0 {
                continue;
            }
            let Some(j) = edges.at(px + dx, py + dy) else {
                continue;
            };
            let q: EdgePoint = edges.points[j];
            let (ox, oy) = (q.x - p.x, q.y - p.y);
            let along = ox * tx + oy * ty;
            let distance = (ox * ox + oy * oy).sqrt();
            if along == 0.0
                || distance > MAX_LINK_PX
                || (p.nx * q.nx + p.ny * q.ny).abs() < MIN_ORIENTATION_COSINE
            {
                continue;
            }
            let side = &mut best[usize::from(along < 0.0)];
            if side.is_none_or(|(d, _)| distance < d) {
                *side = Some((distance, j));
            }
        }
    }
    let [ahead, behind] = best.map(|b| b.map(|(_, j)| j));
    (ahead, behind)
}

#[cfg(test)]
mod tests {
    use super::super::edges::detect_edges;
    use super::*;
    use crate::ImageSize;

    #[test]
    fn a_square_outline_chains_into_few_long_curves() {
        let (w, h) = (64usize, 64usize);
        let mut img = vec![30f32; w * h];
        for y in 16..48 {
            for x in 16..48 {
                img[y * w + x] = 200.0;
            }
        }
        let size = ImageSize::new(64, 64).unwrap();
        let edges = detect_edges(&img, size, 1.0, 2.0);
        let chains = chain_edges(&edges, 5.0, 8);
        let linked: usize = chains.iter().map(Vec::len).sum();
        assert!(
            linked as f64 > 0.9 * edges.points.len() as f64,
            "{linked} of {} points chained",
            edges.points.len()
        );
        assert!(chains.len() <= 4, "{} chains", chains.len());
        // Consecutive points are neighbours.
        for chain in &chains {
            for pair in chain.windows(2) {
                let (a, b) = (edges.points[pair[0]], edges.points[pair[1]]);
                assert!(((a.x - b.x).powi(2) + (a.y - b.y).powi(2)).sqrt() <= MAX_LINK_PX);
            }
        }
    }
}
