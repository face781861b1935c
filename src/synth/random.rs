//! Seeded randomness for the generator: independent streams per image and purpose, and
//! hash-based value noise for textures.

use crate::sampler::SplitMix64;

/// A [`SplitMix64`] with the float helpers the generator needs.
#[derive(Clone, Debug)]
pub(crate) struct Rng(SplitMix64);

impl Rng {
    pub(crate) fn new(seed: u64) -> Rng {
        Rng(SplitMix64::new(seed))
    }

    /// The stream for one purpose (`tag`) of one image of a dataset: a function of the
    /// three numbers only, so any shard draws the same image.
    pub(crate) fn stream(seed: u64, index: u64, tag: u64) -> Rng {
        let mut mixer = SplitMix64::new(seed);
        let a = mixer.next_u64();
        let mut mixer = SplitMix64::new(a ^ index.wrapping_mul(0xD1B5_4A32_D192_ED03));
        let b = mixer.next_u64();
        Rng::new(b ^ tag.wrapping_mul(0x8CB9_2BA7_2F3D_8DD7))
    }

    pub(crate) fn inner(&mut self) -> &mut SplitMix64 {
        &mut self.0
    }

    pub(crate) fn unit(&mut self) -> f64 {
        self.0.next_f64()
    }

    pub(crate) fn uniform(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.0.next_f64() as f32
    }

    pub(crate) fn uniform_f64(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.0.next_f64()
    }

    pub(crate) fn below(&mut self, n: u32) -> u32 {
        self.0.next_below(n)
    }

    /// A standard normal draw (Box-Muller).
    pub(crate) fn normal(&mut self) -> f64 {
        let u = self.unit().max(1e-12);
        let v = self.unit();
        (-2.0 * u.ln()).sqrt() * (core::f64::consts::TAU * v).cos()
    }
}

/// `x.floor()` without a libm call (baseline x86-64 has no rounding instruction), for
/// |x| < 2³¹.
#[inline(always)]
pub(crate) fn floor(x: f32) -> f32 {
    let t = x as i32 as f32;
    if t > x {
        t - 1.0
    } else {
        t
    }
}

/// A hash of a lattice point and a seed, uniform in [0, 1).
#[inline]
pub(crate) fn hash2(x: i32, y: i32, seed: u32) -> f32 {
    let mut h = (x as u32).wrapping_mul(0x8DA6_B343) ^ (y as u32).wrapping_mul(0xD816_3841);
    h ^= seed.wrapping_mul(0xCB1A_B31F);
    h ^= h >> 15;
    h = h.wrapping_mul(0x2C1B_3C6D);
    h ^= h >> 12;
    h = h.wrapping_mul(0x297A_2D39);
    h ^= h >> 15;
    (h >> 8) as f32 * (1.0 / (1u32 << 24) as f32)
}

/// Smooth value noise in [0, 1): the lattice hashes blended with a smoothstep.
#[inline]
pub(crate) fn value_noise(x: f32, y: f32, seed: u32) -> f32 {
    let (fx, fy) = (floor(x), floor(y));
    let (ix, iy) = (fx as i32, fy as i32);
    let (tx, ty) = (x - fx, y - fy);
    let (sx, sy) = (tx * tx * (3.0 - 2.0 * tx), ty * ty * (3.0 - 2.0 * ty));
    let a = hash2(ix, iy, seed);
    let b = hash2(ix + 1, iy, seed);
    let c = hash2(ix, iy + 1, seed);
    let d = hash2(ix + 1, iy + 1, seed);
    let top = a + (b - a) * sx;
    let bottom = c + (d - c) * sx;
    top + (bottom - top) * sy
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floor_matches_std() {
        for x in [
            -2.5f32,
            -2.0,
            -1e-7,
            0.0,
            0.3,
            1.0,
            7.999,
            -123.25,
            1e6 + 0.5,
        ] {
            assert_eq!(floor(x), x.floor(), "{x}");
        }
    }
}
