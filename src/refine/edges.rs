//! Sub-pixel edge points: Gaussian smoothing, gradients, non-maximum suppression along the
//! exact gradient direction, and a parabola through the three magnitudes there (as in
//! Devernay, "A Non-Maxima Suppression Method for Edge Detection with Sub-Pixel Accuracy",
//! 1995, but interpolating along the true direction rather than a quantized one).

use crate::ImageSize;

/// Radius of the smoothing kernel, in multiples of its sigma.
const KERNEL_RADIUS_SIGMAS: f32 = 3.0;
/// Sub-pixel offsets beyond this (in pixels along the gradient) are not a maximum at this
/// pixel and are dropped.
const MAX_SUBPIXEL_OFFSET: f32 = 0.5;

/// The pixel a coordinate falls in: `v.round()` (halves away from zero) as an integer,
/// without the call to `roundf` that `f32::round` is on x86-64's baseline (no SSE4.1).
/// Exact for `|v| < 2²³`, where truncation and the fraction are exact.
#[inline(always)]
pub(crate) fn pixel_of(v: f32) -> i64 {
    let whole = v as i64;
    let fraction = v - whole as f32;
    if fraction >= 0.5 {
        whole + 1
    } else if fraction <= -0.5 {
        whole - 1
    } else {
        whole
    }
}

/// One edge point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct EdgePoint {
    /// Sub-pixel position, pixels (pixel centres at integers).
    pub x: f32,
    /// Sub-pixel position, pixels.
    pub y: f32,
    /// Unit gradient direction.
    pub nx: f32,
    /// Unit gradient direction.
    pub ny: f32,
    /// Gradient magnitude, grey levels per pixel.
    pub magnitude: f32,
}

/// The edge points of an image, and for each pixel the index of its point (if any).
pub(crate) struct EdgeMap {
    pub points: Vec<EdgePoint>,
    /// `index[y · width + x]` is the point's index plus one, 0 for none.
    pub index: Vec<u32>,
    pub size: ImageSize,
}

impl EdgeMap {
    /// Keeps only the points for which `keep` is true.
    pub fn retain(&mut self, mut keep: impl FnMut(&EdgePoint) -> bool) {
        self.retain_indexed(|_, p| keep(p));
    }

    /// Keeps only the points for which `keep(index, point)` is true.
    fn retain_indexed(&mut self, mut keep: impl FnMut(usize, &EdgePoint) -> bool) {
        let mut points = Vec::with_capacity(self.points.len());
        for slot in &mut self.index {
            if *slot > 0 {
                let i = *slot as usize - 1;
                let p = self.points[i];
                if keep(i, &p) {
                    points.push(p);
                    *slot = points.len() as u32;
                } else {
                    *slot = 0;
                }
            }
        }
        self.points = points;
    }

    /// Drops the points on either side of ridges at most `max_width` pixels wide
    /// ([`EdgeMap::on_thin_ridge`]).
    pub fn drop_thin_ridges(&mut self, max_width: f32) {
        let thin: Vec<bool> = (0..self.points.len())
            .map(|i| self.on_thin_ridge(i, max_width))
            .collect();
        self.retain_indexed(|i, _| !thin[i]);
    }

    /// Whether point `i` is one side of a thin ridge: an edge point of opposite gradient
    /// direction lies within `max_width` pixels of it across the edge (ahead of it for a
    /// bright line, whose gradients point into it; behind it for a dark one).
    fn on_thin_ridge(&self, i: usize, max_width: f32) -> bool {
        let p = self.points[i];
        let steps = (2.0 * max_width).ceil() as i32;
        (1..=steps).any(|step| {
            let t = 0.5 * step as f32;
            [1.0f32, -1.0].iter().any(|&side| {
                let (qx, qy) = (p.x + side * t * p.nx, p.y + side * t * p.ny);
                self.at(pixel_of(qx), pixel_of(qy)).is_some_and(|j| {
                    let q = self.points[j];
                    let across = side * ((q.x - p.x) * p.nx + (q.y - p.y) * p.ny);
                    let opposite = q.nx * p.nx + q.ny * p.ny < -0.7;
                    opposite && across > 0.5 && across <= max_width
                })
            })
        })
    }

    /// The point at pixel `(x, y)`, if any (coordinates outside the image have none).
    pub fn at(&self, x: i64, y: i64) -> Option<usize> {
        let (w, h) = (i64::from(self.size.width()), i64::from(self.size.height()));
        if x < 0 || y < 0 || x >= w || y >= h {
            return None;
        }
        let i = self.index[(y * w + x) as usize];
        (i > 0).then(|| i as usize - 1)
    }
}

