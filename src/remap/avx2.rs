//! The bilinear blend of eight 8-bit pixels of one, three or four channels at once, in AVX2
//! registers: x86-64 with `std`, chosen at run time when the CPU has AVX2. The crate's one
//! module with `unsafe`, for the intrinsics and the unaligned loads.
//!
//! Per pixel it is exactly the arithmetic of one pixel at a time, so the bytes are the same:
//! for three or four channels `sse2::blend4`'s (the 16-bit multiply-adds with 2¹¹ weights,
//! the horizontal sums rounded to 2⁷ steps, then the vertical one), for one channel
//! `u8::blend`'s (exact, rounded once). Each pixel's two rows are read as sixteen bytes
//! from its top-left and bottom-left neighbours (the right neighbours follow at `C`), or,
//! for one channel where gathers are fast, gathered four bytes a pixel; the offsets are
//! checked against the image before any is read. Where the CPU has AVX-VNNI (Intel from
//! Alder Lake and Sapphire Rapids, AMD from Zen 5), the colour blends add each
//! multiply-add's rounding term in the same instruction (`vpdpwssd`): the same bytes, and
//! 5-11 % less time for a 1080p RGB or RGBA remap on this project's machine
//! (`benches/README.md`, fourteenth session).
//!
//! The offsets and weights of up to 128 pixels are worked out first, in one vectorized
//! pass straight from the positions as the caller has them (a float map's or a mesh's
//! positions, OpenCV's fixed-point entries, or fixed-point positions), which also checks
//! that every one is inside; the largest offset is checked against the image once, and the
//! blends read the arrays. Against computing, checking and extracting the offsets per
//! eight pixels, the arrays took 14-31 % off the 1080p remaps (`benches/README.md`, tenth
//! session); converting in the same pass, rather than in passes of their own before it,
//! took another 4-7 % off the fixed-point maps (thirteenth session).
//!
//! Pixels k and k + 4 share a register, one in each 128-bit half, so that after the loads
//! every shuffle stays within the halves: Intel's cores run the shuffles that cross them on
//! one port only (no hardware counters on our VM confirm that this was the limit). Against
//! an earlier form that gathered pixel k into 32-bit lane k across the halves, this one
//! (with the prefetch below) takes 9-19 % less time for three and four channels on a float
//! map in the L2 cache and 15-19 % at 1080p (`benches/README.md`, eighth session).

use std::arch::x86_64::{
    __m128i, __m256, __m256i, _mm256_add_epi32, _mm256_add_ps, _mm256_and_ps, _mm256_and_si256,
    _mm256_blend_epi16, _mm256_castps_si256, _mm256_castsi128_si256, _mm256_castsi256_si128,
    _mm256_cmp_ps, _mm256_cmpgt_epi32, _mm256_cvtepi32_ps, _mm256_cvtepu16_epi32,
    _mm256_cvtps_epi32, _mm256_extracti128_si256, _mm256_i32gather_epi32, _mm256_inserti128_si256,
    _mm256_loadu_ps, _mm256_loadu_si256, _mm256_madd_epi16, _mm256_max_epu32, _mm256_movemask_epi8,
    _mm256_mul_ps, _mm256_mullo_epi32, _mm256_or_si256, _mm256_packus_epi16, _mm256_packus_epi32,
    _mm256_permutevar8x32_epi32, _mm256_set1_epi32, _mm256_set1_ps, _mm256_setr_epi32,
    _mm256_setzero_ps, _mm256_setzero_si256, _mm256_shuffle_epi32, _mm256_shuffle_epi8,
    _mm256_slli_epi32, _mm256_srai_epi32, _mm256_srli_epi32, _mm256_storeu_si256, _mm256_sub_epi32,
    _mm256_sub_ps, _mm_loadu_si128, _mm_prefetch, _mm_storel_epi64, _mm_storeu_si128, _CMP_GE_OQ,
    _CMP_LT_OQ, _MM_HINT_T0,
};

use std::mem::MaybeUninit;

use super::{Lines, Positions, WEIGHT_BITS, WEIGHT_ONE};

/// Pixels per call.
pub(super) const LANES: usize = 8;

/// The bytes read from each pixel's offset and from a stride below it (its left and right
/// neighbours are in the first `2 · C`).
const READ_BYTES: usize = 16;

/// How many pixels ahead of the blends their source rows are prefetched. A barrel map's
/// positions cross a source row about every few dozen pixels, and the new rows are misses
/// the hardware prefetchers do not foresee; 64 pixels (eight groups) ahead took 10-15 %
/// off the 1080p remap of three and four channels on this project's machine (16, 32, 48,
/// 64, 96, 128 and 192 tried: 48-96 alike, less and more worse; gray, whose source fits
/// the L2 cache, is unchanged). The two rows below them are prefetched too, for the output
/// rows that follow: with the frame and the map out of the caches (as for a new frame),
/// 10-31 % less time for three and four channels and 9-15 % for gray (fourteenth session,
/// `benches/README.md`), and no slower with them cached.
const PREFETCH_AHEAD: usize = 64;

/// Whether this CPU has AVX2 (detected once by `std`, then a load).
#[inline]
pub(super) fn available() -> bool {
    std::is_x86_feature_detected!("avx2")
}

/// Blends the first pixels of a run at `positions` of an 8-bit image of `C` (1, 3 or 4)
/// channels, rows `stride` bytes apart, into `out` (`C` bytes each), eight at a time, as
/// long as their reads stay inside `data` and their chunk's positions inside the image;
/// returns how many it blended (a multiple of eight: the caller takes the rest another
/// way). 0 where the CPU lacks AVX2 ([`available`]).
#[inline]
pub(super) fn blend_run<const C: usize>(
    data: &[u8],
    stride: usize,
    positions: Positions<'_>,
    out: &mut [u8],
) -> usize {
    if !(C == 1 || C == 3 || C == 4) || !available() || i32::try_from(data.len()).is_err() {
        return 0;
    }
    // With AVX-VNNI, the colour blends use it ([`madd_add`]).
    // SAFETY: AVX2 is available (checked above), and AVX-VNNI where it is asked for; `run`
    // reads `data` only at offsets it has checked against `data.len()`, the positions only
    // within their slices, and writes `out` only within its length.
    unsafe {
        if C == 1 && gathers_are_fast() {
            run::<C, true, false>(data, stride, positions, out)
        } else if C != 1 && dot_available() {
            run::<C, false, true>(data, stride, positions, out)
        } else {
            run::<C, false, false>(data, stride, positions, out)
        }
    }
}

