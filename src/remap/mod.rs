//! Remapping images through a map: `dst(u, v) = src(map_x(u, v), map_y(u, v))`, with bilinear
//! or nearest-neighbour sampling, on plain slices with strides (no_std, no allocation).
//!
//! Layer: the tables. Uses the core's error type only; [`crate::maps`] and [`crate::mesh`] make
//! what it reads.

use crate::dispatch::simd_dispatched;
use crate::error::{ensure_capacity, Error};
use crate::Real;

#[cfg(all(feature = "std", target_arch = "x86_64"))]
#[allow(unsafe_code)]
mod avx2;
#[cfg(feature = "std")]
mod parallel;
mod runs;
#[cfg(all(
    any(target_arch = "x86", target_arch = "x86_64"),
    target_feature = "sse2"
))]
mod sse2;
#[cfg(feature = "std")]
pub(crate) use parallel::in_bands;
#[cfg(feature = "std")]
pub use parallel::{remap_fixed_parallel, remap_from_parallel, remap_parallel};
pub(crate) use runs::{Lines, Positions};

mod sealed {
    pub trait Sealed {}
    impl Sealed for u8 {}
    impl Sealed for u16 {}
    impl Sealed for f32 {}
}

/// A channel value remap can interpolate: `u8`, `u16` or `f32`.
pub trait Sample: sealed::Sealed + Copy + Default + PartialEq + core::fmt::Debug {
    /// The value as `f32`.
    fn to_f32(self) -> f32;
    /// The nearest value to `v` (rounded half up and saturated for integers).
    fn from_f32(v: f32) -> Self;
    /// Bilinear blend of `p00, p01` (top) and `p10, p11` (bottom) at fractions `exact = (ax,
    /// ay)`, or `w`, the same in fixed point (1/2048). Integers blend in fixed point: with 11
    /// fractional bits per axis the result stays within half a level of the exact value,
    /// plus 1/2048 of the pixel difference; `f32` uses `exact`.
    fn blend(p00: Self, p01: Self, p10: Self, p11: Self, w: (u32, u32), exact: (f32, f32)) -> Self;

    /// The blend of all `C` channels of one pixel: `top` starts at the top-left neighbour
    /// (the top-right one follows at `C`), `bottom` at the bottom-left one; both hold at
    /// least `2·C` samples. As [`Sample::blend`] per channel, unless a type does better:
    /// on x86, 8-bit pixels of three or four channels blend in SSE2 registers, within half a
    /// level of the exact value at the same weights plus 1/256 of a level.
    #[inline(always)]
    fn blend_pixel<const C: usize>(
        top: &[Self],
        bottom: &[Self],
        w: (u32, u32),
        exact: (f32, f32),
        out: &mut [Self],
    ) {
        blend_channels::<Self, C>(top, bottom, w, exact, out);
    }

    /// Blends the first pixels of a run at fixed-point positions `(xf, yf)` (1/2048 px,
    /// rounded as the fast path rounds) whose four neighbours are inside `data` (rows
    /// `stride` samples apart) into `out` (`C` samples each), where a type does better
    /// than one pixel at a time: 8-bit samples on x86-64 with AVX2, eight at a time.
    /// Returns how many it blended (0 for the others; the rest take
    /// [`Sample::blend_pixel`]). Each comes out exactly as [`Sample::blend_pixel`] would
    /// make it.
    #[inline(always)]
    fn blend_run<const C: usize>(
        data: &[Self],
        stride: usize,
        xf: &[u32],
        yf: &[u32],
        out: &mut [Self],
    ) -> usize {
        runs::blend_run::<Self, C>(data, stride, Positions::Fixed(xf, yf), out)
    }

    /// The samples as bytes, where they are bytes (`u8`): the vectorized blends read
    /// and write those. `None` for the other types.
    #[doc(hidden)]
    #[inline(always)]
    fn as_bytes(_data: &[Self]) -> Option<&[u8]> {
        None
    }

    /// [`Sample::as_bytes`] for the destination.
    #[doc(hidden)]
    #[inline(always)]
    fn as_bytes_mut(_data: &mut [Self]) -> Option<&mut [u8]> {
        None
    }
}

/// [`Sample::blend`] for each of the `C` channels of one pixel (see [`Sample::blend_pixel`]).
#[inline(always)]
fn blend_channels<S: Sample, const C: usize>(
    top: &[S],
    bottom: &[S],
    w: (u32, u32),
    exact: (f32, f32),
    out: &mut [S],
) {
    for c in 0..C {
        out[c] = S::blend(top[c], top[C + c], bottom[c], bottom[C + c], w, exact);
    }
}

/// Fractional bits of the fixed-point bilinear weights of integer samples (OpenCV uses 5).
const WEIGHT_BITS: u32 = 11;
/// `1 << WEIGHT_BITS`.
const WEIGHT_ONE: u32 = 1 << WEIGHT_BITS;
/// Positions up to this take the fast path, whose fixed-point coordinates
/// (`position · 2^WEIGHT_BITS`) must fit an `i32`; beyond it, the general path.
const FAST_PATH_LIMIT: u32 = (1 << (31 - WEIGHT_BITS)) - 1;

/// A position of the fast path (in `[0, FAST_PATH_LIMIT)`) in fixed point, 1/2048 px: the
/// integer part and the weight from one conversion: `round_ties_even(t - 1/2)` for
/// `t = v·2^WEIGHT_BITS`. That is `floor(t)`, except for integer `t`, which comes out one
/// unit (1/2048 px) lower when it is odd: never higher, so that the four neighbours stay
/// inside. Two forms of the same value, per target.
#[inline(always)]
fn to_fixed(v: f32) -> u32 {
    #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
    return to_fixed_f64(v);
    #[cfg(not(any(target_arch = "x86", target_arch = "x86_64")))]
    return to_fixed_f32(v);
}

