//! The bilinear blend of eight 8-bit pixels of one, three or four channels at once, in AVX2
//! registers: x86-64 with `std`, chosen at run time when the CPU has AVX2. The crate's one
//! module with `unsafe`, for the intrinsics and the unaligned loads.
//!
//! Per pixel it is exactly the arithmetic of one pixel at a time, in 32-bit lanes of eight
//! pixels at once, so the bytes are the same: for three or four channels `sse2::blend4`'s
//! (the 16-bit multiply-adds with 2¹¹ weights, the horizontal sums rounded to 2⁷ steps,
//! then the vertical one), for one channel `u8::blend`'s (exact, rounded once). Each pixel's two rows are read
//! as eight bytes from its top-left and bottom-left neighbours (the right neighbours follow
//! at `C`); the offsets are checked against the image before any is read.

use std::arch::x86_64::{
    __m128i, __m256i, _mm256_add_epi32, _mm256_and_si256, _mm256_castsi256_si128,
    _mm256_cvtsi256_si32, _mm256_extracti128_si256, _mm256_loadu_si256, _mm256_madd_epi16,
    _mm256_max_epu32, _mm256_mullo_epi32, _mm256_or_si256, _mm256_permute2x128_si256,
    _mm256_permutevar8x32_epi32, _mm256_set1_epi32, _mm256_setr_epi32, _mm256_setr_epi64x,
    _mm256_setzero_si256, _mm256_shuffle_epi32, _mm256_shuffle_epi8, _mm256_slli_epi32,
    _mm256_srli_epi32, _mm256_storeu_si256, _mm256_sub_epi32, _mm_storel_epi64, _mm_storeu_si128,
};

use super::{WEIGHT_BITS, WEIGHT_ONE};

/// Pixels per call.
pub(super) const LANES: usize = 8;

/// Whether this CPU has AVX2 (detected once by `std`, then a load).
#[inline]
pub(super) fn available() -> bool {
    std::is_x86_feature_detected!("avx2")
}

/// Blends the first pixels of a run at fixed-point positions `(xf, yf)` (see `to_fixed`)
/// of an 8-bit image of `C` (1, 3 or 4) channels, rows `stride` bytes apart, into `out` (`C`
/// bytes each), eight at a time, as long as their reads stay inside `data`; returns how
/// many it blended (a multiple of eight: the caller blends the rest one at a time). 0
/// where the CPU lacks AVX2 ([`available`]).
#[inline]
pub(super) fn blend_run<const C: usize>(
    data: &[u8],
    stride: usize,
    xf: &[u32],
    yf: &[u32],
    out: &mut [u8],
) -> usize {
    if !(C == 1 || C == 3 || C == 4) || !available() || i32::try_from(data.len()).is_err() {
        return 0;
    }
    // SAFETY: AVX2 is available (checked above); `run` reads `data` only at offsets it
    // has checked against `data.len()`, and writes `out` only within its length.
    unsafe { run::<C>(data, stride, xf, yf, out) }
}

/// [`blend_run`]'s loop.
///
/// # Safety
/// The CPU must have AVX2; any arguments are safe otherwise (see [`blend8`]).
#[target_feature(enable = "avx2")]
unsafe fn run<const C: usize>(
    data: &[u8],
    stride: usize,
    xf: &[u32],
    yf: &[u32],
    out: &mut [u8],
) -> usize {
    let n = xf.len().min(yf.len()).min(out.len() / C);
    // Where the packed pixels of a result go ([`blend8`]'s halves): for one and three
    // channels, the two halves' pixels brought together in the low 8 · C bytes.
    let order = match C {
        1 => _mm256_setr_epi32(0, 4, 0, 0, 0, 0, 0, 0),
        _ => _mm256_setr_epi32(0, 1, 2, 4, 5, 6, 0, 0),
    };
    let mut i = 0;
    while i + LANES <= n {
        let (Ok(x), Ok(y)) = (xf[i..i + LANES].try_into(), yf[i..i + LANES].try_into()) else {
            break;
        };
        let Some(result) = blend8::<C>(data, stride, x, y) else {
            break;
        };
        // Plain stores of exactly the `8 · C` bytes of pixels i..i + 8 (AMD's masked
        // stores are microcoded and slow).
        let pixels = &mut out[i * C..(i + LANES) * C];
        let at = pixels.as_mut_ptr();
        // SAFETY: `pixels` holds `8 · C` bytes, and each store below writes within them:
        // 8 bytes for one channel, 16 + 8 for three, 32 for four.
        match C {
            4 => _mm256_storeu_si256(at.cast::<__m256i>(), result),
            1 => _mm_storel_epi64(
                at.cast::<__m128i>(),
                _mm256_castsi256_si128(_mm256_permutevar8x32_epi32(result, order)),
            ),
            _ => {
                let packed = _mm256_permutevar8x32_epi32(result, order);
                _mm_storeu_si128(at.cast::<__m128i>(), _mm256_castsi256_si128(packed));
                _mm_storel_epi64(
                    at.add(16).cast::<__m128i>(),
                    _mm256_extracti128_si256::<1>(packed),
                );
            }
        }
        i += LANES;
    }
    i
}

