//! The loops shared by the batch forms of the point functions.
//!
//! Points are processed in chunks of `P`, loaded into a [`Layout`] that a kernel transforms
//! with plain loops over its lanes (which the compiler vectorizes), and stored back:
//! [`Chunk`] splits [`LANES`] points into arrays of x and of y, [`Interleaved`] keeps `P`
//! points in memory order. The tail is padded and only its real points are stored.

use crate::error::{ensure_capacity, Error};
use crate::Real;

/// Points per chunk.
pub(crate) const LANES: usize = 8;

/// How a chunk of `P` points sits in the kernel's lanes.
pub(crate) trait Layout<T: Real, const P: usize>: Sized {
    /// A full chunk.
    fn load_full(points: &[T::Vec2; P]) -> Self;
    /// Fewer than `P` points; the padding repeats the first one.
    fn load_tail(points: &[T::Vec2]) -> Self;
    fn store_full(&self, points: &mut [T::Vec2; P]);
    fn store_tail(&self, points: &mut [T::Vec2]);
}

/// One chunk of coordinates, split by axis.
pub(crate) struct Chunk<T> {
    pub x: [T; LANES],
    pub y: [T; LANES],
    /// How many lanes hold real points (the tail chunk may hold fewer).
    pub len: usize,
}

impl<T: Real> Layout<T, LANES> for Chunk<T> {
    /// A fixed trip count, so that the split vectorizes.
    #[inline(always)]
    fn load_full(points: &[T::Vec2; LANES]) -> Self {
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
    fn load_tail(points: &[T::Vec2]) -> Self {
        let mut chunk = Chunk {
            x: [T::ZERO; LANES],
            y: [T::ZERO; LANES],
            len: points.len().min(LANES),
        };
        for i in 0..LANES {
            if let Some(&p) = points.get(i).or(points.first()) {
                (chunk.x[i], chunk.y[i]) = T::xy(p);
            }
        }
        chunk
    }

    #[inline(always)]
    fn store_full(&self, points: &mut [T::Vec2; LANES]) {
        for (i, p) in points.iter_mut().enumerate() {
            *p = T::vec2(self.x[i], self.y[i]);
        }
    }

    #[inline(always)]
    fn store_tail(&self, points: &mut [T::Vec2]) {
        for (i, p) in points.iter_mut().enumerate().take(self.len) {
            *p = T::vec2(self.x[i], self.y[i]);
        }
    }
}

/// One chunk of `P` points in memory order, `x0, y0, x1, y1, ...` (`C = 2·P` coordinates):
/// loads and stores are plain copies, and a kernel reaches a lane's other coordinate at
/// index `i ^ 1`.
pub(crate) struct Interleaved<T, const P: usize, const C: usize> {
    pub v: [T; C],
    len: usize,
}

impl<T: Real, const P: usize, const C: usize> Layout<T, P> for Interleaved<T, P, C> {
    #[inline(always)]
    fn load_full(points: &[T::Vec2; P]) -> Self {
        const { assert!(C == 2 * P) };
        let mut v = [T::ZERO; C];
        for (i, &p) in points.iter().enumerate() {
            (v[2 * i], v[2 * i + 1]) = T::xy(p);
        }
        Interleaved { v, len: P }
    }

    #[inline(always)]
    fn load_tail(points: &[T::Vec2]) -> Self {
        const { assert!(C == 2 * P) };
        let mut v = [T::ZERO; C];
        for i in 0..P {
            if let Some(&p) = points.get(i).or(points.first()) {
                (v[2 * i], v[2 * i + 1]) = T::xy(p);
            }
        }
        Interleaved {
            v,
            len: points.len().min(P),
        }
    }

    #[inline(always)]
    fn store_full(&self, points: &mut [T::Vec2; P]) {
        for (i, p) in points.iter_mut().enumerate() {
            *p = T::vec2(self.v[2 * i], self.v[2 * i + 1]);
        }
    }

    #[inline(always)]
    fn store_tail(&self, points: &mut [T::Vec2]) {
        for (i, p) in points.iter_mut().enumerate().take(self.len) {
            *p = T::vec2(self.v[2 * i], self.v[2 * i + 1]);
        }
    }
}

/// What a chunk loop does to each chunk.
///
/// A trait rather than a closure: its `apply` is `#[inline(always)]`, so each copy of a batch
/// compiled for other instructions (see `dispatch`) inlines the kernel, where a closure would
/// be one function shared by the copies, compiled for only one of them.
pub(crate) trait ChunkKernel<L> {
    fn apply(&mut self, chunk: &mut L);
}

/// Runs `kernel` over `input` in chunks, writing the results into `output`.
#[inline(always)]
pub(crate) fn map_chunks_into<T: Real, L: Layout<T, P>, const P: usize>(
    input: &[T::Vec2],
    output: &mut [T::Vec2],
    kernel: &mut impl ChunkKernel<L>,
) -> Result<(), Error> {
    ensure_capacity(input.len(), output.len())?;
    let output = &mut output[..input.len()];
    let (body_in, tail_in) = input.as_chunks::<P>();
    let (body_out, tail_out) = output.as_chunks_mut::<P>();
    // One call site for `kernel`, so that it is inlined once: the last round takes the tail.
    let rounds = body_in.len() + usize::from(!tail_in.is_empty());
    for round in 0..rounds {
        let mut chunk = match body_in.get(round) {
            Some(src) => L::load_full(src),
            None => L::load_tail(tail_in),
        };
        kernel.apply(&mut chunk);
        match body_out.get_mut(round) {
            Some(dst) => chunk.store_full(dst),
            None => chunk.store_tail(tail_out),
        }
    }
    Ok(())
}

/// Runs `kernel` over `points` in chunks, in place.
#[inline(always)]
pub(crate) fn map_chunks_in_place<T: Real, L: Layout<T, P>, const P: usize>(
    points: &mut [T::Vec2],
    kernel: &mut impl ChunkKernel<L>,
) {
    let (body, tail) = points.as_chunks_mut::<P>();
    let rounds = body.len() + usize::from(!tail.is_empty());
    for round in 0..rounds {
        let mut chunk = match body.get(round) {
            Some(part) => L::load_full(part),
            None => L::load_tail(tail),
        };
        kernel.apply(&mut chunk);
        match body.get_mut(round) {
            Some(part) => chunk.store_full(part),
            None => chunk.store_tail(tail),
        }
    }
}

/// Lane-wise accumulator that turns into NaN once any coordinate fed to it was NaN or
/// infinite (`0 · ∞ = NaN`), with no branch per point.
pub(crate) struct FiniteProbe<T, const C: usize> {
    lanes: [T; C],
}

impl<T: Real, const C: usize> FiniteProbe<T, C> {
    pub fn new() -> Self {
        FiniteProbe {
            lanes: [T::ZERO; C],
        }
    }

    #[inline(always)]
    pub fn feed<const P: usize>(&mut self, chunk: &Interleaved<T, P, C>) {
        for (lane, &v) in self.lanes.iter_mut().zip(&chunk.v) {
            *lane += v * T::ZERO;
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
