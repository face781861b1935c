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
    let output = &mut output[..input.len()];
    let (body_in, tail_in) = input.as_chunks::<LANES>();
    let (body_out, tail_out) = output.as_chunks_mut::<LANES>();
    // One call site for `kernel`, so that it is inlined once: the last round takes the tail.
    let rounds = body_in.len() + usize::from(!tail_in.is_empty());
    for round in 0..rounds {
        let mut chunk = match body_in.get(round) {
            Some(src) => load_full::<T>(src),
            None => load::<T>(tail_in),
        };
        kernel(&mut chunk);
        match body_out.get_mut(round) {
            Some(dst) => store_full::<T>(&chunk, dst),
            None => store::<T>(&chunk, tail_out),
        }
    }
    Ok(())
}

/// Runs `kernel` over `points` in chunks, in place.
#[inline(always)]
pub(crate) fn map_chunks_in_place<T: Real>(
    points: &mut [T::Vec2],
    mut kernel: impl FnMut(&mut Chunk<T>),
) {
    let (body, tail) = points.as_chunks_mut::<LANES>();
    let rounds = body.len() + usize::from(!tail.is_empty());
    for round in 0..rounds {
        let mut chunk = match body.get(round) {
            Some(part) => load_full::<T>(part),
            None => load::<T>(tail),
        };
        kernel(&mut chunk);
        match body.get_mut(round) {
            Some(part) => store_full::<T>(&chunk, part),
            None => store::<T>(&chunk, tail),
        }
    }
}

/// Loads a full chunk: a fixed trip count, so the split vectorizes.
#[inline(always)]
fn load_full<T: Real>(points: &[T::Vec2; LANES]) -> Chunk<T> {
    let mut chunk = Chunk {
        x: [T::ZERO; LANES],
        y: [T::ZERO; LANES],
        len: LANES,
    };
    for (i, &p) in points.iter().enumerate() {
        (chunk.x[i], chunk.y[i]) = T::xy(p);
    }
    chunk
}

#[inline(always)]
fn store_full<T: Real>(chunk: &Chunk<T>, points: &mut [T::Vec2; LANES]) {
    for (i, p) in points.iter_mut().enumerate() {
        *p = T::vec2(chunk.x[i], chunk.y[i]);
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