/// A shuffle index that gives a zero byte.
const ZERO: i8 = -128;

/// `pshufb` indices, the same for both 128-bit halves: byte `j` of a half takes byte
/// `index(j)` of it ([`ZERO`] for zero), written out at compile time.
type Shuffle = [i8; 32];

/// The four bytes at `first` of each eight-byte row (two rows a half) into 32-bit lanes 0-1
/// (`high` false) or 2-3 (true) of the half.
const fn pick(first: i8, high: bool) -> Shuffle {
    let mut out = [ZERO; 32];
    let mut j = 0;
    while j < 32 {
        let (half, k) = ((j % 16) / 8, (j % 8) as i8);
        if (half == 1) == high {
            out[j] = first + (k / 4) * 8 + k % 4;
        }
        j += 1;
    }
    out
}

/// Byte `c` of each 32-bit lane to its byte 0 (`high` false: the left of a 16-bit pair) or
/// byte 2 (true: the right).
const fn channel(c: i8, high: bool) -> Shuffle {
    let mut out = [ZERO; 32];
    let mut j = 0;
    while j < 32 {
        let k = (j % 16) as i8;
        if k % 4 == if high { 2 } else { 0 } {
            out[j] = k - k % 4 + c;
        }
        j += 1;
    }
    out
}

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

/// [`pick`] for the left neighbour (at 0) and the right one (at C: 1, 3 or 4), low and high.
const PICKS: [[Shuffle; 2]; 5] = {
    let mut out = [[[0; 32]; 2]; 5];
    let mut first = 0;
    while first < 5 {
        out[first] = [pick(first as i8, false), pick(first as i8, true)];
        first += 1;
    }
    out
};
/// [`channel`] for channels 0-3, low and high.
const CHANNELS: [[Shuffle; 2]; 4] = {
    let mut out = [[[0; 32]; 2]; 4];
    let mut c = 0;
    while c < 4 {
        out[c] = [channel(c as i8, false), channel(c as i8, true)];
        c += 1;
    }
    out
};
/// [`pack`] for one and three channels.
const PACK1: Shuffle = pack(1);
const PACK3: Shuffle = pack(3);

