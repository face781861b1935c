//! PIL's `BOX` resize of a grey plane, rows first, then columns: what `training/train.py`
//! feeds the network (through PIL) and what the lens head's reading of a large photo is made
//! from.

/// A sample rounded to an 8-bit level as PIL rounds each pass (half away from zero), and
/// clamped to `[0, 255]`: `v.round().clamp(0.0, 255.0)` without the call to `roundf` that
/// `f32::round` is on x86-64's baseline. NaN gives 0.
#[inline(always)]
pub(super) fn pil_level(v: f32) -> f32 {
    let v = v.clamp(0.0, 255.0);
    // Exact: `v` is in [0, 255], so the truncation and the fraction are exact.
    let whole = v as u32 as f32;
    if v - whole >= 0.5 {
        whole + 1.0
    } else {
        whole
    }
}

/// The input samples one output sample of a resize takes: `count` samples from `start`,
/// each weighted `weight`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct BoxTap {
    pub start: usize,
    pub count: usize,
    pub weight: f32,
}

/// For each output sample of a `from → to` resize, the input samples its box takes, as
/// PIL's `BOX` filter (`Resample.c`) takes them: the samples whose centres fall inside the
/// box (open on the left), equally weighted. They are always a run of neighbours.
pub(super) fn box_taps(from: usize, to: usize) -> Vec<BoxTap> {
    let scale = from as f64 / to as f64;
    let filter_scale = scale.max(1.0);
    let support = 0.5 * filter_scale;
    (0..to)
        .map(|o| {
            let centre = (o as f64 + 0.5) * scale;
            // PIL truncates toward zero; both bounds are non-negative here.
            let lo = (centre - support + 0.5).max(0.0) as usize;
            let hi = ((centre + support + 0.5) as usize).min(from);
            let inside = |i: usize| {
                let x = (i as f64 - centre + 0.5) / filter_scale;
                x > -0.5 && x <= 0.5
            };
            // The condition holds on one run of `lo..hi` (x grows with i).
            let start = (lo..hi).find(|&i| inside(i)).unwrap_or(lo);
            let count = (start..hi).take_while(|&i| inside(i)).count();
            BoxTap {
                start,
                count,
                weight: 1.0 / count.max(1) as f32,
            }
        })
        .collect()
}

/// Rows the horizontal pass of [`box_resize`] filters at a time: 2.1 ms against 3.9 ms for
/// 1920×1080 → 192 columns, 6.3 ms against 14.6 ms → 1280, one row at a time (a scratch
/// timing on a busy machine; the same sums to the bit).
const ROW_LANES: usize = 8;

