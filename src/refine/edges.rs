//! Sub-pixel edge points: Gaussian smoothing, gradients, non-maximum suppression along the
//! exact gradient direction, and a parabola through the three magnitudes there (as in
//! Devernay, "A Non-Maxima Suppression Method for Edge Detection with Sub-Pixel Accuracy",
//! 1995, but interpolating along the true direction rather than a quantized one).

use crate::ImageSize;

/// Radius of the smoothing kernel, in multiples of its sigma.
const KERNEL_RADIUS_SIGMAS: f32 = 3.0;
/// Steps across an edge that [`EdgeMap::on_thin_ridge`] looks up at a time.
const RIDGE_LANES: usize = 8;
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

/// [`pixel_of`] as an `i32`, for coordinates within `i32`'s range.
#[inline(always)]
fn pixel_of_i32(v: f32) -> i32 {
    let whole = v as i32;
    let fraction = v - whole as f32;
    whole + i32::from(fraction >= 0.5) - i32::from(fraction <= -0.5)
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
    /// The pixel of each point, `y · width + x` (the points are in the order of their
    /// pixels), so that the map can be thinned without a pass over the whole index.
    pub pixels: Vec<usize>,
    pub size: ImageSize,
}

impl EdgeMap {
    /// Keeps only the points for which `keep` is true.
    pub fn retain(&mut self, mut keep: impl FnMut(&EdgePoint) -> bool) {
        self.retain_indexed(|_, p| keep(p));
    }

    /// Keeps only the points for which `keep(index, point)` is true.
    fn retain_indexed(&mut self, mut keep: impl FnMut(usize, &EdgePoint) -> bool) {
        let mut kept = 0;
        for i in 0..self.points.len() {
            let (p, pixel) = (self.points[i], self.pixels[i]);
            let slot = &mut self.index[pixel];
            if keep(i, &p) {
                self.points[kept] = p;
                self.pixels[kept] = pixel;
                kept += 1;
                *slot = kept as u32;
            } else {
                *slot = 0;
            }
        }
        self.points.truncate(kept);
        self.pixels.truncate(kept);
    }

    /// Takes out the points on either side of ridges at most `max_width` pixels wide
    /// ([`EdgeMap::on_thin_ridge`]) and returns them as a map of their own, in one pass
    /// over the points.
    pub fn split_thin_ridges(&mut self, max_width: f32) -> EdgeMap {
        let thin: Vec<bool> = (0..self.points.len())
            .map(|i| self.on_thin_ridge(i, max_width))
            .collect();
        // Zeroed by the allocator: only the ridges' pixels are written.
        let mut ridges = EdgeMap {
            points: Vec::new(),
            index: vec![0; self.index.len()],
            pixels: Vec::new(),
            size: self.size,
        };
        let mut kept = 0;
        for (i, &on_ridge) in thin.iter().enumerate() {
            let (p, pixel) = (self.points[i], self.pixels[i]);
            if on_ridge {
                ridges.points.push(p);
                ridges.pixels.push(pixel);
                ridges.index[pixel] = ridges.points.len() as u32;
                self.index[pixel] = 0;
            } else {
                self.points[kept] = p;
                self.pixels[kept] = pixel;
                kept += 1;
                self.index[pixel] = kept as u32;
            }
        }
        self.points.truncate(kept);
        self.pixels.truncate(kept);
        ridges
    }