/// [`to_fixed`] on x86: `t - 1/2` rounded in `f64` by `numeric::rounded_low_bits`, which
/// vectorizes.
#[cfg(any(test, target_arch = "x86", target_arch = "x86_64"))]
#[inline(always)]
fn to_fixed_f64(v: f32) -> u32 {
    crate::numeric::rounded_low_bits(f64::from(v) * f64::from(WEIGHT_ONE) - 0.5)
}

/// [`to_fixed`] in `f32` and integers, for FPUs without `f64` (Cortex-M4F): `t` is exact
/// (a power-of-two scale), its truncation is its floor (`t ≥ 0`), and an odd integer `t`
/// is the tie that rounds down to even.
#[cfg(any(test, not(any(target_arch = "x86", target_arch = "x86_64"))))]
#[inline(always)]
fn to_fixed_f32(v: f32) -> u32 {
    let t = v * WEIGHT_ONE as f32;
    let k = t as u32;
    k - (u32::from(t == k as f32) & k & 1)
}

simd_dispatched! {
    /// [`to_fixed`] of each position, into `fixed` (a vectorized loop, compiled for AVX2
    /// too: the same IEEE operations, so the same values).
    fn fixed_positions(positions: &[f32], fixed: &mut [u32]) {
        for (f, &v) in fixed.iter_mut().zip(positions) {
            *f = to_fixed(v);
        }
    }

    /// OpenCV's fixed-point entries (integer pairs `xy`, fractions `y·32 + x` in 1/32 px)
    /// in the fast path's fixed point, into `xf` and `yf` (see [`FixedMap::fixed_inside`]);
    /// whether every one is inside `[0, last.0) × [0, last.1)`. Indexed, not zipped
    /// iterators, so that it vectorizes.
    fn opencv_to_fixed(
        xy: &[i16],
        frac: &[u16],
        (xf, yf): (&mut [u32], &mut [u32]),
        (last_x, last_y): (u32, u32),
    ) -> bool {
        const SHIFT: u32 = WEIGHT_BITS - crate::maps::FIXED_BITS;
        let len = xf.len().min(yf.len()).min(frac.len()).min(xy.len() / 2);
        let (xy, frac, xf, yf) = (&xy[..2 * len], &frac[..len], &mut xf[..len], &mut yf[..len]);
        let mut inside = true;
        for i in 0..len {
            // As u32, a negative integer part is above any `last`.
            let (ix, iy) = (xy[2 * i] as i32 as u32, xy[2 * i + 1] as i32 as u32);
            let f = u32::from(frac[i]);
            inside &= (ix < last_x) & (iy < last_y);
            xf[i] = (ix << WEIGHT_BITS) | ((f & 31) << SHIFT);
            yf[i] = (iy << WEIGHT_BITS) | (((f >> 5) & 31) << SHIFT);
        }
        inside
    }

    /// Whether every position has its four neighbours inside `[0, last.0) × [0, last.1)`
    /// (false for NaN). Branch-free, so that it vectorizes.
    fn positions_inside(xs: &[f32], ys: &[f32], last: (f32, f32)) -> bool {
        let mut inside = true;
        for (&x, &y) in xs.iter().zip(ys) {
            inside &= (x >= 0.0) & (y >= 0.0) & (x < last.0) & (y < last.1);
        }
        inside
    }
}

/// Fixed-point bilinear blend, rounded to nearest.
#[inline(always)]
fn blend_fixed(p00: u32, p01: u32, p10: u32, p11: u32, (wx, wy): (u32, u32)) -> u64 {
    let top = u64::from(p00 * (WEIGHT_ONE - wx) + p01 * wx);
    let bottom = u64::from(p10 * (WEIGHT_ONE - wx) + p11 * wx);
    let one = u64::from(WEIGHT_ONE);
    (top * (one - u64::from(wy)) + bottom * u64::from(wy) + (1 << (2 * WEIGHT_BITS - 1)))
        >> (2 * WEIGHT_BITS)
}

impl Sample for u8 {
    #[inline(always)]
    fn to_f32(self) -> f32 {
        f32::from(self)
    }
    #[inline(always)]
    fn from_f32(v: f32) -> Self {
        (v + 0.5) as u8 // `as` saturates, and maps NaN to 0
    }
    #[inline(always)]
    fn blend(
        p00: Self,
        p01: Self,
        p10: Self,
        p11: Self,
        (wx, wy): (u32, u32),
        _: (f32, f32),
    ) -> Self {
        // Three exact lerps in i32, one multiplication each: `top = a·2¹¹ + (b - a)·wx` is
        // `a·(2¹¹ - wx) + b·wx` (below 2¹⁹), and the vertical lerp of `top` and `bottom`
        // is the full bilinear sum times 2²² (below 2³⁰), rounded once.
        let [a, b, c, d] = [p00, p01, p10, p11].map(i32::from);
        let (wx, wy) = (wx as i32, wy as i32);
        let top = (a << WEIGHT_BITS) + (b - a) * wx;
        let bottom = (c << WEIGHT_BITS) + (d - c) * wx;
        let sum = (top << WEIGHT_BITS) + (bottom - top) * wy;
        ((sum + (1 << (2 * WEIGHT_BITS - 1))) >> (2 * WEIGHT_BITS)) as u8 // in [0, 255]
    }