/// Finds the edge points of a luma plane (grey levels) whose smoothed gradient magnitude is
/// at least `low` and a local maximum along the gradient.
pub(crate) fn detect_edges(gray: &[f32], size: ImageSize, sigma: f32, low: f32) -> EdgeMap {
    let (w, h) = (size.width() as usize, size.height() as usize);
    let smooth = gaussian(gray, w, h, sigma);
    // Central differences; only the magnitude is kept for the whole image (the direction is
    // recomputed, the same way, at the few pixels that pass the threshold): fewer full-size
    // buffers, whose first touch costs page faults.
    let gradient = |i: usize| {
        let dx = 0.5 * (smooth[i + 1] - smooth[i - 1]);
        let dy = 0.5 * (smooth[i + w] - smooth[i - w]);
        (dx, dy)
    };
    let mut magnitude = vec![0f32; w * h];
    for y in 1..h.saturating_sub(1) {
        for x in 1..w - 1 {
            let i = y * w + x;
            let (dx, dy) = gradient(i);
            magnitude[i] = (dx * dx + dy * dy).sqrt();
        }
    }
    let sample = |x: f32, y: f32| bilinear(&magnitude, w, h, x, y);
    let mut points = Vec::new();
    let mut index = vec![0u32; w * h];
    // Two pixels from the border: the gradients there see the clamped border.
    for y in 2..h.saturating_sub(2) {
        for x in 2..w.saturating_sub(2) {
            let i = y * w + x;
            let m = magnitude[i];
            if m < low {
                continue;
            }
            let (dx, dy) = gradient(i);
            let (nx, ny) = (dx / m, dy / m);
            let (fx, fy) = (x as f32, y as f32);
            let before = sample(fx - nx, fy - ny);
            let after = sample(fx + nx, fy + ny);
            if !(m > before && m >= after) {
                continue;
            }
            let curvature = before - 2.0 * m + after;
            let offset = if curvature < 0.0 {
                0.5 * (before - after) / curvature
            } else {
                0.0
            };
            if offset.abs() > MAX_SUBPIXEL_OFFSET {
                continue;
            }
            points.push(EdgePoint {
                x: fx + offset * nx,
                y: fy + offset * ny,
                nx,
                ny,
                magnitude: m,
            });
            index[i] = points.len() as u32;
        }
    }
    EdgeMap {
        points,
        index,
        size,
    }
}

/// Separable Gaussian smoothing with clamped borders: each row smoothed along x into a ring
/// of the `2·radius + 1` rows the current output row needs, then those combined along y
/// (one full-size buffer, the result).
fn gaussian(gray: &[f32], w: usize, h: usize, sigma: f32) -> Vec<f32> {
    let radius = (KERNEL_RADIUS_SIGMAS * sigma).ceil().max(1.0) as usize;
    let mut taps: Vec<f32> = (0..=2 * radius)
        .map(|k| {
            let d = k as f32 - radius as f32;
            (-0.5 * d * d / (sigma * sigma)).exp()
        })
        .collect();
    let total: f32 = taps.iter().sum();
    taps.iter_mut().for_each(|t| *t /= total);
    let clamp = |i: isize, n: usize| i.clamp(0, n as isize - 1) as usize;
    let along_x = |src: &[f32], dst: &mut [f32]| {
        dst.fill(0.0);
        if w > 2 * radius {
            // Interior: one pass per tap over the whole row (vectorizes).
            let inner = w - 2 * radius;
            for (k, t) in taps.iter().enumerate() {
                for (o, v) in dst[radius..radius + inner]
                    .iter_mut()
                    .zip(&src[k..k + inner])
                {
                    *o += t * v;
                }
            }
        }
        for x in (0..w).filter(|&x| x < radius || x + radius >= w) {
            dst[x] = taps
                .iter()
                .enumerate()
                .map(|(k, t)| t * src[clamp(x as isize + k as isize - radius as isize, w)])
                .sum();
        }
    };
    let rows = taps.len();
    let mut ring = vec![0f32; rows * w];
    let mut next = 0;
    let mut out = vec![0f32; w * h];
    for y in 0..h {
        while next <= (y + radius).min(h - 1) {
            along_x(
                &gray[next * w..(next + 1) * w],
                &mut ring[(next % rows) * w..][..w],
            );
            next += 1;
        }
        let dst = &mut out[y * w..(y + 1) * w];
        for (k, t) in taps.iter().enumerate() {
            let sy = clamp(y as isize + k as isize - radius as isize, h);
            let src = &ring[(sy % rows) * w..][..w];
            for (o, v) in dst.iter_mut().zip(src) {
                *o += t * v;
            }
        }
    }
    out
}