    /// Whether point `i` is one side of a thin ridge: an edge point of opposite gradient
    /// direction lies within `max_width` pixels of it across the edge (ahead of it for a
    /// bright line, whose gradients point into it; behind it for a dark one).
    ///
    /// The pixels at half-pixel steps across the edge are looked up [`RIDGE_LANES`] at a
    /// time, without branches, and only the few that hold a point are judged (what a pixel
    /// says does not depend on the step that reached it).
    fn on_thin_ridge(&self, i: usize, max_width: f32) -> bool {
        let p = self.points[i];
        let steps = (2.0 * max_width).ceil() as usize;
        let (w, h) = (self.size.width() as i32, self.size.height() as i32);
        let judge = |side: f32, j: u32| {
            let q = self.points[j as usize - 1];
            let across = side * ((q.x - p.x) * p.nx + (q.y - p.y) * p.ny);
            let opposite = q.nx * p.nx + q.ny * p.ny < -0.7;
            opposite && across > 0.5 && across <= max_width
        };
        for side in [1.0f32, -1.0] {
            for first in (1..=steps).step_by(RIDGE_LANES) {
                let mut xs = [0f32; RIDGE_LANES];
                let mut ys = [0f32; RIDGE_LANES];
                for k in 0..RIDGE_LANES {
                    let t = 0.5 * (first + k) as f32;
                    xs[k] = p.x + side * t * p.nx;
                    ys[k] = p.y + side * t * p.ny;
                }
                let mut at = [-1i32; RIDGE_LANES];
                for k in 0..RIDGE_LANES {
                    let (x, y) = (pixel_of_i32(xs[k]), pixel_of_i32(ys[k]));
                    let inside = (first + k <= steps) & (x >= 0) & (y >= 0) & (x < w) & (y < h);
                    at[k] = if inside { y * w + x } else { -1 };
                }
                for &a in &at {
                    if a >= 0 {
                        let j = self.index[a as usize];
                        if j > 0 && judge(side, j) {
                            return true;
                        }
                    }
                }
            }
        }
        false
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
///
/// The image streams through rings of rows, so that nothing but the point index is
/// image-sized (its first touch and its cache misses were most of the time): rows smoothed
/// along x ([`Smoothing`]), the few smoothed rows the gradients of a row need, and the four
/// rows of magnitudes that the maximum test of a row samples.
pub(crate) fn detect_edges(gray: &[f32], size: ImageSize, sigma: f32, low: f32) -> EdgeMap {
    let (w, h) = (size.width() as usize, size.height() as usize);
    let mut points = Vec::new();
    let mut pixels = Vec::new();
    let mut index = vec![0u32; w * h];
    if w < 5 || h < 5 {
        // No pixel is two pixels from the border.
        return EdgeMap {
            points,
            index,
            pixels: Vec::new(),
            size,
        };
    }
    let mut smoothing = Smoothing::new(gray, w, h, sigma);
    // Smoothed rows y - 1 ..= y + 3 while row y is tested, in a ring.
    let mut smooth = vec![0f32; SMOOTH_RING * w];
    // Rows smoothed so far.
    let mut smoothed = 0;
    // Magnitude rows y - 1 ..= y + 2, in a ring (the image's first and last rows are zero),
    // and how many are made so far.
    let mut magnitude = vec![0f32; MAGNITUDE_RING * w];
    let mut measured = 0;
    let smooth_row = |r: usize| (r % SMOOTH_RING) * w..(r % SMOOTH_RING + 1) * w;
    // Two pixels from the border: the gradients there see the clamped border.
    for y in 2..h - 2 {
        // The magnitudes of rows up to y + 2, from the smoothed rows up to y + 3.
        while measured <= y + 2 {
            let r = measured;
            while smoothed <= (r + 1).min(h - 1) {
                let range = smooth_row(smoothed);
                smoothing.row(smoothed, &mut smooth[range]);
                smoothed += 1;
            }
            let out = &mut magnitude[(r % MAGNITUDE_RING) * w..][..w];
            if r == 0 || r == h - 1 {
                out.fill(0.0);
            } else {
                let (up, row, down) = (
                    &smooth[smooth_row(r - 1)],
                    &smooth[smooth_row(r)],
                    &smooth[smooth_row(r + 1)],
                );
                magnitude_row(up, row, down, out);
            }
            measured += 1;
        }
        let (up, row, down) = (
            &smooth[smooth_row(y - 1)],
            &smooth[smooth_row(y)],
            &smooth[smooth_row(y + 1)],
        );
        let magnitude_at = |r: usize| &magnitude[(r % MAGNITUDE_RING) * w..][..w];
        let sample = |x: f32, y: f32| {
            // As a bilinear sample of the whole plane: rows y0 and y0 + 1, y0 ≤ h - 2.
            let (x0, y0) = (x as usize, y as usize);
            let (ax, ay) = (x - x0 as f32, y - y0 as f32);
            let (x0, y0) = (x0.min(w - 2), y0.min(h - 2));
            let (top, bottom) = (magnitude_at(y0), magnitude_at(y0 + 1));
            let top = top[x0] * (1.0 - ax) + top[x0 + 1] * ax;
            let bottom = bottom[x0] * (1.0 - ax) + bottom[x0 + 1] * ax;
            top * (1.0 - ay) + bottom * ay
        };
        let current = magnitude_at(y);
        for x in 2..w - 2 {
            let m = current[x];
            if m < low {
                continue;
            }
            let (dx, dy) = (0.5 * (row[x + 1] - row[x - 1]), 0.5 * (down[x] - up[x]));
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
            index[y * w + x] = points.len() as u32;
            pixels.push(y * w + x);
        }
    }
    EdgeMap {
        points,
        index,
        pixels,
        size,
    }
}

/// Rows in the ring of smoothed rows: the five of `y - 1 ..= y + 3`, rounded up.
const SMOOTH_RING: usize = 8;
/// Rows in the ring of magnitudes: the four of `y - 1 ..= y + 2`.
const MAGNITUDE_RING: usize = 4;

/// The gradient magnitude of the interior of a row from the smoothed rows above, at and
/// below it (central differences); the first and last pixels are zero.
fn magnitude_row(up: &[f32], row: &[f32], down: &[f32], out: &mut [f32]) {
    let w = out.len();
    out[0] = 0.0;
    out[w - 1] = 0.0;
    let inner = w - 2;
    let columns = row[2..].iter().zip(&row[..inner]);
    let rows = down[1..].iter().zip(&up[1..]);
    for ((m, (right, left)), (below, above)) in out[1..][..inner].iter_mut().zip(columns).zip(rows)
    {
        let (dx, dy) = (0.5 * (right - left), 0.5 * (below - above));
        *m = (dx * dx + dy * dy).sqrt();
    }
}

/// Separable Gaussian smoothing with clamped borders, a row at a time in increasing order:
/// each source row smoothed along x into a ring of the `2·radius + 1` rows the current
/// output row needs, then those combined along y.
struct Smoothing<'a> {
    gray: &'a [f32],
    w: usize,
    h: usize,
    taps: Vec<f32>,
    radius: usize,
    ring: Vec<f32>,
    /// Source rows smoothed along x so far.
    next: usize,
}

impl<'a> Smoothing<'a> {
    fn new(gray: &'a [f32], w: usize, h: usize, sigma: f32) -> Self {
        let radius = (KERNEL_RADIUS_SIGMAS * sigma).ceil().max(1.0) as usize;
        let mut taps: Vec<f32> = (0..=2 * radius)
            .map(|k| {
                let d = k as f32 - radius as f32;
                (-0.5 * d * d / (sigma * sigma)).exp()
            })
            .collect();
        let total: f32 = taps.iter().sum();
        taps.iter_mut().for_each(|t| *t /= total);
        let ring = vec![0f32; taps.len() * w];
        Smoothing {
            gray,
            w,
            h,
            taps,
            radius,
            ring,
            next: 0,
        }
    }