    /// Three or four channels blend at once in SSE2 registers (see `sse2`), reading four
    /// bytes per neighbour: three channels need one byte past the bottom-right neighbour,
    /// and take the per-channel blend where the image ends there.
    #[cfg(all(
        any(target_arch = "x86", target_arch = "x86_64"),
        target_feature = "sse2"
    ))]
    #[inline(always)]
    fn blend_pixel<const C: usize>(
        top: &[Self],
        bottom: &[Self],
        w: (u32, u32),
        exact: (f32, f32),
        out: &mut [Self],
    ) {
        if C >= 3 {
            if let (Some(a), Some(b), Some(c), Some(d)) =
                (word(top, 0), word(top, C), word(bottom, 0), word(bottom, C))
            {
                let blended = sse2::blend4(a, b, c, d, w).to_le_bytes();
                out[..C].copy_from_slice(&blended[..C]);
                return;
            }
        }
        blend_channels::<Self, C>(top, bottom, w, exact, out);
    }

    #[inline(always)]
    fn as_bytes(data: &[Self]) -> Option<&[u8]> {
        Some(data)
    }

    #[inline(always)]
    fn as_bytes_mut(data: &mut [Self]) -> Option<&mut [u8]> {
        Some(data)
    }
}

/// The four bytes at `at`, little-endian, if there are four.
#[cfg(all(
    any(target_arch = "x86", target_arch = "x86_64"),
    target_feature = "sse2"
))]
#[inline(always)]
fn word(bytes: &[u8], at: usize) -> Option<u32> {
    let four: [u8; 4] = bytes.get(at..at + 4)?.try_into().ok()?;
    Some(u32::from_le_bytes(four))
}

impl Sample for u16 {
    #[inline(always)]
    fn to_f32(self) -> f32 {
        f32::from(self)
    }
    #[inline(always)]
    fn from_f32(v: f32) -> Self {
        (v + 0.5) as u16
    }
    #[inline(always)]
    fn blend(p00: Self, p01: Self, p10: Self, p11: Self, w: (u32, u32), _: (f32, f32)) -> Self {
        let [a, b, c, d] = [p00, p01, p10, p11].map(u32::from);
        blend_fixed(a, b, c, d, w) as u16
    }
}

impl Sample for f32 {
    #[inline(always)]
    fn to_f32(self) -> f32 {
        self
    }
    #[inline(always)]
    fn from_f32(v: f32) -> Self {
        v
    }
    #[inline(always)]
    fn blend(
        p00: Self,
        p01: Self,
        p10: Self,
        p11: Self,
        _: (u32, u32),
        (ax, ay): (f32, f32),
    ) -> Self {
        let top = p00 + (p01 - p00) * ax;
        let bottom = p10 + (p11 - p10) * ax;
        top + (bottom - top) * ay
    }
}

/// A read-only image: rows of `width · channels` interleaved samples, `stride` samples apart.
#[derive(Clone, Copy, Debug)]
pub struct ImageRef<'a, S> {
    /// The samples; at least `(height - 1) · stride + width · channels` of them.
    pub data: &'a [S],
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Samples from one row to the next (at least `width · channels`).
    pub stride: usize,
    /// Channels per pixel: 1, 3 or 4.
    pub channels: u32,
}

/// A writable image, laid out as [`ImageRef`].
#[derive(Debug)]
pub struct ImageMut<'a, S> {
    /// The samples; at least `(height - 1) · stride + width · channels` of them.
    pub data: &'a mut [S],
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Samples from one row to the next (at least `width · channels`).
    pub stride: usize,
    /// Channels per pixel: 1, 3 or 4.
    pub channels: u32,
}

impl<'a, S> ImageRef<'a, S> {
    /// A view of `data` as an image of `width × height` pixels of `channels` samples, rows
    /// `stride` samples apart, checked: the constructor a binding uses before any call.
    ///
    /// # Errors
    /// As [`image_samples`], and [`Error::BufferTooSmall`] when `data` is shorter than the
    /// layout.
    pub fn new(
        data: &'a [S],
        width: u32,
        height: u32,
        stride: usize,
        channels: u32,
    ) -> Result<Self, Error> {
        check_layout(width, height, stride, channels, data.len())?;
        Ok(ImageRef {
            data,
            width,
            height,
            stride,
            channels,
        })
    }
}

impl<'a, S> ImageMut<'a, S> {
    /// [`ImageRef::new`] for a writable image.
    ///
    /// # Errors
    /// As [`ImageRef::new`].
    pub fn new(
        data: &'a mut [S],
        width: u32,
        height: u32,
        stride: usize,
        channels: u32,
    ) -> Result<Self, Error> {
        check_layout(width, height, stride, channels, data.len())?;
        Ok(ImageMut {
            data,
            width,
            height,
            stride,
            channels,
        })
    }
}

/// How a position between pixel centres is sampled.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interpolation {
    /// The nearest pixel.
    Nearest,
    /// Bilinear interpolation of the four nearest pixels.
    Bilinear,
}

/// What lies outside the source image.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Border<S> {
    /// This value in every channel (OpenCV's `BORDER_CONSTANT`).
    Constant(S),
    /// The nearest edge pixel (`BORDER_REPLICATE`).
    Replicate,
}

/// The samples an image of `width × height` pixels of `channels` interleaved samples, rows
/// `stride` samples apart, spans: `(height - 1) · stride + width · channels`. What a caller
/// (a C binding, say) must check its buffer against before viewing it as an [`ImageRef`].
///
/// # Errors
/// [`Error::InvalidArgument`] for a zero size, channels other than 1, 3 or 4, a stride
/// smaller than a row, or a span that overflows `usize`.
pub fn image_samples(
    width: u32,
    height: u32,
    stride: usize,
    channels: u32,
) -> Result<usize, Error> {
    if !matches!(channels, 1 | 3 | 4) {
        return Err(Error::invalid("channels", "must be 1, 3 or 4"));
    }
    rows_span(width, height, stride, channels)
}