/// Whether this CPU has AVX-VNNI's 256-bit dot products (detected once by `std`).
#[inline]
fn dot_available() -> bool {
    std::is_x86_feature_detected!("avxvnni")
}

/// Whether this machine's AVX2 gathers run at full speed: where Linux says the CPU is
/// not affected by Gather Data Sampling, or is but runs without its microcode mitigation
/// (which makes every gather several times slower, on Intel's cores from Skylake to Tiger
/// Lake). Read once; elsewhere, or where the kernel does not say, the blends load rows
/// instead. One channel gathers its pixels' neighbours where this holds: 13-16 % less time
/// for a 1080p gray remap on this project's machine (`benches/README.md`); three and four
/// channels were slower with gathers and always load.
fn gathers_are_fast() -> bool {
    static FAST: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *FAST.get_or_init(|| {
        let path = "/sys/devices/system/cpu/vulnerabilities/gather_data_sampling";
        std::fs::read_to_string(path)
            .is_ok_and(|state| state.starts_with("Not affected") || state.starts_with("Vulnerable"))
    })
}

/// Pixels whose source offsets and weights [`run`] works out at once, before blending them.
const CHUNK: usize = 128;

/// A chunk's source offsets (each pixel's top-left neighbour, in 32-bit arithmetic as
/// the loads use it) and weights ((2¹¹ − w, w) as the 16-bit pair of a 32-bit lane, for x
/// and y), worked out before its blends. Left uninitialized (zeroing the three arrays for
/// every call cost more than the blends gained), and read only where [`prepare`] wrote.
struct Chunk {
    offsets: [MaybeUninit<u32>; CHUNK],
    wx: [MaybeUninit<u32>; CHUNK],
    wy: [MaybeUninit<u32>; CHUNK],
}

/// The first `len` values of one of [`Chunk`]'s arrays.
///
/// # Safety
/// [`prepare`] must have written them.
#[inline]
unsafe fn written(values: &[MaybeUninit<u32>; CHUNK], len: usize) -> &[u32] {
    // SAFETY: `MaybeUninit<u32>` has `u32`'s layout, and the first `len ≤ CHUNK` are
    // initialized (the caller's guarantee).
    unsafe { std::slice::from_raw_parts(values.as_ptr().cast::<u32>(), len.min(CHUNK)) }
}

/// [`blend_run`]'s loop: per chunk of [`CHUNK`] pixels, every pixel's offset and weights
/// ([`prepare`]) and the chunk's largest offset checked against `data` once, then eight
/// pixels at a time from them.
///
/// `DOT` sums the colour blends with AVX-VNNI ([`madd_add`]); `GATHER` gathers the gray
/// rows ([`gray8_gathered`]).
///
/// # Safety
/// The CPU must have AVX2, and with `DOT` AVX-VNNI; any arguments are safe otherwise:
/// every read of `data` is at an offset of the chunk, each checked against `data.len()`
/// before the blends of its chunk.
#[target_feature(enable = "avx2")]
unsafe fn run<const C: usize, const GATHER: bool, const DOT: bool>(
    data: &[u8],
    stride: usize,
    positions: Positions<'_>,
    out: &mut [u8],
) -> usize {
    let n = positions.len().min(out.len() / C);
    let Ok(stride32) = u32::try_from(stride) else {
        return 0;
    };
    // The largest offset a group may read from: sixteen bytes there and a stride below.
    let Some(limit) = data.len().checked_sub(stride.saturating_add(READ_BYTES)) else {
        return 0;
    };
    // Where the packed pixels of a result go ([`blend8`]'s halves): for one and three
    // channels, the two halves' pixels brought together in the low 8 · C bytes.
    let order = match C {
        1 => _mm256_setr_epi32(0, 4, 0, 0, 0, 0, 0, 0),
        _ => _mm256_setr_epi32(0, 1, 2, 4, 5, 6, 0, 0),
    };
    let mut chunk = Chunk {
        offsets: [MaybeUninit::uninit(); CHUNK],
        wx: [MaybeUninit::uninit(); CHUNK],
        wy: [MaybeUninit::uninit(); CHUNK],
    };
    let mut i = 0;
    while i + LANES <= n {
        // The chunk's whole groups.
        let full = CHUNK.min(n - i) / LANES * LANES;
        // SAFETY: AVX2 is available; `i + full ≤ n` positions exist.
        let Some(largest) = (unsafe { prepare::<C>(positions, i, full, stride32, &mut chunk) })
        else {
            return i;
        };
        // SAFETY: `prepare` wrote the first `full` of each.
        let (offsets, wx, wy) = unsafe {
            (
                written(&chunk.offsets, full),
                written(&chunk.wx, full),
                written(&chunk.wy, full),
            )
        };
        // The groups before the first offset past the limit (all of them, as a rule).
        let len = if largest as usize <= limit {
            full
        } else {
            offsets
                .iter()
                .position(|&o| o as usize > limit)
                .unwrap_or(full)
                / LANES
                * LANES
        };
        let base = data.as_ptr();
        let groups = offsets[..len]
            .as_chunks::<LANES>()
            .0
            .iter()
            .zip(wx[..len].as_chunks::<LANES>().0)
            .zip(wy[..len].as_chunks::<LANES>().0)
            .zip(out[i * C..(i + len) * C].chunks_exact_mut(LANES * C));
        for (g, (((at, wx), wy), pixels)) in groups.enumerate() {
            // The top and bottom source rows of the pixel `PREFETCH_AHEAD` on, within the
            // chunk, and the two rows below them (which the next output rows read), into
            // the cache (a prefetch reads nothing and cannot fault).
            let ahead = offsets[(g * LANES + PREFETCH_AHEAD).min(len - 1)] as usize;
            _mm_prefetch::<_MM_HINT_T0>(base.wrapping_add(ahead).cast::<i8>());
            _mm_prefetch::<_MM_HINT_T0>(base.wrapping_add(ahead + stride).cast::<i8>());
            _mm_prefetch::<_MM_HINT_T0>(base.wrapping_add(ahead + 2 * stride).cast::<i8>());
            _mm_prefetch::<_MM_HINT_T0>(base.wrapping_add(ahead + 3 * stride).cast::<i8>());
            // SAFETY: every offset of `at` is at most `limit`, so its reads lie in `data`.
            let result = unsafe { blend8::<C, GATHER, DOT>(data, stride, at, wx, wy) };
            // Plain stores of exactly the `8 · C` bytes of the group's pixels (AMD's
            // masked stores are microcoded and slow).
            let to = pixels.as_mut_ptr();
            // SAFETY: `pixels` holds `8 · C` bytes, and each store below writes within
            // them: 8 bytes for one channel, 16 + 8 for three, 32 for four.
            unsafe {
                match C {
                    4 => _mm256_storeu_si256(to.cast::<__m256i>(), result),
                    1 => _mm_storel_epi64(
                        to.cast::<__m128i>(),
                        _mm256_castsi256_si128(_mm256_permutevar8x32_epi32(result, order)),
                    ),
                    _ => {
                        let packed = _mm256_permutevar8x32_epi32(result, order);
                        _mm_storeu_si128(to.cast::<__m128i>(), _mm256_castsi256_si128(packed));
                        _mm_storel_epi64(
                            to.add(16).cast::<__m128i>(),
                            _mm256_extracti128_si256::<1>(packed),
                        );
                    }
                }
            }
        }
        if len < full {
            return i + len;
        }
        i += len;
    }
    i
}