/// Blends eight pixels (see [`blend_run`]); `None` when a read would leave `data`. For one
/// or three channels the result holds pixels 0-3 packed in bytes 0..4·C and pixels 4-7 in
/// bytes 16..16 + 4·C; for four, pixel k in bytes 4k..4k + 4.
/// One channel takes the arithmetic of `u8::blend` (exact, rounded once, in 32-bit
/// products), three and four that of `sse2::blend4`, as one pixel at a time does.
///
/// # Safety
/// The CPU must have AVX2. Any `data`, `stride`, `xf` and `yf` are safe: the reads are
/// checked against `data.len()`. The blends are right when the positions have their four
/// neighbours inside the image and `data.len()` fits an `i32`, so that the offsets, computed
/// in 32-bit lanes, do not wrap ([`blend_run`] checks the length; its callers, the
/// positions).
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn blend8<const C: usize>(
    data: &[u8],
    stride: usize,
    xf: &[u32; LANES],
    yf: &[u32; LANES],
) -> Option<__m256i> {
    let Ok(stride32) = i32::try_from(stride) else {
        return None;
    };
    // SAFETY (every intrinsic below): AVX2 is enabled for this function; the loads and
    // stores go through `loadu`/`storeu` of arrays of 32 bytes.
    let x = _mm256_loadu_si256(xf.as_ptr().cast::<__m256i>());
    let y = _mm256_loadu_si256(yf.as_ptr().cast::<__m256i>());
    let fraction = _mm256_set1_epi32((WEIGHT_ONE - 1) as i32);
    let (xi, yi) = (
        _mm256_srli_epi32::<{ WEIGHT_BITS as i32 }>(x),
        _mm256_srli_epi32::<{ WEIGHT_BITS as i32 }>(y),
    );
    let (wx, wy) = (_mm256_and_si256(x, fraction), _mm256_and_si256(y, fraction));
    let one = _mm256_set1_epi32(WEIGHT_ONE as i32);
    // (2¹¹ − w, w) as the 16-bit pair of each 32-bit lane, for `pmaddwd`.
    let pair = |w| _mm256_or_si256(_mm256_slli_epi32::<16>(w), _mm256_sub_epi32(one, w));
    let (wy_left, wy_right) = (_mm256_sub_epi32(one, wy), wy);
    let (wx, wy) = (pair(wx), pair(wy));
    let column = match C {
        1 => xi,
        4 => _mm256_slli_epi32::<2>(xi),
        _ => _mm256_add_epi32(xi, _mm256_slli_epi32::<1>(xi)),
    };
    let offsets = _mm256_add_epi32(_mm256_mullo_epi32(yi, _mm256_set1_epi32(stride32)), column);
    // The largest offset (unsigned), then the bound of every read: eight bytes at it and
    // at it plus the stride.
    let m = _mm256_max_epu32(offsets, _mm256_permute2x128_si256::<1>(offsets, offsets));
    let m = _mm256_max_epu32(m, _mm256_shuffle_epi32::<0b01_00_11_10>(m));
    let m = _mm256_max_epu32(m, _mm256_shuffle_epi32::<0b10_11_00_01>(m));
    let largest = _mm256_cvtsi256_si32(m) as u32 as usize;
    if largest.saturating_add(stride).saturating_add(8) > data.len() {
        return None;
    }
    let mut at = [0u32; LANES];
    _mm256_storeu_si256(at.as_mut_ptr().cast::<__m256i>(), offsets);
    let base = data.as_ptr();
    // SAFETY: every offset is at most `largest`, and `largest + stride + 8 <= data.len()`,
    // so both eight-byte reads of every pixel lie inside `data`.
    let read = |offset: usize| unsafe { base.add(offset).cast::<i64>().read_unaligned() };
    let top: [i64; LANES] = core::array::from_fn(|k| read(at[k] as usize));
    let bottom: [i64; LANES] = core::array::from_fn(|k| read(at[k] as usize + stride));
    // Pixels 0, 1 | 4, 5 and 2, 3 | 6, 7 in the two 128-bit halves of two registers, so
    // that the byte shuffles below put pixel k in 32-bit lane k.
    let halves = |r: &[i64; LANES]| {
        (
            _mm256_setr_epi64x(r[0], r[1], r[4], r[5]),
            _mm256_setr_epi64x(r[2], r[3], r[6], r[7]),
        )
    };
    let load = |indices: &Shuffle| _mm256_loadu_si256(indices.as_ptr().cast::<__m256i>());
    // The neighbour at byte `first` of each pixel's row ([`pick`]), pixel k in lane k.
    let neighbours = |rows: (__m256i, __m256i), first: usize| {
        let [low, high] = &PICKS[first];
        _mm256_or_si256(
            _mm256_shuffle_epi8(rows.0, load(low)),
            _mm256_shuffle_epi8(rows.1, load(high)),
        )
    };
    let (top, bottom) = (halves(&top), halves(&bottom));
    let right = C;
    let (p00, p01) = (neighbours(top, 0), neighbours(top, right));
    let (p10, p11) = (neighbours(bottom, 0), neighbours(bottom, right));
    // Channel c of two neighbours as the 16-bit pair (left, right) of each lane.
    let pairs = |left: __m256i, right: __m256i, c: usize| {
        let [low, high] = &CHANNELS[c];
        _mm256_or_si256(
            _mm256_shuffle_epi8(left, load(low)),
            _mm256_shuffle_epi8(right, load(high)),
        )
    };
    const NARROW_BITS: i32 = 4;
    const SHIFT: i32 = 2 * WEIGHT_BITS as i32 - NARROW_BITS;
    let (narrow_half, half) = (
        _mm256_set1_epi32(1 << (NARROW_BITS - 1)),
        _mm256_set1_epi32(1 << (SHIFT - 1)),
    );
    let lerp = |pair, w| {
        _mm256_srli_epi32::<NARROW_BITS>(_mm256_add_epi32(_mm256_madd_epi16(pair, w), narrow_half))
    };
    if C == 1 {
        // u8::blend: the horizontal lerps exact (below 2¹⁹), the vertical one in 32-bit
        // products (below 2³⁰), rounded once.
        let upper = _mm256_madd_epi16(pairs(p00, p01, 0), wx);
        let lower = _mm256_madd_epi16(pairs(p10, p11, 0), wx);
        let sum = _mm256_add_epi32(
            _mm256_mullo_epi32(upper, wy_left),
            _mm256_mullo_epi32(lower, wy_right),
        );
        let round = _mm256_set1_epi32(1 << (2 * WEIGHT_BITS - 1));
        let value = _mm256_srli_epi32::<{ 2 * WEIGHT_BITS as i32 }>(_mm256_add_epi32(sum, round));
        return Some(_mm256_shuffle_epi8(value, load(&PACK1)));
    }
    let mut result = _mm256_setzero_si256();
    for c in 0..C {
        let upper = lerp(pairs(p00, p01, c), wx);
        let lower = lerp(pairs(p10, p11, c), wx);
        let rows = _mm256_or_si256(upper, _mm256_slli_epi32::<16>(lower));
        let value = _mm256_srli_epi32::<SHIFT>(_mm256_add_epi32(_mm256_madd_epi16(rows, wy), half));
        // In [0, 255]: the rounded bilinear value of bytes.
        let shifted = match c {
            0 => value,
            1 => _mm256_slli_epi32::<8>(value),
            2 => _mm256_slli_epi32::<16>(value),
            _ => _mm256_slli_epi32::<24>(value),
        };
        result = _mm256_or_si256(result, shifted);
    }
    if C == 3 {
        // Four bytes a pixel to three, within each half.
        result = _mm256_shuffle_epi8(result, load(&PACK3));
    }
    Some(result)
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
            if blend_run::<C>(&data, stride, &xf, &yf, &mut out) == 0 {
                declined += 1;
                let largest = (0..LANES)
                    .map(|k| {
                        (yf[k] >> WEIGHT_BITS) as usize * stride
                            + (xf[k] >> WEIGHT_BITS) as usize * C
                    })
                    .max()
                    .unwrap_or(0);
                assert!(largest + stride + 8 > data.len(), "declined a group inside");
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
        assert_eq!(blend_run::<3>(&data, w * 3, &xf, &yf, &mut out), 0);
        assert_eq!(out, [0u8; 32]);
        // One pixel further up, they do.
        let yf = [last.1 - WEIGHT_ONE; LANES];
        assert_eq!(blend_run::<3>(&data, w * 3, &xf, &yf, &mut out), LANES);
        assert!(out[..24].iter().all(|&v| v == 7));
        // Too short an output, or two channels: declined.
        assert_eq!(blend_run::<3>(&data, w * 3, &xf, &yf, &mut out[..23]), 0);
        assert_eq!(blend_run::<2>(&data, w * 3, &xf, &yf, &mut out), 0);
        // One channel needs eight bytes too: its last pixels go one at a time.
        let gray = vec![9u8; w * h];
        let (xf, yf) = ([last.0; LANES], [last.1; LANES]);
        assert_eq!(blend_run::<1>(&gray, w, &xf, &yf, &mut out), 0);
        let yf = [last.1 - WEIGHT_ONE; LANES];
        assert_eq!(blend_run::<1>(&gray, w, &xf, &yf, &mut out), LANES);
        assert!(out[..8].iter().all(|&v| v == 9));
    }
}