/// The entries one plane of a map of `width × height` pixels spans when its rows are
/// `stride` entries apart: `(height - 1) · stride + width` (for OpenCV's two-channel
/// fixed-point `xy`, the pixels; it holds twice as many values).
///
/// # Errors
/// [`Error::InvalidArgument`] for a zero size, a stride smaller than the width, or a span
/// that overflows `usize`.
pub fn map_entries(width: u32, height: u32, stride: usize) -> Result<usize, Error> {
    rows_span(width, height, stride, 1)
}

/// `(height - 1) · stride + width · per_pixel`, checked.
fn rows_span(width: u32, height: u32, stride: usize, per_pixel: u32) -> Result<usize, Error> {
    if width == 0 || height == 0 {
        return Err(Error::invalid(
            "image",
            "width and height must be greater than zero",
        ));
    }
    let row = width as usize * per_pixel as usize;
    if stride < row {
        return Err(Error::invalid(
            "stride",
            "must be at least a row (width · channels)",
        ));
    }
    (height as usize - 1)
        .checked_mul(stride)
        .and_then(|n| n.checked_add(row))
        .ok_or(Error::invalid(
            "stride",
            "the layout does not fit in memory",
        ))
}

/// Checks an image's layout against the `len` samples it has; returns the samples per row it
/// uses.
pub(crate) fn check_layout(
    width: u32,
    height: u32,
    stride: usize,
    channels: u32,
    len: usize,
) -> Result<usize, Error> {
    ensure_capacity(image_samples(width, height, stride, channels)?, len)?;
    Ok(width as usize * channels as usize)
}

/// Where each destination pixel samples the source: the three kinds of table remap reads.
/// Pixel `(u, v)` of the destination has entry `v · stride + u` of a map (rows may be
/// padded: a view into a larger map, or a `cv::Mat` with a row step).
#[derive(Clone, Copy, Debug)]
pub enum SourceMap<'a> {
    /// Float maps (OpenCV's `CV_32FC1` pair), rows `stride` entries apart. A NaN or
    /// infinite entry gives the border value (black under [`Border::Replicate`]).
    Float {
        /// Source column of each destination pixel.
        x: &'a [f32],
        /// Source row of each destination pixel.
        y: &'a [f32],
        /// Entries from one row to the next (at least the destination's width).
        stride: usize,
    },
    /// OpenCV's fixed-point pair (`CV_16SC2` + `CV_16UC1`, see
    /// [`crate::Camera::undistort_map_fixed`]), rows `stride` pixels apart: entry `i` is at
    /// `xy[2i] + (frac[i] & 31) / 32`, `xy[2i+1] + (frac[i] >> 5) / 32`.
    Fixed {
        /// Integer parts, `x, y` per pixel.
        xy: &'a [i16],
        /// Fractions in 1/32 px, `y·32 + x` per pixel.
        frac: &'a [u16],
        /// Pixels from one row to the next (at least the destination's width).
        stride: usize,
    },
    /// A mesh table whose grid matches the destination's size, interpolated per pixel as
    /// an LDC block does (see [`crate::mesh::remap_mesh`]).
    Mesh(crate::mesh::Mesh<'a>),
}

impl SourceMap<'_> {
    /// Checks the map's size against a destination of `width × height` (not for meshes,
    /// which check their grid themselves).
    fn check(&self, width: u32, height: u32) -> Result<(), Error> {
        match *self {
            SourceMap::Float { x, y, stride } => {
                let n = map_entries(width, height, stride)?;
                ensure_capacity(n, x.len())?;
                ensure_capacity(n, y.len())
            }
            SourceMap::Fixed { xy, frac, stride } => {
                let n = map_entries(width, height, stride)?;
                ensure_capacity(2 * n, xy.len())?;
                ensure_capacity(n, frac.len())
            }
            SourceMap::Mesh(_) => Ok(()),
        }
    }

    /// A float or fixed map from destination row `first` on (a band of the destination).
    #[cfg(feature = "std")]
    fn rows_from(&self, first: usize) -> Self {
        match *self {
            SourceMap::Float { x, y, stride } => SourceMap::Float {
                x: &x[first * stride..],
                y: &y[first * stride..],
                stride,
            },
            SourceMap::Fixed { xy, frac, stride } => SourceMap::Fixed {
                xy: &xy[2 * first * stride..],
                frac: &frac[first * stride..],
                stride,
            },
            SourceMap::Mesh(mesh) => SourceMap::Mesh(mesh),
        }
    }
}

/// Remaps `src` into `dst` through `map`: `dst(u, v) = src(position of (u, v))`, with the
/// interpolation and the border rule given.
///
/// # Errors
/// [`Error::InvalidArgument`] for zero sizes, channels other than 1, 3 or 4, channel counts
/// that differ, a stride smaller than a row, a map stride below `dst.width`, or a mesh whose
/// grid does not fit `dst`; [`Error::BufferTooSmall`] for short image data or maps.
pub fn remap_from<S: Sample>(
    src: &ImageRef<'_, S>,
    map: &SourceMap<'_>,
    dst: &mut ImageMut<'_, S>,
    interpolation: Interpolation,
    border: Border<S>,
) -> Result<(), Error> {
    map.check(dst.width, dst.height)?;
    match *map {
        SourceMap::Float { x, y, stride } => {
            let map = DenseMap {
                map_x: x,
                map_y: y,
                stride,
            };
            remap_with(src, dst, interpolation, border, 1, map)
        }
        SourceMap::Fixed { xy, frac, stride } => {
            let map = FixedMap { xy, frac, stride };
            remap_with(src, dst, interpolation, border, 1, map)
        }
        SourceMap::Mesh(mesh) => crate::mesh::remap_mesh(src, &mesh, dst, interpolation, border),
    }
}