/// Bilinear sample of a plane at an interior position.
fn bilinear(plane: &[f32], w: usize, h: usize, x: f32, y: f32) -> f32 {
    let (x0, y0) = (x.floor(), y.floor());
    let (ax, ay) = (x - x0, y - y0);
    let (x0, y0) = (
        (x0 as usize).min(w.saturating_sub(2)),
        (y0 as usize).min(h.saturating_sub(2)),
    );
    let i = y0 * w + x0;
    let top = plane[i] * (1.0 - ax) + plane[i + 1] * ax;
    let bottom = plane[i + w] * (1.0 - ax) + plane[i + w + 1] * ax;
    top * (1.0 - ay) + bottom * ay
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pixel_of_is_round() {
        let mut values = vec![
            0.0f32,
            -0.0,
            0.5,
            -0.5,
            1.5,
            -1.5,
            2.5,
            0.499_999_97,
            -0.499_999_97,
        ];
        values.extend((0..20_000).map(|k| (k as f32 - 10_000.0) * 0.137_5 + 0.01 * (k % 7) as f32));
        values.extend([8_388_607.5f32, -8_388_607.5, 8_388_607.0]);
        for v in values {
            assert_eq!(pixel_of(v), v.round() as i64, "{v}");
        }
    }

    /// A vertical step edge between columns, anti-aliased at a known sub-pixel position.
    fn step_image(w: usize, h: usize, edge_x: f32) -> Vec<f32> {
        let mut img = vec![0f32; w * h];
        for y in 0..h {
            for x in 0..w {
                // Coverage of the pixel [x - 0.5, x + 0.5] by the bright half x > edge_x.
                let cover = (x as f32 + 0.5 - edge_x).clamp(0.0, 1.0);
                img[y * w + x] = 40.0 + 160.0 * cover;
            }
        }
        img
    }

    #[test]
    fn a_step_edge_is_found_to_a_tenth_of_a_pixel() {
        for edge_x in [20.0f32, 20.25, 20.5, 20.8] {
            let size = ImageSize::new(48, 24).unwrap();
            let map = detect_edges(&step_image(48, 24, edge_x), size, 1.0, 2.0);
            let row: Vec<_> = map
                .points
                .iter()
                .filter(|p| (p.y - 12.0).abs() < 0.1)
                .collect();
            assert_eq!(row.len(), 1, "one edge point per row at x = {edge_x}");
            assert!(
                (row[0].x - edge_x).abs() < 0.1,
                "found {} for an edge at {edge_x}",
                row[0].x
            );
            assert!(row[0].nx > 0.99);
        }
    }

    /// A vertical bar of `width` pixels from column `left`, `level` on a background of 120.
    fn bar_image(w: usize, h: usize, left: usize, width: usize, level: f32) -> Vec<f32> {
        (0..w * h)
            .map(|i| {
                let x = i % w;
                if (left..left + width).contains(&x) {
                    level
                } else {
                    120.0
                }
            })
            .collect()
    }

    #[test]
    fn thin_ridges_are_dropped_and_wider_bars_and_steps_kept() {
        let (w, h) = (64, 24);
        let size = ImageSize::new(w as u32, h as u32).unwrap();
        let edges_left = |img: &[f32]| {
            let mut map = detect_edges(img, size, 1.0, 2.0);
            let before = map.points.len();
            map.drop_thin_ridges(5.0);
            (before, map.points.len())
        };
        for level in [230.0, 10.0] {
            // A 3 px line, bright or dark: both its sides go.
            let (before, after) = edges_left(&bar_image(w, h, 30, 3, level));
            assert!(before >= 2 * (h - 4), "{before} edge points");
            assert_eq!(after, 0, "a 3 px line at level {level}");
            // A 12 px bar: both its edges stay.
            let (before, after) = edges_left(&bar_image(w, h, 26, 12, level));
            assert!(before >= 2 * (h - 4));
            assert_eq!(after, before, "a 12 px bar at level {level}");
        }
        let (before, after) = edges_left(&step_image(w, h, 30.5));
        assert!(before > 0);
        assert_eq!(after, before);
    }

    #[test]
    fn a_flat_image_has_no_edges() {
        let size = ImageSize::new(16, 16).unwrap();
        assert!(detect_edges(&[77.0; 256], size, 1.0, 0.5).points.is_empty());
    }
}