/// The offsets and weights of pixels `first..first + len` (`len` a multiple of eight, at
/// most [`CHUNK`]) into `chunk`, eight at a time; their largest offset, or `None` when one
/// of the positions is outside (for the kinds that say so). One pass over the positions
/// as they come: converted to fixed point in the registers, without an array between.
///
/// # Safety
/// The CPU must have AVX2, and `positions` must hold `first + len` positions.
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn prepare<const C: usize>(
    positions: Positions<'_>,
    first: usize,
    len: usize,
    stride: u32,
    chunk: &mut Chunk,
) -> Option<u32> {
    let len = len.min(CHUNK) / LANES * LANES;
    let mut largest = _mm256_setzero_si256();
    let mut inside = _mm256_set1_epi32(-1);
    let stride = _mm256_set1_epi32(stride as i32);
    let (fraction, one) = (
        _mm256_set1_epi32((WEIGHT_ONE - 1) as i32),
        _mm256_set1_epi32(WEIGHT_ONE as i32),
    );
    // (2¹¹ − w, w) as the 16-bit pair of each 32-bit lane, for `pmaddwd`.
    let pair = |f: __m256i| {
        let w = _mm256_and_si256(f, fraction);
        _mm256_or_si256(_mm256_slli_epi32::<16>(w), _mm256_sub_epi32(one, w))
    };
    // Pixels `j..j + 8` of the chunk at fixed-point positions `(xf, yf)`.
    let mut write = |j: usize, xf: __m256i, yf: __m256i| {
        // The top-left neighbour's offset, in the same wrapping 32-bit arithmetic as the
        // loads' offsets, so that the largest bounds exactly what is read.
        let column = _mm256_srli_epi32::<{ WEIGHT_BITS as i32 }>(xf);
        let column = match C {
            1 => column,
            3 => _mm256_add_epi32(_mm256_slli_epi32::<1>(column), column),
            _ => _mm256_slli_epi32::<2>(column),
        };
        let offset = _mm256_add_epi32(
            _mm256_mullo_epi32(_mm256_srli_epi32::<{ WEIGHT_BITS as i32 }>(yf), stride),
            column,
        );
        largest = _mm256_max_epu32(largest, offset);
        let store = |to: &mut [MaybeUninit<u32>; CHUNK], v: __m256i| {
            // SAFETY: `j + 8 ≤ len ≤ CHUNK`: within the array, written unaligned.
            unsafe { _mm256_storeu_si256(to.as_mut_ptr().add(j).cast::<__m256i>(), v) }
        };
        store(&mut chunk.offsets, offset);
        store(&mut chunk.wx, pair(xf));
        store(&mut chunk.wy, pair(yf));
    };
    // Float positions to fixed point, and whether they are inside `[0, last.0) × [0,
    // last.1)`: the comparisons of `positions_inside` (false for NaN).
    let zero = _mm256_setzero_ps();
    let bounds = |(x, y): (u32, u32)| (_mm256_set1_ps(x as f32), _mm256_set1_ps(y as f32));
    let float = |x: __m256, y: __m256, (last_x, last_y): (__m256, __m256)| {
        let ok = _mm256_and_ps(
            _mm256_and_ps(
                _mm256_cmp_ps::<_CMP_GE_OQ>(x, zero),
                _mm256_cmp_ps::<_CMP_LT_OQ>(x, last_x),
            ),
            _mm256_and_ps(
                _mm256_cmp_ps::<_CMP_GE_OQ>(y, zero),
                _mm256_cmp_ps::<_CMP_LT_OQ>(y, last_y),
            ),
        );
        (to_fixed8(x), to_fixed8(y), _mm256_castps_si256(ok))
    };
    // SAFETY (the loads below): `first + j + 8 ≤ first + len` positions exist, read
    // unaligned.
    match positions {
        Positions::Fixed(xf, yf) => {
            for j in (0..len).step_by(LANES) {
                let at = first + j;
                let (x, y) = unsafe {
                    (
                        _mm256_loadu_si256(xf.as_ptr().add(at).cast::<__m256i>()),
                        _mm256_loadu_si256(yf.as_ptr().add(at).cast::<__m256i>()),
                    )
                };
                write(j, x, y);
            }
        }
        Positions::Float(xs, ys, last) => {
            let last = bounds(last);
            prefetch(xs.as_ptr().wrapping_add(first), len * 4);
            prefetch(ys.as_ptr().wrapping_add(first), len * 4);
            for j in (0..len).step_by(LANES) {
                let at = first + j;
                let (x, y) = unsafe {
                    (
                        _mm256_loadu_ps(xs.as_ptr().add(at)),
                        _mm256_loadu_ps(ys.as_ptr().add(at)),
                    )
                };
                let (xf, yf, ok) = float(x, y, last);
                inside = _mm256_and_si256(inside, ok);
                write(j, xf, yf);
            }
        }
        Positions::Lines(Lines {
            x,
            y,
            step_log2,
            offset,
            last,
            ..
        }) => {
            let last = bounds(last);
            let step = (1usize << step_log2) - 1;
            let lanes = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
            // `start + step·t` of block `k`'s line, with `t` in `t0..t0 + 8`.
            let line = |(starts, steps): (&[f32], &[f32]), k: usize, t: __m256| {
                let (start, step) = (_mm256_set1_ps(starts[k]), _mm256_set1_ps(steps[k]));
                _mm256_add_ps(start, _mm256_mul_ps(step, t))
            };
            for j in (0..len).step_by(LANES) {
                let u = offset + first + j;
                let (k, t0) = (u >> step_log2, u & step);
                let t = _mm256_cvtepi32_ps(_mm256_add_epi32(_mm256_set1_epi32(t0 as i32), lanes));
                let (xf, yf, ok) = float(line(x, k, t), line(y, k, t), last);
                inside = _mm256_and_si256(inside, ok);
                write(j, xf, yf);
            }
        }
        Positions::OpenCv(xy, frac, (last_x, last_y)) => {
            const SHIFT: i32 = (WEIGHT_BITS - crate::maps::FIXED_BITS) as i32;
            let five = _mm256_set1_epi32(31);
            // `0 ≤ v < last` in signed 32-bit lanes (`last` is below 2²⁰).
            let below = |v: __m256i, last: __m256i| {
                _mm256_and_si256(
                    _mm256_cmpgt_epi32(v, _mm256_set1_epi32(-1)),
                    _mm256_cmpgt_epi32(last, v),
                )
            };
            let (last_x, last_y) = (
                _mm256_set1_epi32(last_x as i32),
                _mm256_set1_epi32(last_y as i32),
            );
            prefetch(xy.as_ptr().wrapping_add(2 * first), len * 4);
            prefetch(frac.as_ptr().wrapping_add(first), len * 2);
            for j in (0..len).step_by(LANES) {
                let at = first + j;
                // Eight (x, y) pairs and eight fractions.
                let (pairs, f) = unsafe {
                    (
                        _mm256_loadu_si256(xy.as_ptr().add(2 * at).cast::<__m256i>()),
                        _mm256_cvtepu16_epi32(_mm_loadu_si128(frac.as_ptr().add(at).cast())),
                    )
                };
                // The integer parts, sign-extended from the low and the high 16 bits.
                let ix = _mm256_srai_epi32::<16>(_mm256_slli_epi32::<16>(pairs));
                let iy = _mm256_srai_epi32::<16>(pairs);
                let ok = _mm256_and_si256(below(ix, last_x), below(iy, last_y));
                inside = _mm256_and_si256(inside, ok);
                let fx = _mm256_slli_epi32::<SHIFT>(_mm256_and_si256(f, five));
                let fy =
                    _mm256_slli_epi32::<SHIFT>(_mm256_and_si256(_mm256_srli_epi32::<5>(f), five));
                write(
                    j,
                    _mm256_or_si256(_mm256_slli_epi32::<{ WEIGHT_BITS as i32 }>(ix), fx),
                    _mm256_or_si256(_mm256_slli_epi32::<{ WEIGHT_BITS as i32 }>(iy), fy),
                );
            }
        }
    }
    if _mm256_movemask_epi8(inside) != -1 {
        return None;
    }
    let mut lanes = [0u32; LANES];
    // SAFETY: `lanes` is 32 bytes, written unaligned.
    unsafe { _mm256_storeu_si256(lanes.as_mut_ptr().cast::<__m256i>(), largest) };
    lanes.into_iter().max()
}

