//! The image's own frame is not a scene line: the border, uniform strips along it (the
//! dark columns and rows many cameras and JPEG encoders leave, letterbox bars) and dark
//! regions that reach it (vignetted corners gone black). Edges on or near them are
//! perfectly straight in pixel space and lie at the largest radius, so they would pull any
//! distortion estimate to zero.

use crate::ImageSize;

/// A row or column whose grey levels vary by at most this much (standard deviation) is
/// uniform.
const STRIP_MAX_SD: f32 = 6.0;
/// Uniform strips are looked for this deep into the image, as a fraction of its side.
const STRIP_MAX_DEPTH: f32 = 0.1;
/// Pixels at or below this grey level that reach the border are frame.
const DARK_LEVEL: f32 = 12.0;
/// Edge points closer than this to the frame are dropped, pixels, plus three edge
/// smoothing sigmas (the smoothing spreads the frame's edge inward).
const MARGIN_PX: f32 = 3.0;

/// The pixels that belong to the image's frame, as a summed-area table for box queries.
pub(crate) struct FrameMask {
    width: usize,
    height: usize,
    /// `sums[(y + 1) · (width + 1) + x + 1]`: frame pixels in `[0, x] × [0, y]`; `None`
    /// when no pixel is frame (most images), which spares an image-sized table.
    sums: Option<Vec<u32>>,
    margin: i64,
}

impl FrameMask {
    /// Finds the frame of a luma plane; `edge_sigma` is the smoothing the edge detector
    /// uses.
    pub(crate) fn find(gray: &[f32], size: ImageSize, edge_sigma: f32) -> FrameMask {
        let (w, h) = (size.width() as usize, size.height() as usize);
        let mut frame = vec![false; w * h];
        let strips = mark_strips(gray, w, h, &mut frame);
        let dark = mark_dark_border_regions(gray, w, h, &mut frame);
        let sums = (strips || dark).then(|| {
            let mut sums = vec![0u32; (w + 1) * (h + 1)];
            for y in 0..h {
                let mut row = 0u32;
                for x in 0..w {
                    row += u32::from(frame[y * w + x]);
                    sums[(y + 1) * (w + 1) + x + 1] = sums[y * (w + 1) + x + 1] + row;
                }
            }
            sums
        });
        FrameMask {
            width: w,
            height: h,
            sums,
            margin: (MARGIN_PX + 3.0 * edge_sigma).ceil() as i64,
        }
    }

    /// Whether the point `(x, y)` lies within the margin of the frame or of the border.
    pub(crate) fn near(&self, x: f32, y: f32) -> bool {
        let (px, py) = (super::edges::pixel_of(x), super::edges::pixel_of(y));
        let (w, h) = (self.width as i64, self.height as i64);
        let m = self.margin;
        if px < m || py < m || px >= w - m || py >= h - m {
            return true;
        }
        let Some(sums) = &self.sums else {
            return false;
        };
        let (x0, y0, x1, y1) = (px - m, py - m, px + m + 1, py + m + 1);
        let at = |x: i64, y: i64| sums[y as usize * (self.width + 1) + x as usize];
        at(x1, y1) + at(x0, y0) > at(x0, y1) + at(x1, y0)
    }
}

/// Marks the uniform rows and columns that run in from each side; whether there were any.
fn mark_strips(gray: &[f32], w: usize, h: usize, frame: &mut [bool]) -> bool {
    let uniform = |values: &mut dyn Iterator<Item = f32>| {
        let (mut n, mut sum, mut sq) = (0f32, 0f32, 0f32);
        for v in values {
            n += 1.0;
            sum += v;
            sq += v * v;
        }
        let mean = sum / n.max(1.0);
        (sq / n.max(1.0) - mean * mean).max(0.0).sqrt() <= STRIP_MAX_SD
    };
    let depth = |side: usize| ((STRIP_MAX_DEPTH * side as f32) as usize).max(1);
    let rows: Vec<usize> = (0..depth(h))
        .take_while(|&y| uniform(&mut gray[y * w..(y + 1) * w].iter().copied()))
        .chain(
            (0..depth(h))
                .map(|d| h - 1 - d)
                .take_while(|&y| uniform(&mut gray[y * w..(y + 1) * w].iter().copied())),
        )
        .collect();
    for &y in &rows {
        frame[y * w..(y + 1) * w].fill(true);
    }
    let column = |x: usize| (0..h).map(move |y| gray[y * w + x]);
    let columns: Vec<usize> = (0..depth(w))
        .take_while(|&x| uniform(&mut column(x)))
        .chain(
            (0..depth(w))
                .map(|d| w - 1 - d)
                .take_while(|&x| uniform(&mut column(x))),
        )
        .collect();
    for &x in &columns {
        for y in 0..h {
            frame[y * w + x] = true;
        }
    }
    !(rows.is_empty() && columns.is_empty())
}

/// Marks the pixels at or below [`DARK_LEVEL`] connected (4-neighbours) to the border;
/// whether there were any.
fn mark_dark_border_regions(gray: &[f32], w: usize, h: usize, frame: &mut [bool]) -> bool {
    let mut stack: Vec<usize> = (0..w)
        .flat_map(|x| [x, (h - 1) * w + x])
        .chain((0..h).flat_map(|y| [y * w, y * w + w - 1]))
        .filter(|&i| gray[i] <= DARK_LEVEL)
        .collect();
    if stack.is_empty() {
        return false;
    }
    let mut seen = vec![false; w * h];
    while let Some(i) = stack.pop() {
        if seen[i] {
            continue;
        }
        seen[i] = true;
        frame[i] = true;
        let (x, y) = (i % w, i / w);
        let mut push = |j: usize| {
            if !seen[j] && gray[j] <= DARK_LEVEL {
                stack.push(j);
            }
        };
        if x > 0 {
            push(i - 1);
        }
        if x + 1 < w {
            push(i + 1);
        }
        if y > 0 {
            push(i - w);
        }
        if y + 1 < h {
            push(i + w);
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A textured image with a frame of `frame` px at level 5 and a dark corner.
    fn framed(w: usize, h: usize, frame: usize) -> Vec<f32> {
        (0..w * h)
            .map(|i| {
                let (x, y) = (i % w, i / w);
                if x < frame || y < frame || x + frame >= w || y + frame >= h {
                    5.0
                } else if x + y < 20 {
                    2.0
                } else {
                    100.0 + ((x * 37 + y * 91) % 60) as f32
                }
            })
            .collect()
    }

    #[test]
    fn frames_strips_and_dark_corners_are_found_and_the_interior_is_not() {
        let (w, h) = (120, 90);
        let size = ImageSize::new(w as u32, h as u32).unwrap();
        let mask = FrameMask::find(&framed(w, h, 3), size, 1.0);
        // The margin is 3 + 3σ = 6 px beyond the 3 px frame.
        assert!(mask.near(8.0, 45.0) && mask.near(60.0, 81.5) && mask.near(111.0, 45.0));
        assert!(!mask.near(10.0, 45.0) && !mask.near(60.0, 79.0) && !mask.near(109.0, 45.0));
        // The dark corner reaches the border and is frame too, with its margin.
        assert!(mask.near(14.0, 12.0));
        assert!(!mask.near(30.0, 30.0));
        // Without a frame only the border margin remains.
        let plain: Vec<f32> = (0..w * h)
            .map(|i| 100.0 + ((i % w * 37 + i / w * 91) % 60) as f32)
            .collect();
        let mask = FrameMask::find(&plain, size, 1.0);
        assert!(mask.near(5.0, 45.0) && !mask.near(6.0, 45.0) && !mask.near(60.0, 6.0));
    }
}