/// Remaps `src` into `dst` through a float map (`dst.width · dst.height` entries per axis,
/// source pixel positions, centres at integers): [`remap_from`] with a
/// [`SourceMap::Float`] of unpadded rows.
///
/// # Errors
/// As [`remap_from`].
pub fn remap<S: Sample>(
    src: &ImageRef<'_, S>,
    map_x: &[f32],
    map_y: &[f32],
    dst: &mut ImageMut<'_, S>,
    interpolation: Interpolation,
    border: Border<S>,
) -> Result<(), Error> {
    let map = SourceMap::Float {
        x: map_x,
        y: map_y,
        stride: dst.width as usize,
    };
    remap_from(src, &map, dst, interpolation, border)
}

/// Remaps through OpenCV's fixed-point map pair of unpadded rows: [`remap_from`] with a
/// [`SourceMap::Fixed`]. `xy` holds `2 · dst.width · dst.height` values and `frac` half
/// that.
///
/// # Errors
/// As [`remap_from`].
pub fn remap_fixed<S: Sample>(
    src: &ImageRef<'_, S>,
    xy: &[i16],
    frac: &[u16],
    dst: &mut ImageMut<'_, S>,
    interpolation: Interpolation,
    border: Border<S>,
) -> Result<(), Error> {
    let map = SourceMap::Fixed {
        xy,
        frac,
        stride: dst.width as usize,
    };
    remap_from(src, &map, dst, interpolation, border)
}

/// Where the remap loop gets the source positions of a segment of destination pixels.
pub(crate) trait SourcePositions {
    /// The positions of destination pixels `u0..u0 + xs.len()` of row `v`: borrowed from a
    /// dense map, or computed into `xs` and `ys`.
    fn segment<'a>(
        &'a mut self,
        v: usize,
        u0: usize,
        xs: &'a mut [f32],
        ys: &'a mut [f32],
    ) -> (&'a [f32], &'a [f32]);

    /// The same positions in the fast path's fixed point ([`to_fixed`]'s values) into `xf`
    /// and `yf`, for a source that holds them so (OpenCV's fixed-point maps), when every one
    /// has its four neighbours inside `[0, last.0) × [0, last.1)`: `true` then, else `false`
    /// (and the segment takes the float positions). Sources without them say `false`.
    #[inline(always)]
    fn fixed_inside(
        &mut self,
        _v: usize,
        _u0: usize,
        _xf: &mut [u32],
        _yf: &mut [u32],
        _last: (u32, u32),
    ) -> bool {
        false
    }

    /// The positions of destination pixels `u0..u0 + len` of row `v` in the form the
    /// vectorized blends take straight (OpenCV's entries, a dense map's slices, a mesh
    /// row's lines), checked there against `last` (see [`Positions`]); `None` for a
    /// source without one.
    #[inline(always)]
    fn direct(
        &mut self,
        _v: usize,
        _u0: usize,
        _len: usize,
        _last: (u32, u32),
    ) -> Option<Positions<'_>> {
        None
    }
}

/// OpenCV's fixed-point map pair, rows `stride` pixels apart.
struct FixedMap<'m> {
    xy: &'m [i16],
    frac: &'m [u16],
    stride: usize,
}

impl<'m> FixedMap<'m> {
    /// The integer pairs and the fractions of destination pixels `u0..u0 + len` of row `v`.
    #[inline(always)]
    fn slices(&self, v: usize, u0: usize, len: usize) -> (&'m [i16], &'m [u16]) {
        let start = v * self.stride + u0;
        (
            &self.xy[2 * start..2 * (start + len)],
            &self.frac[start..start + len],
        )
    }

    /// The integer parts and the fractions (`y·32 + x`, in 1/32 px) of destination pixels
    /// `u0..u0 + len` of row `v`, sliced once: no bounds check per entry.
    #[inline(always)]
    fn entries(
        &self,
        v: usize,
        u0: usize,
        len: usize,
    ) -> impl Iterator<Item = (i32, i32, u32)> + 'm {
        let (pairs, fractions) = self.slices(v, u0, len);
        pairs
            .chunks_exact(2)
            .zip(fractions)
            .map(|(pair, &f)| (i32::from(pair[0]), i32::from(pair[1]), u32::from(f & 1023)))
    }
}

impl SourcePositions for FixedMap<'_> {
    #[inline(always)]
    fn segment<'a>(
        &'a mut self,
        v: usize,
        u0: usize,
        xs: &'a mut [f32],
        ys: &'a mut [f32],
    ) -> (&'a [f32], &'a [f32]) {
        const SCALE: f32 = 1.0 / (1 << crate::maps::FIXED_BITS) as f32;
        let entries = self.entries(v, u0, xs.len());
        for ((x, y), (ix, iy, f)) in xs.iter_mut().zip(ys.iter_mut()).zip(entries) {
            *x = ix as f32 + (f & 31) as f32 * SCALE;
            *y = iy as f32 + (f >> 5) as f32 * SCALE;
        }
        (xs, ys)
    }

    #[inline(always)]
    fn direct(
        &mut self,
        v: usize,
        u0: usize,
        len: usize,
        last: (u32, u32),
    ) -> Option<Positions<'_>> {
        let (pairs, fractions) = self.slices(v, u0, len);
        Some(Positions::OpenCv(pairs, fractions, last))
    }

    /// The integer part and the 1/32 fraction shifted to 1/2048: exactly what [`to_fixed`]
    /// gives for the float position `int + frac/32` (an even multiple of 1/2048, so no tie
    /// rounds down). Inside iff `0 ≤ int < last`, as the float test.
    #[inline(always)]
    fn fixed_inside(
        &mut self,
        v: usize,
        u0: usize,
        xf: &mut [u32],
        yf: &mut [u32],
        (last_x, last_y): (u32, u32),
    ) -> bool {
        let (pairs, fractions) = self.slices(v, u0, xf.len().min(yf.len()));
        opencv_to_fixed(pairs, fractions, (xf, yf), (last_x, last_y))
    }
}