/// Asks for the cache lines of the `bytes` at `at` and of as many after them: a map's
/// entries for the chunk about to be converted and for the next one. The loads of the
/// conversion come between enough arithmetic that, without it, fewer of the map's misses
/// were in flight at once than in a loop of loads alone.
#[inline]
#[target_feature(enable = "avx2")]
fn prefetch<T>(at: *const T, bytes: usize) {
    let at = at.cast::<i8>();
    for line in (0..2 * bytes).step_by(64) {
        // A prefetch reads nothing and cannot fault, wherever it points.
        _mm_prefetch::<_MM_HINT_T0>(at.wrapping_add(line));
    }
}

/// `super::to_fixed` of eight positions in `[0, FAST_PATH_LIMIT)` (others give values
/// that the caller does not use): `round_ties_even(t − 1/2)` for `t = v·2¹¹`, in `f32`
/// and one conversion (the rounding mode is always to nearest, ties to even). `t` is exact
/// (a power-of-two scale), and so is `t − 1/2` below 2²³; above, where the subtraction
/// rounds too, the two roundings still give `to_fixed`'s value (every `f32` in `[0, 2²⁰)`
/// checked against `super::to_fixed_f32`, 2026-12-21).
#[inline]
#[target_feature(enable = "avx2")]
fn to_fixed8(v: __m256) -> __m256i {
    let t = _mm256_mul_ps(v, _mm256_set1_ps(WEIGHT_ONE as f32));
    _mm256_cvtps_epi32(_mm256_sub_ps(t, _mm256_set1_ps(0.5)))
}

/// A shuffle index that gives a zero byte.
const ZERO: i8 = -128;

/// `pshufb` indices, the same for both 128-bit halves: byte `j` of a half takes byte
/// `index(j)` of it ([`ZERO`] for zero), written out at compile time.
type Shuffle = [i8; 32];

/// Four bytes a pixel to `c` (1 or 3), within each half.
const fn pack(c: i8) -> Shuffle {
    let mut out = [ZERO; 32];
    let mut j = 0;
    while j < 32 {
        let k = (j % 16) as i8;
        if k < 4 * c {
            out[j] = (k / c) * 4 + k % c;
        }
        j += 1;
    }
    out
}

/// [`pack`] for one and three channels.
const PACK1: Shuffle = pack(1);
const PACK3: Shuffle = pack(3);

