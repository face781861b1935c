//! The loops shared by the batch forms of the point functions.

use crate::error::{ensure_capacity, Error};
use crate::Real;

/// `output[i] = f(input[i])` for every input.
#[inline(always)]
pub(crate) fn map_into<V: Copy>(
    input: &[V],
    output: &mut [V],
    mut f: impl FnMut(V) -> V,
) -> Result<(), Error> {
    ensure_capacity(input.len(), output.len())?;
    for (out, &p) in output.iter_mut().zip(input) {
        *out = f(p);
    }
    Ok(())
}

/// `points[i] = f(points[i])` for every point.
#[inline(always)]
pub(crate) fn map_in_place<V: Copy>(points: &mut [V], mut f: impl FnMut(V) -> V) {
    for p in points.iter_mut() {
        *p = f(*p);
    }
}

/// Fails when any coordinate is NaN or infinite.
pub(crate) fn ensure_all_finite<T: Real>(
    name: &'static str,
    points: &[T::Vec2],
) -> Result<(), Error> {
    // Summing `0 · v` turns any NaN or infinity into NaN without a branch per point.
    let mut probe = T::ZERO;
    for &p in points {
        let (x, y) = T::xy(p);
        probe += x * T::ZERO + y * T::ZERO;
    }
    if probe == T::ZERO {
        Ok(())
    } else {
        Err(Error::invalid(
            name,
            "contains a point that is NaN or infinite, or maps to infinity",
        ))
    }
}