/// A dense float map, read in place.
struct DenseMap<'m> {
    map_x: &'m [f32],
    map_y: &'m [f32],
    /// Entries from one map row to the next.
    stride: usize,
}

impl SourcePositions for DenseMap<'_> {
    #[inline(always)]
    fn segment<'a>(
        &'a mut self,
        v: usize,
        u0: usize,
        xs: &'a mut [f32],
        _: &'a mut [f32],
    ) -> (&'a [f32], &'a [f32]) {
        let start = v * self.stride + u0;
        let range = start..start + xs.len();
        (&self.map_x[range.clone()], &self.map_y[range])
    }

    #[inline(always)]
    fn direct(
        &mut self,
        v: usize,
        u0: usize,
        len: usize,
        last: (u32, u32),
    ) -> Option<Positions<'_>> {
        let start = v * self.stride + u0;
        let range = start..start + len;
        Some(Positions::Float(
            &self.map_x[range.clone()],
            &self.map_y[range],
            last,
        ))
    }
}

/// Destination pixels whose source positions are computed at a time.
pub(crate) const SEGMENT: usize = 128;

/// The remap loop. `positions` gives the source positions of destination pixels
/// `u0..u0 + len` of row `v`, at most [`SEGMENT`] at a time. Rows are visited
/// in bands of `band` (at least 1): each segment's columns for all rows of a band, then the
/// next segment, so that a mesh decodes a segment's vertices once per band.
pub(crate) fn remap_with<S: Sample>(
    src: &ImageRef<'_, S>,
    dst: &mut ImageMut<'_, S>,
    interpolation: Interpolation,
    border: Border<S>,
    band: usize,
    positions: impl SourcePositions,
) -> Result<(), Error> {
    check_layout(
        src.width,
        src.height,
        src.stride,
        src.channels,
        src.data.len(),
    )?;
    check_layout(
        dst.width,
        dst.height,
        dst.stride,
        dst.channels,
        dst.data.len(),
    )?;
    if src.channels != dst.channels {
        return Err(Error::invalid(
            "channels",
            "source and destination must have the same channels",
        ));
    }
    let sampler = Sampler::new(src, border);
    match dst.channels {
        1 => rows::<S, 1>(&sampler, dst, interpolation, band, positions),
        3 => rows::<S, 3>(&sampler, dst, interpolation, band, positions),
        _ => rows::<S, 4>(&sampler, dst, interpolation, band, positions),
    }
    Ok(())
}

/// The row loop for `C` channels (see [`remap_with`]).
fn rows<S: Sample, const C: usize>(
    sampler: &Sampler<'_, S>,
    dst: &mut ImageMut<'_, S>,
    interpolation: Interpolation,
    band: usize,
    mut positions: impl SourcePositions,
) {
    let (width, height, stride) = (dst.width as usize, dst.height as usize, dst.stride);
    let band = band.max(1);
    let (mut xs, mut ys) = ([0f32; SEGMENT], [0f32; SEGMENT]);
    let (mut xf, mut yf) = ([0u32; SEGMENT], [0u32; SEGMENT]);
    for v0 in (0..height).step_by(band) {
        for u0 in (0..width).step_by(SEGMENT) {
            let len = SEGMENT.min(width - u0);
            for v in v0..(v0 + band).min(height) {
                let start = v * stride + u0 * C;
                let out = &mut dst.data[start..start + len * C];
                if interpolation == Interpolation::Bilinear {
                    let buffers = (&mut xs, &mut ys, &mut xf, &mut yf);
                    sampler.bilinear_segment::<C>(&mut positions, (v, u0), buffers, out);
                    continue;
                }
                let (px, py) = positions.segment(v, u0, &mut xs[..len], &mut ys[..len]);
                let pixels = out.chunks_exact_mut(C).zip(px).zip(py);
                pixels.for_each(|((p, &x), &y)| sampler.nearest(x, y, p));
            }
        }
    }
}

/// A segment's buffers of float and fixed-point positions (x, y).
type Buffers<'b> = (
    &'b mut [f32; SEGMENT],
    &'b mut [f32; SEGMENT],
    &'b mut [u32; SEGMENT],
    &'b mut [u32; SEGMENT],
);

/// Reads source pixels with the border rule.
struct Sampler<'a, S> {
    src: &'a ImageRef<'a, S>,
    border: Border<S>,
    channels: usize,
    /// `width - 1` and `height - 1` (at most [`FAST_PATH_LIMIT`]): positions below them have
    /// all four neighbours inside and take the fixed-point fast path.
    last_x: f32,
    last_y: f32,
    /// The same as integers.
    last: (u32, u32),
}

impl<'a, S: Sample> Sampler<'a, S> {
    fn new(src: &'a ImageRef<'a, S>, border: Border<S>) -> Self {
        Sampler {
            src,
            border,
            channels: src.channels as usize,
            last_x: (src.width - 1).min(FAST_PATH_LIMIT) as f32,
            last_y: (src.height - 1).min(FAST_PATH_LIMIT) as f32,
            last: (
                (src.width - 1).min(FAST_PATH_LIMIT),
                (src.height - 1).min(FAST_PATH_LIMIT),
            ),
        }
    }