/// For pixel `k` (0-3) of a half, the first two bytes of its row into the 16-bit pair
/// (left, right) of 32-bit lane `k`, in both halves (one channel).
const fn gather(k: i8) -> Shuffle {
    let mut out = [ZERO; 32];
    out[4 * k as usize] = 0;
    out[4 * k as usize + 2] = 1;
    out[16 + 4 * k as usize] = 0;
    out[16 + 4 * k as usize + 2] = 1;
    out
}
/// The first two bytes of each 32-bit lane zero-extended to its two 16-bit halves (a
/// gathered gray pixel's left and right neighbours).
const WIDEN1: Shuffle = {
    let mut out = [ZERO; 32];
    let mut j = 0;
    while j < 32 {
        out[j] = (j % 16 / 4 * 4 + j % 4 / 2) as i8;
        out[j + 1] = ZERO;
        j += 2;
    }
    out
};

/// [`gather`] for pixels 0-3.
const GATHER: [Shuffle; 4] = [gather(0), gather(1), gather(2), gather(3)];

/// Blends eight pixels whose top-left neighbours are at offsets `at`, with weights `wx`
/// and `wy` (each pixel's (2¹¹ − w, w) pair, see [`prepare`]). For one or three channels
/// the result holds pixels 0-3 packed in bytes 0..4·C and pixels 4-7 in bytes 16..16 +
/// 4·C; for four, pixel k in bytes 4k..4k + 4. One channel takes the arithmetic of
/// `u8::blend` (exact, rounded once, in 32-bit products), three and four that of
/// `sse2::blend4`, as one pixel at a time does.
///
/// # Safety
/// The CPU must have AVX2, and with `DOT` AVX-VNNI; `data` must hold `READ_BYTES` bytes at
/// every offset of `at` and a stride below it. The blends are right when the offsets and
/// weights are those of the positions and the positions have their four neighbours inside
/// the image.
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn blend8<const C: usize, const GATHER: bool, const DOT: bool>(
    data: &[u8],
    stride: usize,
    at: &[u32; LANES],
    wx: &[u32; LANES],
    wy: &[u32; LANES],
) -> __m256i {
    // SAFETY: the loads go through `loadu` of arrays of 32 bytes.
    let (wx, wy) = unsafe {
        (
            _mm256_loadu_si256(wx.as_ptr().cast::<__m256i>()),
            _mm256_loadu_si256(wy.as_ptr().cast::<__m256i>()),
        )
    };
    // SAFETY: the caller guarantees the reads at each offset and a stride below it.
    let row = |at: usize| unsafe { _mm_loadu_si128(data.as_ptr().add(at).cast::<__m128i>()) };
    if C == 1 {
        // 2¹¹ − wy and wy in 32-bit lanes, from the pair.
        let low = _mm256_and_si256(wy, _mm256_set1_epi32(0xffff));
        let wy = (low, _mm256_srli_epi32::<16>(wy));
        // SAFETY: AVX2 is enabled here, as `gray8` and `gray8_gathered` need; the reads
        // are the caller's.
        return unsafe {
            if GATHER {
                gray8_gathered(data, at, stride, wx, wy)
            } else {
                gray8(row, at, stride, wx, wy)
            }
        };
    }
    // SAFETY: as for `gray8`, and the caller's for `DOT`.
    unsafe { colour8::<C, DOT>(row, at, stride, wx, wy) }
}

/// [`blend8`] for one channel, from `row(offset)`, the 16 bytes at `offset` (a pixel's
/// left neighbour, its right one next): `u8::blend`'s arithmetic (the horizontal lerps
/// exact, below 2¹⁹; the vertical one in 32-bit products, below 2³⁰; rounded once). Pixels
/// k and k + 4 share a register for their loads, and a byte shuffle per register takes
/// their two neighbours into 32-bit lane k of each half, where `wx` (each pixel's (2¹¹ − wx,
/// wx) pair) and `wy` (2¹¹ − wy and wy in 32-bit lanes) have them.
///
/// # Safety
/// The CPU must have AVX2 (`row` is safe to call at `at[k]` and `at[k] + stride`).
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn gray8(
    row: impl Fn(usize) -> __m128i,
    at: &[u32; LANES],
    stride: usize,
    wx: __m256i,
    (wy_left, wy_right): (__m256i, __m256i),
) -> __m256i {
    // The (left, right) pairs of every pixel's row `below` its offset, pixel k in lane k.
    let pairs = |below: usize| {
        let two = |k: usize| {
            let (low, high) = (at[k] as usize + below, at[k + 4] as usize + below);
            let both = _mm256_inserti128_si256::<1>(_mm256_castsi128_si256(row(low)), row(high));
            _mm256_shuffle_epi8(both, load(&GATHER[k]))
        };
        _mm256_or_si256(
            _mm256_or_si256(two(0), two(1)),
            _mm256_or_si256(two(2), two(3)),
        )
    };
    gray_pairs8((pairs(0), pairs(stride)), wx, (wy_left, wy_right))
}

/// [`gray8`] with each pixel's two rows gathered: four bytes at every offset and a stride
/// below it, whose first two are the pixel's left and right neighbours.
///
/// # Safety
/// The CPU must have AVX2, and `data` must hold four bytes at every offset of `at` and a
/// stride below it (below 2³¹, as `blend_run` checks).
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn gray8_gathered(
    data: &[u8],
    at: &[u32; LANES],
    stride: usize,
    wx: __m256i,
    wy: (__m256i, __m256i),
) -> __m256i {
    // SAFETY: `at` is 32 bytes, read unaligned; the gathers read four bytes at each
    // offset (below 2³¹, so positive as `i32`) from the image and from a stride below it.
    let rows = unsafe {
        let offsets = _mm256_loadu_si256(at.as_ptr().cast::<__m256i>());
        let top = data.as_ptr();
        (
            _mm256_i32gather_epi32::<1>(top.cast::<i32>(), offsets),
            _mm256_i32gather_epi32::<1>(top.add(stride).cast::<i32>(), offsets),
        )
    };
    let widen = load(&WIDEN1);
    let pairs = (
        _mm256_shuffle_epi8(rows.0, widen),
        _mm256_shuffle_epi8(rows.1, widen),
    );
    gray_pairs8(pairs, wx, wy)
}

