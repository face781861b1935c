//! The loops shared by the batch forms of the point functions.
//!
//! Points are processed in chunks of [`LANES`]: split into arrays of x and of y, transformed
//! by a kernel written as plain loops over the lanes (which the compiler vectorizes), and
//! interleaved back. The tail is padded with zeros and only its real points are stored.

use crate::error::{ensure_capacity, Error};
use crate::Real;

/// Points per chunk.
pub(crate) const LANES: usize = 8;

/// One chunk of coordinates, split by axis.
pub(crate) struct Chunk<T> {
    pub x: [T; LANES],
    pub y: [T; LANES],
    /// How many lanes hold real points (the tail chunk may hold fewer).
    pub len: usize,
}

/// Runs `kernel` over `input` in chunks, writing the results into `output`.
#[inline(always)]
pub(crate) fn map_chunks_into<T: Real>(
    input: &[T::Vec2],
    output: &mut [T::Vec2],
    mut kernel: impl FnMut(&mut Chunk<T>),
) -> Result<(), Error> {
    ensure_capacity(input.len(), output.len())?;
    for (src, dst) in input.chunks(LANES).zip(output.chunks_mut(LANES)) {
        let mut chunk = load::<T>(src);
        kernel(&mut chunk);
        store::<T>(&chunk, dst);
    }
    Ok(())
}

/// Runs `kernel` over `points` in chunks, in place.
#[inline(always)]
pub(crate) fn map_chunks_in_place<T: Real>(
    points: &mut [T::Vec2],
    mut kernel: impl FnMut(&mut Chunk<T>),
) {
    for part in points.chunks_mut(LANES) {
        let mut chunk = load::<T>(part);
        kernel(&mut chunk);
        store::<T>(&chunk, part);
    }
}

#[inline(always)]
fn load<T: Real>(points: &[T::Vec2]) -> Chunk<T> {
    let mut chunk = Chunk {
        x: [T::ZERO; LANES],
        y: [T::ZERO; LANES],
        len: points.len(),
    };
    for (i, &p) in points.iter().enumerate().take(LANES) {
        (chunk.x[i], chunk.y[i]) = T::xy(p);
    }
    chunk
}

#[inline(always)]
fn store<T: Real>(chunk: &Chunk<T>, points: &mut [T::Vec2]) {
    for (i, p) in points.iter_mut().enumerate().take(chunk.len) {
        *p = T::vec2(chunk.x[i], chunk.y[i]);
    }
}

/// Lane-wise accumulator that turns into NaN once any coordinate fed to it was NaN or
/// infinite (`0 · ∞ = NaN`), with no branch per point.
pub(crate) struct FiniteProbe<T> {
    lanes: [T; LANES],
}

impl<T: Real> FiniteProbe<T> {
    pub fn new() -> Self {
        FiniteProbe {
            lanes: [T::ZERO; LANES],
        }
    }

    #[inline(always)]
    pub fn feed(&mut self, chunk: &Chunk<T>) {
        for i in 0..LANES {
            self.lanes[i] += chunk.x[i] * T::ZERO + chunk.y[i] * T::ZERO;
        }
    }

    /// # Errors
    /// [`Error::InvalidArgument`] naming `name` when a fed coordinate was not finite.
    pub fn finish(self, name: &'static str) -> Result<(), Error> {
        if self.lanes.iter().all(|&v| v == T::ZERO) {
            Ok(())
        } else {
            Err(Error::invalid(
                name,
                "contains a point that is NaN or infinite, or maps to infinity",
            ))
        }
    }
}