/// A `from` (width, height) plane box-filtered to `to` ([`box_taps`]), rows first, then
/// columns, each pass's samples passed through `level`. Each sample is the sum, in order, of
/// its weighted inputs.
pub(super) fn box_resize(
    gray: &[f32],
    from: (usize, usize),
    to: (usize, usize),
    level: impl Fn(f32) -> f32,
) -> Vec<f32> {
    let ((w, h), (cw, ch)) = (from, to);
    let horizontal = box_taps(w, cw);
    let vertical = box_taps(h, ch);
    let mut rows = vec![0f32; cw * h];
    // [`ROW_LANES`] rows at a time, each output's sums side by side (this vectorizes, and
    // each sum is still taken in order), then the rows left over one by one.
    let mut blocks = gray.chunks_exact(ROW_LANES * w);
    let mut outputs = rows.chunks_exact_mut(ROW_LANES * cw);
    for (src, dst) in (&mut blocks).zip(&mut outputs) {
        for (x, tap) in horizontal.iter().enumerate() {
            let runs: [&[f32]; ROW_LANES] = core::array::from_fn(|r| {
                let first = r * w + tap.start;
                &src[first..first + tap.count]
            });
            let mut sums = [0f32; ROW_LANES];
            for i in 0..tap.count {
                for (sum, run) in sums.iter_mut().zip(&runs) {
                    *sum += tap.weight * run[i];
                }
            }
            for (r, sum) in sums.into_iter().enumerate() {
                dst[r * cw + x] = level(sum);
            }
        }
    }
    let rest = blocks.remainder().chunks_exact(w);
    for (src, dst) in rest.zip(outputs.into_remainder().chunks_exact_mut(cw)) {
        for (d, tap) in dst.iter_mut().zip(&horizontal) {
            let mut sum = 0.0;
            for v in &src[tap.start..tap.start + tap.count] {
                sum += tap.weight * v;
            }
            *d = level(sum);
        }
    }
    let mut out = vec![0f32; cw * ch];
    for (dst, tap) in out.chunks_exact_mut(cw).zip(&vertical) {
        // Whole rows at a time (this vectorizes), the taps in the same order.
        for i in tap.start..tap.start + tap.count {
            for (d, v) in dst.iter_mut().zip(&rows[i * cw..(i + 1) * cw]) {
                *d += tap.weight * v;
            }
        }
        dst.iter_mut().for_each(|d| *d = level(*d));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_taps_cover_each_output_once() {
        for (from, to) in [(1920, 192), (100, 30), (7, 7), (5, 8)] {
            for tap in box_taps(from, to) {
                let total = tap.count as f32 * tap.weight;
                assert!((total - 1.0).abs() < 1e-5, "{from}->{to}: {total}");
                assert!(tap.count > 0 && tap.start + tap.count <= from);
            }
        }
    }

    /// The resize as first written (each sample an iterator sum over a list of taps), kept
    /// as the reference the faster one must match to the bit.
    fn reference(
        gray: &[f32],
        from: (usize, usize),
        to: (usize, usize),
        level: impl Fn(f32) -> f32,
    ) -> Vec<f32> {
        let taps = |from: usize, to: usize| -> Vec<Vec<(usize, f32)>> {
            box_taps(from, to)
                .into_iter()
                .map(|t| {
                    (t.start..t.start + t.count)
                        .map(|i| (i, t.weight))
                        .collect()
                })
                .collect()
        };
        let ((w, h), (cw, ch)) = (from, to);
        let (horizontal, vertical) = (taps(w, cw), taps(h, ch));
        let mut rows = vec![0f32; cw * h];
        for y in 0..h {
            for (x, t) in horizontal.iter().enumerate() {
                rows[y * cw + x] = level(t.iter().map(|&(i, wt)| wt * gray[y * w + i]).sum());
            }
        }
        let mut out = vec![0f32; cw * ch];
        for (y, t) in vertical.iter().enumerate() {
            for x in 0..cw {
                out[y * cw + x] = level(t.iter().map(|&(i, wt)| wt * rows[i * cw + x]).sum());
            }
        }
        out
    }

    #[test]
    fn the_resize_matches_its_reference_to_the_bit() {
        let (w, h) = (333, 201);
        let gray: Vec<f32> = (0..w * h)
            .map(|i| ((i * 7919 + i / w * 31) % 256) as f32)
            .collect();
        let pil = |v: f32| v.round().clamp(0.0, 255.0);
        for v in [0.0, 0.5, 0.499_999_97, 1.5, 2.5, 254.5, 254.6, 255.0, 300.0] {
            assert_eq!(pil_level(v).to_bits(), pil(v).to_bits(), "{v}");
        }
        // Box sums of grey levels are never negative; below 0 both give a zero (of either
        // sign).
        assert_eq!(pil_level(-3.0), 0.0);
        for k in 0..100_000 {
            let v = k as f32 * 0.002_637;
            assert_eq!(pil_level(v).to_bits(), pil(v).to_bits(), "{v}");
        }
        // 201 rows: whole blocks of `ROW_LANES` and one row left over; the 5-row strip
        // (its first rows) has no whole block.
        for (from, targets) in [
            ((w, h), vec![(192, 108), (37, 200), (333, 201), (500, 300)]),
            ((w, 5), vec![(100, 3), (333, 5), (40, 9)]),
        ] {
            let plane = &gray[..from.0 * from.1];
            for to in targets {
                for rounded in [false, true] {
                    let ours =
                        box_resize(plane, from, to, |v| if rounded { pil_level(v) } else { v });
                    let theirs = reference(plane, from, to, |v| if rounded { pil(v) } else { v });
                    assert!(
                        ours.iter()
                            .zip(&theirs)
                            .all(|(a, b)| a.to_bits() == b.to_bits()),
                        "{from:?} -> {to:?}, rounded {rounded}"
                    );
                }
            }
        }
    }
}