/// The gray blend of eight pixels from their (left, right) 16-bit pairs, pixel k in lane k,
/// of the top and bottom rows: `u8::blend`'s arithmetic (the horizontal lerps exact, below
/// 2¹⁹; the vertical one in 32-bit products, below 2³⁰; rounded once), packed as
/// [`blend8`] says.
#[inline]
#[target_feature(enable = "avx2")]
fn gray_pairs8(
    (top, bottom): (__m256i, __m256i),
    wx: __m256i,
    (wy_left, wy_right): (__m256i, __m256i),
) -> __m256i {
    let upper = _mm256_madd_epi16(top, wx);
    let lower = _mm256_madd_epi16(bottom, wx);
    let sum = _mm256_add_epi32(
        _mm256_mullo_epi32(upper, wy_left),
        _mm256_mullo_epi32(lower, wy_right),
    );
    let round = _mm256_set1_epi32(1 << (2 * WEIGHT_BITS - 1));
    let value = _mm256_srli_epi32::<{ 2 * WEIGHT_BITS as i32 }>(_mm256_add_epi32(sum, round));
    _mm256_shuffle_epi8(value, load(&PACK1))
}

/// `pshufb` indices that spread the first `2 · C` bytes of a pixel's row (its left
/// neighbour at 0, its right one at `C`) into the 16-bit pairs (left, right) of channels
/// 0-3, one per 32-bit lane, in both 128-bit halves; a fourth channel of three is zero.
const fn spread(c: i8) -> Shuffle {
    let mut out = [ZERO; 32];
    let mut j = 0;
    while j < 32 {
        let k = (j % 16) as i8;
        let (channel, right) = (k / 4, (k % 4) / 2 == 1);
        if k % 2 == 0 && channel < c {
            out[j] = channel + if right { c } else { 0 };
        }
        j += 1;
    }
    out
}
const SPREAD3: Shuffle = spread(3);
const SPREAD4: Shuffle = spread(4);

/// `acc + pmaddwd(a, b)`: with `DOT`, in one AVX-VNNI `vpdpwssd`, which adds the pair
/// products to the accumulator in the same step (the same lanes, since the sums here stay
/// far from 2³¹, where the two would differ).
///
/// # Safety
/// With `DOT`, the CPU must have AVX-VNNI ([`dot_available`]).
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn madd_add<const DOT: bool>(acc: __m256i, a: __m256i, b: __m256i) -> __m256i {
    if !DOT {
        return _mm256_add_epi32(_mm256_madd_epi16(a, b), acc);
    }
    let mut acc = acc;
    // SAFETY: the caller guarantees AVX-VNNI; the instruction reads and writes only these
    // registers (no memory, stack or flags). Written out because the intrinsic would need
    // `avxvnni` enabled on every function it is inlined through.
    unsafe {
        std::arch::asm!(
            "{{vex}} vpdpwssd {acc}, {a}, {b}",
            acc = inout(ymm_reg) acc,
            a = in(ymm_reg) a,
            b = in(ymm_reg) b,
            options(pure, nomem, nostack, preserves_flags),
        );
    }
    acc
}

/// A `pshufb` pattern as a register.
#[inline]
#[target_feature(enable = "avx2")]
fn load(indices: &Shuffle) -> __m256i {
    // SAFETY: `indices` is 32 bytes, read unaligned.
    unsafe { _mm256_loadu_si256(indices.as_ptr().cast::<__m256i>()) }
}

