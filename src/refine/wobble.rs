//! How far the edges of an image wander about straight over a few dozen pixels, and how
//! much looser than for clean edges its curves are therefore cut into straight pieces.
//!
//! The cutting tolerances of the refinement (half a pixel to a pixel) suit the edges of
//! rendered chessboards and streets and of sharp photographs. The mortar of a brick wall,
//! hand-laid siding or a photograph enlarged by the view wanders by one to four pixels about
//! the straight line through it at the true camera: cut that finely, every long line
//! breaks into pieces that no camera bends, and the lines decide nothing (on the re-imaged
//! brick wall of `refine_starts --set photos` the refinement ended with `weak_evidence` or
//! `no_improvement` from every start, the true camera included). Measured on the image's
//! own long curves, that wander widens the tolerances in proportion.

use glam::DVec2;

use super::segments::Moments;
use crate::ImageSize;

/// Points per window over which a curve's wander about its own line is measured: about
/// 33 px of edge, short enough that the distortion's own bending is far below a tenth of
/// a pixel there.
const WINDOW_POINTS: usize = 33;
/// Curves shorter than this, end to end, as a fraction of the image diagonal, are not
/// measured: they are mostly texture (fur, foliage), whose wander is its shape.
const LONG_CURVE_FRACTION: f64 = 0.1;
/// The quantile of the windows' wander taken as the image's: the lower quartile, so that
/// the curved texture that still reaches the long curves does not count (the chessboards'
/// furry wall put a few boards' median at 0.12-0.37 px, their lower quartile stayed at
/// 0.03-0.08 px).
const QUANTILE: f64 = 0.25;
/// The wander of clean edges, pixels, at which the tolerances are as the refinement's
/// constants say; chosen on the tuning seeds 1 and 2 of `refine_starts` (0.04-0.07 and
/// the median instead of the quartile at 0.10-0.15 tried; `models/README.md`).
const CLEAN_WOBBLE_PX: f64 = 0.06;
/// The most the tolerances widen.
const MAX_SCALE: f64 = 4.0;

/// The lower quartile of the root-mean-square wander of the long `curves` (distorted edge
/// points in order) about straight, over windows of [`WINDOW_POINTS`] points, pixels; 0
/// without long curves.
pub(crate) fn edge_wobble_px(curves: &[Vec<DVec2>], size: ImageSize) -> f64 {
    let diagonal = f64::from(size.width()).hypot(f64::from(size.height()));
    let mut wander: Vec<f64> = curves
        .iter()
        .filter(|c| match (c.first(), c.last()) {
            (Some(&a), Some(&b)) => (b - a).length() >= LONG_CURVE_FRACTION * diagonal,
            _ => false,
        })
        .flat_map(|c| c.chunks_exact(WINDOW_POINTS))
        .map(|window| Moments::of(window).rms_residual())
        .collect();
    if wander.is_empty() {
        return 0.0;
    }
    wander.sort_by(f64::total_cmp);
    wander[((wander.len() - 1) as f64 * QUANTILE) as usize]
}

/// How much wider than for clean edges the cutting tolerances are for an image whose
/// edges wander by `wobble_px` ([`edge_wobble_px`]): in proportion, from 1 (clean) to
/// [`MAX_SCALE`]; 1 for a wander that is not a number.
pub(crate) fn tolerance_scale(wobble_px: f64) -> f64 {
    if wobble_px.is_nan() {
        return 1.0;
    }
    (wobble_px / CLEAN_WOBBLE_PX).clamp(1.0, MAX_SCALE)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A horizontal line `length` px long, one point per pixel, each moved off it by
    /// independent noise uniform in `[-spread, spread]` (a standard deviation of
    /// `spread / √3`).
    fn noisy(length: usize, spread: f64) -> Vec<DVec2> {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        (0..length)
            .map(|i| {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                let u = (state >> 11) as f64 / (1u64 << 53) as f64;
                DVec2::new(100.0 + i as f64, 200.0 + spread * (2.0 * u - 1.0))
            })
            .collect()
    }

    #[test]
    fn wandering_edges_widen_the_tolerances_and_clean_or_short_ones_do_not() {
        let size = ImageSize::new(1280, 720).unwrap();
        // Clean: a straight line.
        let clean = edge_wobble_px(&[noisy(400, 0.0)], size);
        assert!(clean < 1e-9, "{clean}");
        assert_eq!(tolerance_scale(clean), 1.0);
        // Sharp edges wander by a few hundredths of a pixel: no wider.
        assert_eq!(
            tolerance_scale(edge_wobble_px(&[noisy(400, 0.06)], size)),
            1.0
        );
        // A standard deviation of 0.2 px: about three times as wide.
        let wobbly = edge_wobble_px(&[noisy(400, 0.2 * 3f64.sqrt())], size);
        assert!((0.15..0.21).contains(&wobbly), "{wobbly}");
        let scale = tolerance_scale(wobbly);
        assert!((2.5..3.5).contains(&scale), "{scale}");
        // Too short to be measured (under a tenth of the 1469 px diagonal).
        assert_eq!(edge_wobble_px(&[noisy(140, 2.0)], size), 0.0);
        // The scale is bounded.
        assert_eq!(tolerance_scale(10.0), MAX_SCALE);
        assert_eq!(tolerance_scale(f64::INFINITY), MAX_SCALE);
        assert_eq!(tolerance_scale(f64::NAN), 1.0);
    }
}
