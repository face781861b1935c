//! Experimental: per-line division parameters and their consensus.

use glam::DVec2;

use super::segments::{lines_of, Moments, SegmentRule};
use crate::Camera;

/// Per line: (lambda, sigma of lambda, weight info) for lines that some lambda in range
/// makes straight within `tolerance_px`.
pub(crate) fn line_lambdas(
    curves: &[Vec<DVec2>],
    first: &Camera<f64>,
    rule: &SegmentRule,
    range: (f64, f64),
    noise_px: f64,
    tolerance_px: f64,
    corner: f64,
    width_px: f64,
) -> Vec<(f64, f64)> {
    line_fits(
        curves,
        first,
        rule,
        range,
        noise_px,
        tolerance_px,
        corner,
        width_px,
    )
    .into_iter()
    .map(|(l, s, _)| (l, s))
    .collect()
}

#[allow(clippy::too_many_arguments)]
pub(crate) fn line_fits(
    curves: &[Vec<DVec2>],
    first: &Camera<f64>,
    rule: &SegmentRule,
    range: (f64, f64),
    noise_px: f64,
    tolerance_px: f64,
    corner: f64,
    width_px: f64,
) -> Vec<(f64, f64, super::segments::Segment)> {
    let k = first.intrinsics();
    let f = k.fx.max(k.fy);
    let to_lambda = |fraction: f64| {
        let undistorted = corner + fraction * width_px / f;
        if undistorted > 0.0 {
            (corner / undistorted - 1.0) / (corner * corner)
        } else {
            f64::NAN
        }
    };
    let flat: Vec<DVec2> = curves.iter().flatten().copied().collect();
    let pools: Vec<f64> = std::env::var("BC_POOLS")
        .ok()
        .map(|v| v.split(',').map(|x| x.parse().unwrap()).collect())
        .unwrap_or_else(|| vec![0.0]);
    let mut lines = Vec::new();
    for &pf in &pools {
        let lambda = to_lambda(pf);
        let ideal: Vec<DVec2> = flat
            .iter()
            .map(|&p| {
                let x = first.to_normalized(p);
                let s = 1.0 + lambda * x.length_squared();
                if s > 0.0 {
                    first.to_pixel(x / s)
                } else {
                    DVec2::NAN
                }
            })
            .collect();
        lines.extend(lines_of(curves, &ideal, rule));
    }
    let mut out = Vec::new();
    for line in lines {
        let xs: Vec<DVec2> = line
            .points
            .iter()
            .map(|&p| first.to_normalized(p))
            .collect();
        // Sum of squared residuals (image px) of the undistorted points about their line.
        let cost = |fraction: f64| -> f64 {
            let lambda = to_lambda(fraction);
            let mut u = Vec::with_capacity(xs.len());
            let mut mag = 0.0;
            for x in &xs {
                let s = 1.0 + lambda * x.length_squared();
                if !(s > 0.0) {
                    return f64::INFINITY;
                }
                u.push(*x / s * f);
                mag += 1.0 / s;
            }
            let m = Moments::of(&u);
            let rms = m.rms_residual() / (mag / xs.len() as f64);
            rms * rms * xs.len() as f64
        };
        // Golden-section search over the range.
        let (mut a, mut b) = range;
        let g = 0.5 * (5f64.sqrt() - 1.0);
        let mut c = b - g * (b - a);
        let mut d = a + g * (b - a);
        let (mut fc, mut fd) = (cost(c), cost(d));
        for _ in 0..50 {
            if fc < fd {
                b = d;
                d = c;
                fd = fc;
                c = b - g * (b - a);
                fc = cost(c);
            } else {
                a = c;
                c = d;
                fc = fd;
                d = a + g * (b - a);
                fd = cost(d);
            }
        }
        let best = 0.5 * (a + b);
        let e = cost(best);
        let rms = (e / xs.len() as f64).sqrt();
        if !rms.is_finite() || rms > tolerance_px {
            continue;
        }
        let h = 1e-3 * (range.1 - range.0);
        let curvature = (cost(best + h) - 2.0 * e + cost(best - h)) / (h * h);
        if !(curvature > 0.0) {
            continue;
        }
        // cost = Σ r² ; r noise σ → var(λ) = 2 σ² / curvature.
        let sd = (2.0 * noise_px * noise_px / curvature).sqrt();
        // At the ends of the range, the line wants more than the range allows.
        if best <= range.0 + 2.0 * h || best >= range.1 - 2.0 * h {
            continue;
        }
        out.push((best, sd, line));
    }
    out
}

/// The lambda of most consensus: maximizes Σ log(share·N(λ; λi, σi² + kernel²) + (1-share)/width).
pub(crate) fn consensus(lambdas: &[(f64, f64)], range: (f64, f64), kernel: f64) -> (f64, f64) {
    let width = range.1 - range.0;
    let share = 0.5;
    let score = |l: f64| -> f64 {
        lambdas
            .iter()
            .map(|&(li, si)| {
                let v = si * si + kernel * kernel;
                let n = (-(l - li).powi(2) / (2.0 * v)).exp()
                    / (2.0 * core::f64::consts::PI * v).sqrt();
                (share * n + (1.0 - share) / width).ln() - ((1.0 - share) / width).ln()
            })
            .sum()
    };
    let steps = 400;
    let mut best = (0.0, score(0.0));
    for i in 0..=steps {
        let l = range.0 + width * i as f64 / steps as f64;
        let s = score(l);
        if s > best.1 {
            best = (l, s);
        }
    }
    (best.0, best.1 - score(0.0))
}

/// The lines of the image itself (cut with `rule` as they stand, no camera).
pub(crate) fn pool(curves: &[Vec<DVec2>], rule: &SegmentRule) -> Vec<super::segments::Segment> {
    let flat: Vec<DVec2> = curves.iter().flatten().copied().collect();
    lines_of(curves, &flat, rule)
}

/// Σ of squared residuals (px at image scale) of each pool line's points undistorted by
/// `camera`, about their own line; None for a line that cannot be undistorted.
pub(crate) fn line_costs(
    pool: &[super::segments::Segment],
    camera: &Camera<f64>,
) -> Vec<Option<f64>> {
    let criteria = super::SOLVE_CRITERIA;
    pool.iter()
        .map(|line| {
            let mut u = vec![DVec2::ZERO; line.points.len()];
            camera
                .undistort_pixels(&line.points, &mut u, &criteria)
                .ok()?;
            if u.iter().any(|p| !p.is_finite()) {
                return None;
            }
            let n = u.len();
            let (d0, d1) = (line.points[0], line.points[n - 1]);
            let (u0, u1) = (u[0], u[n - 1]);
            let mag = (u1 - u0).length() / (d1 - d0).length().max(1e-9);
            let rms = Moments::of(&u).rms_residual() / mag.max(1e-9);
            Some(rms * rms * n as f64)
        })
        .collect()
}

/// How much better `b` straightens the pool than `a`: Σ over lines of the capped
/// log-likelihood gains, with edge noise `sigma_px`.
pub(crate) fn pool_gain(
    pool: &[super::segments::Segment],
    a: &Camera<f64>,
    b: &Camera<f64>,
    sigma_px: f64,
    cap: f64,
) -> f64 {
    line_costs(pool, a)
        .into_iter()
        .zip(line_costs(pool, b))
        .filter_map(|(x, y)| Some(((x? - y?) / (2.0 * sigma_px * sigma_px)).clamp(-cap, cap)))
        .sum()
}