/// [`blend8`] for three or four channels, from `row(offset)`, the 16 bytes at `offset` (a
/// pixel's left neighbour, its right one at `C`): `sse2::blend4`'s arithmetic, with all
/// channels of a pixel in one half of a register. Pixels k and k + 4 share a register, k
/// in the low half, so that every step but the loads and the final packing stays within
/// the halves (Intel runs the lane-crossing shuffles on one port only):
/// - their top rows (and, in another register, their bottom rows) are spread into 16-bit
///   (left, right) pairs per channel and take their horizontal weights in one `pmaddwd`,
///   rounded to 2⁷ steps;
/// - each top and bottom are paired per channel, in one word blend, for the vertical
///   `pmaddwd`.
///
/// `wx` and `wy` hold each pixel's (2¹¹ − w, w) pair. The result is laid out as
/// [`blend8`] says.
///
/// # Safety
/// The CPU must have AVX2, and with `DOT` AVX-VNNI (`row` is safe to call at `at[k]` and
/// `at[k] + stride`).
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn colour8<const C: usize, const DOT: bool>(
    row: impl Fn(usize) -> __m128i,
    at: &[u32; LANES],
    stride: usize,
    wx: __m256i,
    wy: __m256i,
) -> __m256i {
    const NARROW_BITS: i32 = 4;
    const SHIFT: i32 = 2 * WEIGHT_BITS as i32 - NARROW_BITS;
    let spread = load(if C == 3 { &SPREAD3 } else { &SPREAD4 });
    let (narrow_half, half) = (
        _mm256_set1_epi32(1 << (NARROW_BITS - 1)),
        _mm256_set1_epi32(1 << (SHIFT - 1)),
    );
    // Rows at `offset_k` and `offset_{k+4}` spread and horizontally weighted, with half
    // a 2⁷ step added (below 2¹⁹).
    let lerp = |k: usize, below: usize, w: __m256i| {
        let (low, high) = (at[k] as usize + below, at[k + 4] as usize + below);
        let both = _mm256_inserti128_si256::<1>(_mm256_castsi128_si256(row(low)), row(high));
        // SAFETY: the caller's for `DOT`.
        unsafe { madd_add::<DOT>(narrow_half, _mm256_shuffle_epi8(both, spread), w) }
    };
    // Pixels k and k + 4 (k in 0..4), `wx` and `wy` their weights.
    let two = |k: usize, wx: __m256i, wy: __m256i| {
        // The rounded top sums (below 2¹⁵) in the low 16 bits of each lane, the bottom's in
        // the high 16: shifted there from the unrounded sum, whose low bits the blend drops.
        let top = _mm256_srli_epi32::<NARROW_BITS>(lerp(k, 0, wx));
        let bottom = _mm256_slli_epi32::<{ 16 - NARROW_BITS }>(lerp(k, stride, wx));
        let pairs = _mm256_blend_epi16::<0b1010_1010>(top, bottom);
        // SAFETY: the caller's for `DOT`.
        _mm256_srli_epi32::<SHIFT>(unsafe { madd_add::<DOT>(half, pairs, wy) })
    };
    // Pixel k's weights in every lane of the low half, k + 4's in the high half.
    macro_rules! pixels {
        ($k:expr, $lanes:expr) => {
            two(
                $k,
                _mm256_shuffle_epi32::<$lanes>(wx),
                _mm256_shuffle_epi32::<$lanes>(wy),
            )
        };
    }
    let (v0, v1, v2, v3) = (
        pixels!(0, 0x00),
        pixels!(1, 0x55),
        pixels!(2, 0xaa),
        pixels!(3, 0xff),
    );
    // Values in [0, 255], packed to bytes: pixels 0-3 in the low half, 4-7 in the high.
    let bytes = _mm256_packus_epi16(_mm256_packus_epi32(v0, v1), _mm256_packus_epi32(v2, v3));
    if C == 3 {
        // Four bytes a pixel to three, within each half.
        return _mm256_shuffle_epi8(bytes, load(&PACK3));
    }
    bytes
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::remap::sse2::blend4;
    use crate::remap::Sample;

    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> u64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            self.0
        }
    }

    /// [`blend_run`], with both forms of the gray blend (rows loaded, and gathered), and
    /// both of the colour blends (plain AVX2, and with AVX-VNNI where the CPU has it),
    /// required to agree to the byte and on how many they took.
    fn blend_both<const C: usize>(
        data: &[u8],
        stride: usize,
        positions: Positions<'_>,
        out: &mut [u8],
    ) -> usize {
        let done = blend_run::<C>(data, stride, positions, out);
        let mut other = out.to_vec();
        // SAFETY: the tests run only where AVX2 is available, and the dot products only
        // where AVX-VNNI is.
        let (plain, faster) = unsafe {
            if C == 1 {
                (
                    run::<1, false, false>(data, stride, positions, out),
                    run::<1, true, false>(data, stride, positions, &mut other),
                )
            } else if dot_available() {
                (
                    run::<C, false, false>(data, stride, positions, out),
                    run::<C, false, true>(data, stride, positions, &mut other),
                )
            } else {
                return done;
            }
        };
        assert_eq!((plain, faster), (done, done), "how many");
        assert_eq!(out, &other[..], "gathered or dot products against plain");
        done
    }

    /// Eight at a time are the SSE2 blend's bytes, one at a time, wherever `blend8` takes
    /// them; it declines the groups whose reads would pass the end of the image.
    fn matches_one_at_a_time<const C: usize>() {
        let mut rng = Rng(0x1234_5678_9abc_def1 ^ C as u64);
        let (w, h) = (37usize, 23usize);
        let stride = w * C + (rng.next() % 3) as usize;
        let data: Vec<u8> = (0..stride * (h - 1) + w * C)
            .map(|_| rng.next() as u8)
            .collect();
        let (mut taken, mut declined) = (0, 0);
        for _ in 0..4000 {
            let mut xf = [0u32; LANES];
            let mut yf = [0u32; LANES];
            for k in 0..LANES {
                xf[k] = (rng.next() % ((w as u64 - 1) << WEIGHT_BITS)) as u32;
                yf[k] = (rng.next() % ((h as u64 - 1) << WEIGHT_BITS)) as u32;
            }
            let mut out = [0u8; 32];
            if blend_both::<C>(&data, stride, Positions::Fixed(&xf, &yf), &mut out) == 0 {
                declined += 1;
                let largest = (0..LANES)
                    .map(|k| {
                        (yf[k] >> WEIGHT_BITS) as usize * stride
                            + (xf[k] >> WEIGHT_BITS) as usize * C
                    })
                    .max()
                    .unwrap_or(0);
                assert!(
                    largest + stride + READ_BYTES > data.len(),
                    "declined a group inside"
                );
                continue;
            }
            taken += 1;
            for k in 0..LANES {
                let at =
                    (yf[k] >> WEIGHT_BITS) as usize * stride + (xf[k] >> WEIGHT_BITS) as usize * C;
                let word = |i: usize| u32::from_le_bytes(data[i..i + 4].try_into().unwrap());
                let weights = (xf[k] & (WEIGHT_ONE - 1), yf[k] & (WEIGHT_ONE - 1));
                let one = if C == 1 {
                    let [a, b, c, d] = [at, at + 1, at + stride, at + stride + 1].map(|i| data[i]);
                    u32::from(<u8 as Sample>::blend(a, b, c, d, weights, (0.0, 0.0)))
                } else {
                    blend4(
                        word(at),
                        word(at + C),
                        word(at + stride),
                        word(at + stride + C),
                        weights,
                    )
                };
                assert_eq!(
                    &out[k * C..k * C + C],
                    &one.to_le_bytes()[..C],
                    "{C} channels, pixel {k}"
                );
            }
        }
        assert!(taken > 3000, "{taken} groups blended, {declined} declined");
    }

    #[test]
    fn eight_at_a_time_are_the_sse2_blends_bytes() {
        if !available() {
            eprintln!("no AVX2 on this CPU: skipped");
            return;
        }
        matches_one_at_a_time::<1>();
        matches_one_at_a_time::<3>();
        matches_one_at_a_time::<4>();
    }

    /// Float positions and OpenCV's entries blend as their fixed-point positions do
    /// (converted as `super::fixed_positions` and `super::opencv_to_fixed` convert them);
    /// a chunk with one position outside is not blended, and the chunks before it are.
    fn converts_as_the_fixed_point_path<const C: usize>() {
        let mut rng = Rng(0x0bad_cafe_1234_5678 ^ C as u64);
        let (w, h) = (41usize, 29usize);
        let stride = w * C + 5;
        // A row more than the image, so that no read passes its end.
        let data: Vec<u8> = (0..stride * (h + 1)).map(|_| rng.next() as u8).collect();
        let last = ((w - 1) as u32, (h - 1) as u32);
        let n = 2 * CHUNK + 3 * LANES;
        for round in 0..40 {
            // Positions over the image, a third of them on integers and half-integers
            // (the fixed-point conversion's ties).
            let coordinate = |rng: &mut Rng, last: u32| {
                let v = (rng.next() % (u64::from(last) << 11)) as f32 / 2048.0;
                if rng.next().is_multiple_of(3) {
                    (v * 2.0).floor() * 0.5
                } else {
                    v
                }
            };
            let xs: Vec<f32> = (0..n).map(|_| coordinate(&mut rng, last.0)).collect();
            let ys: Vec<f32> = (0..n).map(|_| coordinate(&mut rng, last.1)).collect();
            let (mut xf, mut yf) = (vec![0u32; n], vec![0u32; n]);
            crate::remap::fixed_positions(&xs, &mut xf);
            crate::remap::fixed_positions(&ys, &mut yf);
            let mut want = vec![0u8; n * C];
            let full = blend_both::<C>(&data, stride, Positions::Fixed(&xf, &yf), &mut want);
            let mut got = vec![0u8; n * C];
            let done = blend_both::<C>(&data, stride, Positions::Float(&xs, &ys, last), &mut got);
            assert_eq!(full, n / LANES * LANES);
            assert_eq!(
                (done, &got[..done * C]),
                (full, &want[..full * C]),
                "floats"
            );
            // OpenCV's entries: integer pairs and 1/32 fractions.
            let xy: Vec<i16> = (0..n)
                .flat_map(|_| [rng.next() % last.0 as u64, rng.next() % last.1 as u64])
                .map(|v| v as i16)
                .collect();
            let frac: Vec<u16> = (0..n).map(|_| (rng.next() % 1024) as u16).collect();
            let inside = crate::remap::opencv_to_fixed(&xy, &frac, (&mut xf, &mut yf), last);
            assert!(inside);
            let full = blend_both::<C>(&data, stride, Positions::Fixed(&xf, &yf), &mut want);
            let cv = Positions::OpenCv(&xy, &frac, last);
            let done = blend_both::<C>(&data, stride, cv, &mut got);
            assert_eq!(
                (done, &got[..done * C]),
                (full, &want[..full * C]),
                "entries"
            );
            // One position outside in the second chunk: the first chunk only.
            let (mut xs, mut xy) = (xs, xy);
            let at = CHUNK + (round % CHUNK);
            xs[at] = [f32::NAN, -0.25, last.0 as f32, f32::INFINITY][round % 4];
            xy[2 * at + round % 2] = [-1, i16::MIN, i16::MAX, last.0.max(last.1) as i16][round % 4];
            let done = blend_both::<C>(&data, stride, Positions::Float(&xs, &ys, last), &mut got);
            assert_eq!(done, CHUNK, "a float outside, round {round}");
            let cv = Positions::OpenCv(&xy, &frac, last);
            let done = blend_both::<C>(&data, stride, cv, &mut got);
            assert_eq!(done, CHUNK, "an entry outside, round {round}");
        }
    }

    #[test]
    fn float_positions_and_opencv_entries_blend_as_their_fixed_point() {
        if !available() {
            eprintln!("no AVX2 on this CPU: skipped");
            return;
        }
        converts_as_the_fixed_point_path::<1>();
        converts_as_the_fixed_point_path::<3>();
        converts_as_the_fixed_point_path::<4>();
    }

    /// The vectorized conversion is `to_fixed` on every quarter of a fixed-point unit up to
    /// 2¹¹ px (the ties among them), on every `f32` in `[2¹¹, 2¹³)` px (where `t − 1/2`
    /// rounds), and on random positions up to 2²⁰ px.
    #[test]
    fn positions_convert_to_fixed_point_as_one_at_a_time() {
        if !available() {
            return;
        }
        let check = |values: &[f32]| {
            for group in values.as_chunks::<LANES>().0 {
                // SAFETY: AVX2 is available (checked above); `group` holds eight values.
                let fixed = unsafe { to_fixed8(_mm256_loadu_ps(group.as_ptr())) };
                let mut got = [0u32; LANES];
                // SAFETY: `got` is 32 bytes, written unaligned.
                unsafe { _mm256_storeu_si256(got.as_mut_ptr().cast::<__m256i>(), fixed) };
                assert_eq!(got, group.map(super::super::to_fixed_f32), "{group:?}");
            }
        };
        let quarters: Vec<f32> = (0..1u32 << 24).map(|i| i as f32 / 8192.0).collect();
        check(&quarters);
        let rounding: Vec<f32> = (2048f32.to_bits()..8192f32.to_bits())
            .map(f32::from_bits)
            .collect();
        check(&rounding);
        let mut rng = Rng(0x5eed_f00d_0123_4567);
        let limit = u64::from(((1u32 << 20) as f32).to_bits());
        let random: Vec<f32> = (0..1 << 20)
            .map(|_| f32::from_bits((rng.next() % limit) as u32))
            .collect();
        check(&random);
    }

    #[test]
    fn reads_past_the_image_are_declined() {
        if !available() {
            return;
        }
        // The bottom-right pixel of a tightly packed image: eight bytes from it do not fit.
        let (w, h) = (16usize, 4usize);
        let data = vec![7u8; w * 3 * h];
        let last = (
            ((w - 2) as u32) << WEIGHT_BITS,
            ((h - 2) as u32) << WEIGHT_BITS,
        );
        let (xf, yf) = ([last.0; LANES], [last.1; LANES]);
        let mut out = [0u8; 32];
        assert_eq!(
            blend_run::<3>(&data, w * 3, Positions::Fixed(&xf, &yf), &mut out),
            0
        );
        assert_eq!(out, [0u8; 32]);
        // One pixel further up, they do.
        let yf = [last.1 - WEIGHT_ONE; LANES];
        assert_eq!(
            blend_run::<3>(&data, w * 3, Positions::Fixed(&xf, &yf), &mut out),
            LANES
        );
        assert!(out[..24].iter().all(|&v| v == 7));
        // Too short an output, or two channels: declined.
        assert_eq!(
            blend_run::<3>(&data, w * 3, Positions::Fixed(&xf, &yf), &mut out[..23]),
            0
        );
        assert_eq!(
            blend_run::<2>(&data, w * 3, Positions::Fixed(&xf, &yf), &mut out),
            0
        );
        // One channel needs eight bytes too: its last pixels go one at a time.
        let gray = vec![9u8; w * h];
        let (xf, yf) = ([last.0; LANES], [last.1; LANES]);
        assert_eq!(
            blend_run::<1>(&gray, w, Positions::Fixed(&xf, &yf), &mut out),
            0
        );
        let yf = [last.1 - WEIGHT_ONE; LANES];
        assert_eq!(
            blend_run::<1>(&gray, w, Positions::Fixed(&xf, &yf), &mut out),
            LANES
        );
        assert!(out[..8].iter().all(|&v| v == 9));
    }
}
