//! The small numeric helpers the layers share: one Cholesky solver, one rounding to
//! integer bits, and the comparisons and `ceil` that generic floats lack in `core`.

use crate::Real;

/// Solves `a·x = b` for a symmetric positive definite `a` by Cholesky, over the indices
/// where `free` is true (the others of `x` are 0 and their rows and columns are ignored).
/// `None` when that part of `a` is not numerically positive definite (a pivot not above 0,
/// NaN included) or the solution is not finite. (Its users, the refinement and the lens
/// table, features `refine` and `synth`.)
#[cfg(any(feature = "refine", feature = "synth"))]
pub(crate) fn cholesky_solve<const N: usize>(
    a: &[[f64; N]; N],
    b: &[f64; N],
    free: &[bool; N],
) -> Option<[f64; N]> {
    let mut index = [0usize; N];
    let mut m = 0;
    for (j, _) in free.iter().enumerate().filter(|(_, &f)| f) {
        index[m] = j;
        m += 1;
    }
    let index = &index[..m];
    // a = L·Lᵀ over the free indices.
    let mut l = [[0.0; N]; N];
    for i in 0..m {
        for j in 0..=i {
            let dot: f64 = l[i][..j].iter().zip(&l[j][..j]).map(|(x, y)| x * y).sum();
            let sum = a[index[i]][index[j]] - dot;
            if i == j {
                if sum <= 0.0 || sum.is_nan() {
                    return None;
                }
                l[i][i] = sum.sqrt();
            } else {
                l[i][j] = sum / l[j][j];
            }
        }
    }
    // L·y = b, then Lᵀ·x = y.
    let mut y = [0.0; N];
    for i in 0..m {
        let s: f64 = (0..i).map(|k| l[i][k] * y[k]).sum();
        y[i] = (b[index[i]] - s) / l[i][i];
    }
    let mut x = [0.0; N];
    for i in (0..m).rev() {
        let s: f64 = (i + 1..m).map(|k| l[k][i] * x[k]).sum();
        x[i] = (y[i] - s) / l[i][i];
    }
    let mut out = [0.0; N];
    for (i, &j) in index.iter().enumerate() {
        out[j] = x[i];
    }
    out.iter().all(|v| v.is_finite()).then_some(out)
}

/// The low 32 bits, two's complement, of `x` rounded to an integer with ties to even, for
/// `|x| ≤ 2³¹`: adding `1.5·2⁵²` leaves the integer in the low bits of the sum's
/// representation (its ulp there is 1). Plain arithmetic that vectorizes, where the
/// saturating `as` casts do not.
#[inline(always)]
pub(crate) fn rounded_low_bits(x: f64) -> u32 {
    const MAGIC: f64 = 1.5 * (1u64 << 52) as f64;
    (x + MAGIC).to_bits() as u32
}

/// The smaller of `a` and `b`: `b` only when it is smaller, so `a` on ties and NaN.
#[inline(always)]
pub(crate) fn smaller<T: PartialOrd>(a: T, b: T) -> T {
    if b < a {
        b
    } else {
        a
    }
}

/// The larger of `a` and `b`: `b` only when it is larger, so `a` on ties and NaN.
#[inline(always)]
pub(crate) fn larger<T: PartialOrd>(a: T, b: T) -> T {
    if b > a {
        b
    } else {
        a
    }
}

/// The smallest integer not below `v`.
#[inline(always)]
pub(crate) fn ceil<T: Real>(v: T) -> T {
    -(-v).floor()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[cfg(any(feature = "refine", feature = "synth"))]
    #[test]
    fn cholesky_solves_the_free_part_and_refuses_what_is_not_positive_definite() {
        let a = [[4.0, 2.0, 0.6], [2.0, 5.0, 1.0], [0.6, 1.0, 3.0]];
        let b = [1.0, 2.0, 3.0];
        let x = cholesky_solve(&a, &b, &[true; 3]).expect("positive definite");
        for (row, &bi) in a.iter().zip(&b) {
            let ax: f64 = row.iter().zip(&x).map(|(r, v)| r * v).sum();
            assert!((ax - bi).abs() < 1e-12);
        }
        // The middle one held at 0: the 2×2 system of the outer ones.
        let x = cholesky_solve(&a, &b, &[true, false, true]).unwrap();
        assert_eq!(x[1], 0.0);
        assert!((4.0 * x[0] + 0.6 * x[2] - 1.0).abs() < 1e-12);
        assert!((0.6 * x[0] + 3.0 * x[2] - 3.0).abs() < 1e-12);
        let indefinite = [[1.0, 2.0], [2.0, 1.0]];
        assert!(cholesky_solve(&indefinite, &[1.0, 1.0], &[true; 2]).is_none());
        let nan = [[f64::NAN, 0.0], [0.0, 1.0]];
        assert!(cholesky_solve(&nan, &[1.0, 1.0], &[true; 2]).is_none());
    }

    #[test]
    fn rounded_low_bits_round_ties_to_even_in_twos_complement() {
        for (x, want) in [
            (0.0, 0i32),
            (0.5, 0),
            (1.5, 2),
            (2.5, 2),
            (-0.5, 0),
            (-1.5, -2),
            (-2.7, -3),
            (2147483647.0, i32::MAX),
            (-2147483648.0, i32::MIN),
        ] {
            assert_eq!(rounded_low_bits(x) as i32, want, "{x}");
        }
    }
}