    /// The pixel at integer position `(x, y)` (any, inside or not), or `None` for the
    /// constant border.
    #[inline(always)]
    fn pixel(&self, x: i64, y: i64) -> Option<&'a [S]> {
        let (w, h) = (i64::from(self.src.width), i64::from(self.src.height));
        let (x, y) = match self.border {
            _ if (0..w).contains(&x) && (0..h).contains(&y) => (x, y),
            Border::Replicate => (x.clamp(0, w - 1), y.clamp(0, h - 1)),
            Border::Constant(_) => return None,
        };
        let start = y as usize * self.src.stride + x as usize * self.channels;
        Some(&self.src.data[start..start + self.channels])
    }

    fn fill_border(&self, out: &mut [S]) {
        let value = match self.border {
            Border::Constant(v) => v,
            Border::Replicate => S::default(),
        };
        out.fill(value);
    }

    #[inline(always)]
    fn nearest(&self, x: f32, y: f32, out: &mut [S]) {
        if !(x.is_finite() && y.is_finite()) {
            return self.fill_border(out);
        }
        // Ties to even, as OpenCV rounds map positions.
        let (xi, yi) = (
            Real::round_ties_even(x) as i64,
            Real::round_ties_even(y) as i64,
        );
        match self.pixel(xi, yi) {
            Some(p) => out.copy_from_slice(p),
            None => self.fill_border(out),
        }
    }

    /// The bilinear samples of destination pixels `u0..` of row `v` into `out` (a segment
    /// of at most [`SEGMENT`] pixels): as many as the vectorized blends take straight from
    /// the source's own form ([`SourcePositions::direct`]), or else as floats; the rest
    /// (all of them where there are no vectorized blends, and otherwise the pixels past
    /// the image's last rows that the blends decline, which they would decline again) one
    /// at a time, from fixed-point positions where all are inside.
    #[inline(always)]
    fn bilinear_segment<const C: usize>(
        &self,
        positions: &mut impl SourcePositions,
        (v, u0): (usize, usize),
        (xs, ys, xf, yf): Buffers<'_>,
        out: &mut [S],
    ) {
        let (data, stride) = (self.src.data, self.src.stride);
        let len = out.len() / C;
        let direct = positions.direct(v, u0, len, self.last);
        // A source whose own form was declined declines as floats too (the same positions).
        let tried = direct.is_some();
        let done = direct.map_or(0, |direct| {
            runs::blend_run::<S, C>(data, stride, direct, out)
        });
        let (u0, len, out) = (u0 + done, len - done, &mut out[done * C..]);
        if len == 0 {
            return;
        }
        if positions.fixed_inside(v, u0, &mut xf[..len], &mut yf[..len], self.last) {
            return self.blend_fixed_segment::<C>((&xf[..len], &yf[..len]), out);
        }
        let (px, py) = positions.segment(v, u0, &mut xs[..len], &mut ys[..len]);
        let done = match tried {
            false => {
                runs::blend_run::<S, C>(data, stride, Positions::Float(px, py, self.last), out)
            }
            true => 0,
        };
        let (px, py, out) = (&px[done..], &py[done..], &mut out[done * C..]);
        if self.all_inside(px, py) {
            self.bilinear_inside::<C>((px, py), (xf, yf), out);
        } else {
            let pixels = out.chunks_exact_mut(C).zip(px).zip(py);
            pixels.for_each(|((p, &x), &y)| self.bilinear::<C>(x, y, p));
        }
    }

    /// Whether every position has all four neighbours inside (false for NaN), so that the
    /// whole segment takes [`Sampler::bilinear_inside`]. Branch-free, so that it vectorizes.
    #[inline(always)]
    fn all_inside(&self, xs: &[f32], ys: &[f32]) -> bool {
        positions_inside(xs, ys, (self.last_x, self.last_y))
    }

    /// Bilinear samples of positions that all have their four neighbours inside: the
    /// fixed-point positions of the segment first (vectorized), then the blends.
    #[inline(always)]
    fn bilinear_inside<const C: usize>(
        &self,
        (xs, ys): (&[f32], &[f32]),
        (xf, yf): (&mut [u32; SEGMENT], &mut [u32; SEGMENT]),
        out: &mut [S],
    ) {
        let len = xs.len().min(ys.len()).min(SEGMENT);
        fixed_positions(xs, &mut xf[..]);
        fixed_positions(ys, &mut yf[..]);
        for (i, px) in out.chunks_exact_mut(C).take(len).enumerate() {
            self.blend_fixed_at::<C>((xf[i], yf[i]), (xs[i], ys[i]), px);
        }
    }

    /// The bilinear blends of fixed-point positions that all have their four neighbours
    /// inside; `f32` samples take their fractions from the fixed point, exactly the float
    /// position's (a fixed-point map's fractions are multiples of 1/32).
    #[inline(always)]
    fn blend_fixed_segment<const C: usize>(&self, (xf, yf): (&[u32], &[u32]), out: &mut [S]) {
        const ONE: f32 = 1.0 / WEIGHT_ONE as f32;
        for ((px, &x), &y) in out.chunks_exact_mut(C).zip(xf).zip(yf) {
            let exact = (
                (x & (WEIGHT_ONE - 1)) as f32 * ONE,
                (y & (WEIGHT_ONE - 1)) as f32 * ONE,
            );
            self.blend_fixed_with::<C>((x, y), exact, px);
        }
    }

    /// The bilinear blend at fixed-point position `(xf, yf)` (see [`to_fixed`]) of `(x, y)`,
    /// whose four neighbours are inside.
    #[inline(always)]
    fn blend_fixed_at<const C: usize>(
        &self,
        (xf, yf): (u32, u32),
        (x, y): (f32, f32),
        out: &mut [S],
    ) {
        let (xi, yi) = (xf >> WEIGHT_BITS, yf >> WEIGHT_BITS);
        let exact = (x - xi as f32, y - yi as f32);
        self.blend_fixed_with::<C>((xf, yf), exact, out);
    }

    /// [`Sampler::blend_fixed_at`] with the exact fractions given (for `f32` samples).
    #[inline(always)]
    fn blend_fixed_with<const C: usize>(
        &self,
        (xf, yf): (u32, u32),
        exact: (f32, f32),
        out: &mut [S],
    ) {
        let (xi, yi) = ((xf >> WEIGHT_BITS) as usize, (yf >> WEIGHT_BITS) as usize);
        let w = (xf & (WEIGHT_ONE - 1), yf & (WEIGHT_ONE - 1));
        let stride = self.src.stride;
        let base = yi * stride + xi * C;
        // One bounds check for the 2×2 neighbourhood (and one sample past it where the
        // image has it, for `Sample::blend_pixel`); the offsets below stay inside it.
        let data = self.src.data;
        let window = &data[base..(base + stride + 2 * C + 1).min(data.len())];
        let (top, bottom) = window.split_at(stride);
        S::blend_pixel::<C>(top, bottom, w, exact, &mut out[..C]);
    }

    #[inline(always)]
    fn bilinear<const C: usize>(&self, x: f32, y: f32, out: &mut [S]) {
        // Fast path: all four neighbours inside (comparisons are false for NaN).
        if x >= 0.0 && y >= 0.0 && x < self.last_x && y < self.last_y {
            return self.blend_fixed_at::<C>((to_fixed(x), to_fixed(y)), (x, y), out);
        }
        self.bilinear_at_border(x, y, out);
    }

    #[inline(never)]
    fn bilinear_at_border(&self, x: f32, y: f32, out: &mut [S]) {
        if !(x.is_finite() && y.is_finite()) {
            return self.fill_border(out);
        }
        let (x0, y0) = (Real::floor(x), Real::floor(y));
        let (ax, ay) = (x - x0, y - y0);
        let (xi, yi) = (x0 as i64, y0 as i64);
        let constant = match self.border {
            Border::Constant(v) => v.to_f32(),
            Border::Replicate => 0.0,
        };
        let corners = [
            self.pixel(xi, yi),
            self.pixel(xi + 1, yi),
            self.pixel(xi, yi + 1),
            self.pixel(xi + 1, yi + 1),
        ];
        if corners.iter().all(Option::is_none) {
            return self.fill_border(out);
        }
        let weights = [
            (1.0 - ax) * (1.0 - ay),
            ax * (1.0 - ay),
            (1.0 - ax) * ay,
            ax * ay,
        ];
        for (c, o) in out.iter_mut().enumerate() {
            let mut value = 0.0;
            for (corner, w) in corners.iter().zip(weights) {
                value += w * corner.map_or(constant, |p| p[c].to_f32());
            }
            *o = S::from_f32(value);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fixed_positions_are_the_floor_or_one_unit_below_it() {
        let limit = FAST_PATH_LIMIT as f32;
        let mut values = [
            0.0f32,
            1.0,
            0.5,
            1e-30,
            3.999_999_8,
            1919.0,
            1918.999,
            limit - 1.0,
        ];
        values.sort_by(f32::total_cmp);
        for &v in &values {
            let exact = (f64::from(v) * f64::from(WEIGHT_ONE)).floor();
            let got = f64::from(to_fixed(v));
            assert!(
                got <= exact && got >= exact - 1.0,
                "{v}: {got} vs floor {exact}"
            );
        }
        // Off the integers it is the floor exactly.
        let v = 12.345_678f32;
        assert_eq!(
            f64::from(to_fixed(v)),
            (f64::from(v) * f64::from(WEIGHT_ONE)).floor()
        );
    }

    #[test]
    fn checked_views_refuse_what_does_not_fit() {
        let mut data = [0u8; 30];
        assert!(ImageRef::new(&data, 3, 3, 10, 3).is_ok());
        assert!(matches!(
            ImageRef::new(&data[..28], 3, 3, 10, 3),
            Err(Error::BufferTooSmall { needed: 29, .. })
        ));
        assert!(matches!(
            ImageMut::new(&mut data, 0, 3, 10, 3),
            Err(Error::InvalidArgument { .. })
        ));
        assert!(matches!(
            ImageMut::new(&mut data, 4, 3, 10, 3),
            Err(Error::InvalidArgument { name: "stride", .. })
        ));
    }

    #[test]
    fn both_fixed_point_conversions_agree_to_the_bit() {
        let limit = FAST_PATH_LIMIT as f32;
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut values = vec![
            0.0f32,
            0.5,
            1.0,
            1.5,
            3.0,
            1e-30,
            limit - 1.0,
            limit.next_down(),
        ];
        // Integers and half-integers (the ties), steps of 1/2048 around them, and randoms.
        for k in 0..4096u32 {
            let base = k as f32 * 0.5;
            values.extend([base, base + 1.0 / 2048.0, (base - 1.0 / 2048.0).max(0.0)]);
        }
        for _ in 0..100_000 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            values.push((state >> 40) as f32 / (1u64 << 24) as f32 * limit);
        }
        for v in &values {
            assert_eq!(to_fixed_f64(*v), to_fixed_f32(*v), "{v}");
        }
        // The segment loop (its AVX2 copy on CPUs that have AVX2) gives the same values,
        // and tells inside from outside as the comparisons do.
        for chunk in values.chunks(SEGMENT) {
            let mut fixed = [0u32; SEGMENT];
            fixed_positions(chunk, &mut fixed);
            for (v, f) in chunk.iter().zip(fixed) {
                assert_eq!(f, to_fixed(*v), "{v}");
            }
            let inside = chunk.iter().all(|&v| v >= 0.0 && v < limit);
            assert_eq!(positions_inside(chunk, chunk, (limit, limit)), inside);
        }
        let mut outside = values[..SEGMENT].to_vec();
        outside[7] = f32::NAN;
        assert!(!positions_inside(
            &outside,
            &values[..SEGMENT],
            (limit, limit)
        ));
        outside[7] = -0.5;
        assert!(!positions_inside(
            &values[..SEGMENT],
            &outside,
            (limit, limit)
        ));
    }
}
