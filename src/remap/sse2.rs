//! The bilinear blend of one 8-bit pixel of three or four channels in SSE2 registers,
//! through `safe_arch` (which wraps the intrinsics that the build enables, without `unsafe`
//! here).
//!
//! Each neighbour's four bytes widen to 16-bit lanes; the horizontal lerps are one
//! multiply-add (`pmaddwd`) of (left, right) pairs with (2¹¹ − wx, wx), the vertical one
//! the same with (2¹¹ − wy, wy), after the horizontal sums are rounded from 2¹¹ down to 2⁷
//! steps of a level to fit 16 bits. The result is within half a level of the bilinear
//! value at the 1/2048 px weights, plus 1/256 of a level.

use safe_arch::{
    add_i32_m128i, bitor_m128i, get_i32_from_m128i_s, m128i, mul_i16_horizontal_add_m128i,
    pack_i16_to_u8_m128i, pack_i32_to_i16_m128i, set_i32_m128i_s, set_splat_i32_m128i,
    shl_imm_u32_m128i, shr_imm_u32_m128i, unpack_low_i16_m128i, unpack_low_i8_m128i, zeroed_m128i,
};

use super::{WEIGHT_BITS, WEIGHT_ONE};

/// Bits dropped from the horizontal sums (2¹¹ steps of a level, below 2¹⁹) so that they fit
/// the 16-bit lanes of the vertical multiply-add.
const NARROW_BITS: i32 = 4;

/// Blends the four-byte groups `p00, p01` (top) and `p10, p11` (bottom), each a pixel's
/// channels in memory order, at the fixed-point weights `(wx, wy)` (in `[0, 2¹¹)`);
/// returns the four blended bytes in the same order.
#[inline(always)]
pub(super) fn blend4(p00: u32, p01: u32, p10: u32, p11: u32, (wx, wy): (u32, u32)) -> u32 {
    let zero = zeroed_m128i();
    let widen = |p: u32| unpack_low_i8_m128i(set_i32_m128i_s(p as i32), zero);
    // Lane pairs (left weight, right weight) for `pmaddwd`.
    let pair = |w: u32| set_splat_i32_m128i(((w << 16) | (WEIGHT_ONE - w)) as i32);
    let lerp = |left: m128i, right: m128i, w: m128i| {
        mul_i16_horizontal_add_m128i(unpack_low_i16_m128i(left, right), w)
    };
    let wx = pair(wx);
    let narrow = |v: m128i| {
        shr_imm_u32_m128i::<NARROW_BITS>(add_i32_m128i(
            v,
            set_splat_i32_m128i(1 << (NARROW_BITS - 1)),
        ))
    };
    let top = narrow(lerp(widen(p00), widen(p01), wx));
    let bottom = narrow(lerp(widen(p10), widen(p11), wx));
    // (top, bottom) as 16-bit pairs in each 32-bit lane: both are below 2¹⁵.
    let rows = bitor_m128i(top, shl_imm_u32_m128i::<16>(bottom));
    let sum = mul_i16_horizontal_add_m128i(rows, pair(wy));
    const SHIFT: i32 = 2 * WEIGHT_BITS as i32 - NARROW_BITS;
    let value =
        shr_imm_u32_m128i::<SHIFT>(add_i32_m128i(sum, set_splat_i32_m128i(1 << (SHIFT - 1))));
    let words = pack_i32_to_i16_m128i(value, value);
    get_i32_from_m128i_s(pack_i16_to_u8_m128i(words, words)) as u32
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The exact bilinear value at the fixed-point weights.
    fn exact(p: [u8; 4], w: (u32, u32)) -> f64 {
        let (ax, ay) = (f64::from(w.0) / 2048.0, f64::from(w.1) / 2048.0);
        let [a, b, c, d] = p.map(f64::from);
        let top = a + (b - a) * ax;
        let bottom = c + (d - c) * ax;
        top + (bottom - top) * ay
    }

    #[test]
    fn within_half_a_level_and_a_bit_of_exact() {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        for _ in 0..20_000 {
            let words = [next() as u32, next() as u32, next() as u32, next() as u32];
            let w = ((next() % 2048) as u32, (next() % 2048) as u32);
            let got = blend4(words[0], words[1], words[2], words[3], w).to_le_bytes();
            for (lane, &g) in got.iter().enumerate() {
                let p = words.map(|v| v.to_le_bytes()[lane]);
                let e = exact(p, w);
                let err = (f64::from(g) - e).abs();
                assert!(err <= 0.5 + 1.0 / 256.0, "{p:?} {w:?}: {g} vs {e}");
            }
        }
        // The corners are exact.
        assert_eq!(blend4(0x0403_0201, 0, 0, 0, (0, 0)), 0x0403_0201);
        assert_eq!(blend4(0, 0, 0, 0xffff_ffff, (2047, 2047)), 0xffff_ffff);
    }
}