    /// The smoothed row `y` into `dst` (`w` values); rows come in increasing order.
    fn row(&mut self, y: usize, dst: &mut [f32]) {
        let (w, h, radius) = (self.w, self.h, self.radius);
        let rows = self.taps.len();
        let clamp = |i: isize, n: usize| i.clamp(0, n as isize - 1) as usize;
        while self.next <= (y + radius).min(h - 1) {
            let next = self.next;
            let src = &self.gray[next * w..(next + 1) * w];
            let out = &mut self.ring[(next % rows) * w..][..w];
            along_x(&self.taps, radius, src, out);
            self.next += 1;
        }
        dst.fill(0.0);
        for (k, t) in self.taps.iter().enumerate() {
            let sy = clamp(y as isize + k as isize - radius as isize, h);
            let src = &self.ring[(sy % rows) * w..][..w];
            for (o, v) in dst.iter_mut().zip(src) {
                *o += t * v;
            }
        }
    }
}

/// One row smoothed along x with clamped ends.
fn along_x(taps: &[f32], radius: usize, src: &[f32], dst: &mut [f32]) {
    let w = src.len();
    let clamp = |i: isize| i.clamp(0, w as isize - 1) as usize;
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
            .map(|(k, t)| t * src[clamp(x as isize + k as isize - radius as isize)])
            .sum();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pixel_of_and_its_i32_form_are_round() {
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
            assert_eq!(i64::from(pixel_of_i32(v)), pixel_of(v), "{v}");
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
    fn thin_ridges_are_split_off_and_wider_bars_and_steps_kept() {
        let (w, h) = (64, 24);
        let size = ImageSize::new(w as u32, h as u32).unwrap();
        let edges_left = |img: &[f32]| {
            let mut map = detect_edges(img, size, 1.0, 2.0);
            let before = map.points.len();
            let ridges = map.split_thin_ridges(5.0);
            // Every point is in one of the two maps, and each map indexes just its own.
            assert_eq!(map.points.len() + ridges.points.len(), before);
            for part in [&map, &ridges] {
                let indexed = part.index.iter().filter(|&&slot| slot > 0).count();
                assert_eq!(indexed, part.points.len());
            }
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
