//! The positions of a run of destination pixels as the vectorized blends take them, and
//! the call that hands a run to them where the samples are bytes and the CPU has them.
//!
//! Every kind of position ends in the fast path's fixed point (1/2048 px, `to_fixed`'s
//! values); the blends convert each kind in one pass with the blend itself, so that no
//! array of converted positions lies between.

use super::Sample;

/// Where the positions of a run come from.
#[derive(Clone, Copy)]
#[cfg_attr(not(all(feature = "std", target_arch = "x86_64")), allow(dead_code))]
pub(crate) enum Positions<'a> {
    /// Fixed-point positions, every one with its four neighbours inside the image.
    Fixed(&'a [u32], &'a [u32]),
    /// Float positions (a dense map's, or computed), converted as `to_fixed` converts
    /// them; a chunk with one whose neighbours are not all inside `[0, last.0) × [0,
    /// last.1)` (NaN included) is not blended.
    Float(&'a [f32], &'a [f32], (u32, u32)),
    /// OpenCV's fixed-point entries (integer pairs `xy`, fractions `y·32 + x` in 1/32 px),
    /// converted as `opencv_to_fixed` converts them; a chunk with an integer part outside
    /// `[0, last.0) × [0, last.1)` is not blended.
    OpenCv(&'a [i16], &'a [u16], (u32, u32)),
    /// A mesh row's positions, straight lines between its vertex columns (see [`Lines`]).
    Lines(Lines<'a>),
}

/// The positions of a run of `len` pixels that crosses blocks of `2^step_log2 ≥ 8` pixels
/// and starts `offset` pixels into its first block (a multiple of eight): pixel `i` lies in
/// block `k = (offset + i) >> step_log2`, `t = (offset + i) mod 2^step_log2` pixels into it,
/// at `start[k] + step[k]·t` in x (`x`) and in y (`y`), in `f32` as written (the product
/// rounded, then the sum: a mesh's `fill_block`); then converted and checked as
/// [`Positions::Float`].
#[derive(Clone, Copy)]
#[cfg_attr(not(all(feature = "std", target_arch = "x86_64")), allow(dead_code))]
pub(crate) struct Lines<'a> {
    /// Per block, its first position and step per pixel, in x.
    pub x: (&'a [f32], &'a [f32]),
    /// The same in y.
    pub y: (&'a [f32], &'a [f32]),
    pub step_log2: u32,
    pub offset: usize,
    pub len: usize,
    pub last: (u32, u32),
}

impl Positions<'_> {
    /// How many positions there are.
    #[cfg_attr(not(all(feature = "std", target_arch = "x86_64")), allow(dead_code))]
    pub(crate) fn len(&self) -> usize {
        match *self {
            Positions::Fixed(xf, yf) => xf.len().min(yf.len()),
            Positions::Float(xs, ys, _) => xs.len().min(ys.len()),
            Positions::OpenCv(xy, frac, _) => (xy.len() / 2).min(frac.len()),
            Positions::Lines(lines) => lines.len,
        }
    }
}

/// Blends the first pixels of a run at `positions` of an image of `C` channels (rows
/// `stride` samples apart) into `out`, eight at a time, where the samples are bytes and
/// the CPU has AVX2; returns how many it blended (the caller takes the rest another way).
/// Each comes out exactly as one pixel at a time would make it.
#[inline(always)]
pub(crate) fn blend_run<S: Sample, const C: usize>(
    data: &[S],
    stride: usize,
    positions: Positions<'_>,
    out: &mut [S],
) -> usize {
    #[cfg(all(feature = "std", target_arch = "x86_64"))]
    if let (Some(data), Some(out)) = (S::as_bytes(data), S::as_bytes_mut(out)) {
        return super::avx2::blend_run::<C>(data, stride, positions, out);
    }
    let _ = (data, stride, positions, out);
    0
}
