//! One remap on several threads (feature `std`): the destination is cut into bands of whole
//! rows, a few per thread, which the threads take one at a time until none is left, and
//! each band is remapped on its own. The threads are started and joined within the call
//! (`std::thread::scope`), or with the feature `parallel` are a rayon pool of the crate's
//! own, kept between calls. Every destination pixel depends only on its own source
//! position, so the result is the same to the bit as one thread's.

use super::{
    check_layout, remap_from, Border, ImageMut, ImageRef, Interpolation, Sample, SourceMap,
};
use crate::error::Error;
use std::sync::{Mutex, PoisonError};

/// The threads to use for `requested` (0: one per available core) on `rows` rows.
fn thread_count(requested: usize, rows: usize) -> usize {
    let wanted = if requested == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        requested
    };
    wanted.clamp(1, rows.max(1))
}

/// Bands per thread: a thread whose core is slower (shared with other work, or an
/// efficiency core) takes fewer of them, instead of the others waiting for its half.
const BANDS_PER_THREAD: usize = 4;

/// Runs `work(first_row, band)` on bands of `dst`'s rows, on up to `threads` threads (the
/// calling thread is one), each taking the next band left until none is; band heights are
/// multiples of `align` except the last. The first error of any band (in row order) is
/// returned.
pub(crate) fn in_bands<S: Sample + Send>(
    dst: &mut ImageMut<'_, S>,
    threads: usize,
    align: usize,
    work: impl Fn(usize, &mut ImageMut<'_, S>) -> Result<(), Error> + Sync,
) -> Result<(), Error> {
    in_bands_on(ON_THREADS, dst, threads, align, work)
}

/// How the bands' takers run: `run(threads, take)` runs `take` on `threads` threads at once
/// until each returns, and says whether none panicked.
type Runner = fn(usize, &(dyn Fn() + Sync)) -> bool;

/// The runner of [`in_bands`]: the crate's rayon pool with the feature `parallel`, threads
/// of the call's own otherwise.
#[cfg(feature = "parallel")]
const ON_THREADS: Runner = on_pool;
#[cfg(not(feature = "parallel"))]
const ON_THREADS: Runner = on_new_threads;

/// [`in_bands`] with its takers run by `run`.
fn in_bands_on<S: Sample + Send>(
    run: Runner,
    dst: &mut ImageMut<'_, S>,
    threads: usize,
    align: usize,
    work: impl Fn(usize, &mut ImageMut<'_, S>) -> Result<(), Error> + Sync,
) -> Result<(), Error> {
    check_layout(
        dst.width,
        dst.height,
        dst.stride,
        dst.channels,
        dst.data.len(),
    )?;
    let (height, stride) = (dst.height as usize, dst.stride);
    let align = align.max(1);
    let threads = thread_count(threads, height.div_ceil(align));
    let count = if threads == 1 {
        1
    } else {
        threads * BANDS_PER_THREAD
    };
    let rows = height.div_ceil(count).div_ceil(align) * align;
    let mut bands = Vec::with_capacity(count);
    let mut rest: &mut [S] = dst.data;
    for first in (0..height).step_by(rows) {
        let count = rows.min(height - first);
        let data = if first + count < height {
            let (band, tail) = rest.split_at_mut(count * stride);
            rest = tail;
            band
        } else {
            core::mem::take(&mut rest)
        };
        bands.push((
            first,
            ImageMut {
                data,
                width: dst.width,
                height: count as u32,
                stride,
                channels: dst.channels,
            },
        ));
    }
    let threads = threads.min(bands.len());
    let results: Vec<Mutex<Result<(), Error>>> = bands.iter().map(|_| Mutex::new(Ok(()))).collect();
    let queue = Mutex::new(bands.into_iter().enumerate());
    // Takes bands until none is left, holding the lock only to take one.
    let take = || loop {
        let next = queue.lock().unwrap_or_else(PoisonError::into_inner).next();
        let Some((index, (first, mut band))) = next else {
            break;
        };
        let outcome = work(first, &mut band);
        *results[index]
            .lock()
            .unwrap_or_else(PoisonError::into_inner) = outcome;
    };
    if !run(threads, &take) {
        return Err(Error::invalid("threads", "a remap thread panicked"));
    }
    results
        .into_iter()
        .try_for_each(|slot| slot.into_inner().unwrap_or_else(PoisonError::into_inner))
}

/// A [`Runner`] on threads started and joined within the call, the calling one among them.
fn on_new_threads(threads: usize, take: &(dyn Fn() + Sync)) -> bool {
    std::thread::scope(|scope| {
        let others: Vec<_> = (1..threads).map(|_| scope.spawn(take)).collect();
        take();
        // Every thread joined (no short cut), whatever the others did.
        let panicked = others
            .into_iter()
            .map(std::thread::ScopedJoinHandle::join)
            .filter(Result::is_err)
            .count();
        panicked == 0
    })
}

/// The crate's own rayon pool, one thread per core, started on first use and kept; `None`
/// where its threads could not be started. Not rayon's global pool, which belongs to the
/// application (with the global pool started by the remaps, valgrind reported reads of
/// uninitialised values in the estimator's later network runs; with this one it reports
/// none: `benches/README.md`).
#[cfg(feature = "parallel")]
fn pool() -> Option<&'static rayon::ThreadPool> {
    static POOL: std::sync::OnceLock<Option<rayon::ThreadPool>> = std::sync::OnceLock::new();
    POOL.get_or_init(|| {
        rayon::ThreadPoolBuilder::new()
            .thread_name(|i| format!("brown-conrady-{i}"))
            .build()
            .ok()
    })
    .as_ref()
}

/// A [`Runner`] on the crate's rayon pool (feature `parallel`): `threads` tasks, which the
/// pool's threads (kept between calls) take up while the calling thread waits (rayon runs
/// a scope's body on the pool); threads of the call's own where the pool could not start.
#[cfg(feature = "parallel")]
fn on_pool(threads: usize, take: &(dyn Fn() + Sync)) -> bool {
    if threads == 1 {
        // No task to hand to the pool (which would run it on one of its threads).
        take();
        return true;
    }
    let Some(pool) = pool() else {
        return on_new_threads(threads, take);
    };
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        pool.scope(|scope| {
            for _ in 1..threads {
                scope.spawn(|_| take());
            }
            take();
        });
    }))
    .is_ok()
}

/// [`remap_from`] on `threads` threads (0: one per available core), bit for bit the same
/// result: float and fixed maps in bands of rows, meshes in bands of whole mesh blocks.
///
/// # Errors
/// As [`remap_from`].
pub fn remap_from_parallel<S: Sample + Send + Sync>(
    src: &ImageRef<'_, S>,
    map: &SourceMap<'_>,
    dst: &mut ImageMut<'_, S>,
    interpolation: Interpolation,
    border: Border<S>,
    threads: usize,
) -> Result<(), Error> {
    if let SourceMap::Mesh(mesh) = map {
        return crate::mesh::remap_mesh_parallel(src, mesh, dst, interpolation, border, threads);
    }
    map.check(dst.width, dst.height)?;
    in_bands(dst, threads, 1, |first, band| {
        remap_from(src, &map.rows_from(first), band, interpolation, border)
    })
}

/// [`remap`](super::remap) on `threads` threads (0: one per available core), bit for bit the same result.
///
/// # Errors
/// As [`remap`](super::remap).
pub fn remap_parallel<S: Sample + Send + Sync>(
    src: &ImageRef<'_, S>,
    map_x: &[f32],
    map_y: &[f32],
    dst: &mut ImageMut<'_, S>,
    interpolation: Interpolation,
    border: Border<S>,
    threads: usize,
) -> Result<(), Error> {
    let map = SourceMap::Float {
        x: map_x,
        y: map_y,
        stride: dst.width as usize,
    };
    remap_from_parallel(src, &map, dst, interpolation, border, threads)
}

/// [`remap_fixed`](super::remap_fixed) on `threads` threads (0: one per available core), bit for bit the same
/// result.
///
/// # Errors
/// As [`remap_fixed`](super::remap_fixed).
pub fn remap_fixed_parallel<S: Sample + Send + Sync>(
    src: &ImageRef<'_, S>,
    xy: &[i16],
    frac: &[u16],
    dst: &mut ImageMut<'_, S>,
    interpolation: Interpolation,
    border: Border<S>,
    threads: usize,
) -> Result<(), Error> {
    let map = SourceMap::Fixed {
        xy,
        frac,
        stride: dst.width as usize,
    };
    remap_from_parallel(src, &map, dst, interpolation, border, threads)
}

#[cfg(test)]
mod tests {
    use super::super::{remap, remap_fixed};
    use super::*;

    /// The samples of a test image of `h` rows, `stride` samples apart.
    fn image(h: usize, stride: usize) -> Vec<u8> {
        (0..h * stride)
            .map(|i| ((i * 37) ^ (i / 7)) as u8)
            .collect()
    }

    #[test]
    fn bands_give_the_single_thread_result_to_the_bit() {
        let (w, h) = (203usize, 77usize);
        let src_data = image(h, w * 3);
        let src = ImageRef {
            data: &src_data,
            width: w as u32,
            height: h as u32,
            stride: w * 3,
            channels: 3,
        };
        let map_x: Vec<f32> = (0..w * h).map(|i| (i % w) as f32 * 0.97 + 2.3).collect();
        let map_y: Vec<f32> = (0..w * h).map(|i| (i / w) as f32 * 1.03 - 1.7).collect();
        let xy: Vec<i16> = map_x
            .iter()
            .zip(&map_y)
            .flat_map(|(&x, &y)| [x.floor() as i16, y.floor() as i16])
            .collect();
        let frac: Vec<u16> = map_x
            .iter()
            .zip(&map_y)
            .map(|(&x, &y)| ((x.fract() * 32.0) as u16) | (((y.fract() * 32.0) as u16) << 5))
            .collect();
        // A padded destination stride: the padding stays untouched.
        let stride = w * 3 + 5;
        let run = |threads: Option<usize>, fixed: bool| {
            let mut out = vec![9u8; h * stride];
            let mut dst = ImageMut {
                data: &mut out,
                width: w as u32,
                height: h as u32,
                stride,
                channels: 3,
            };
            let (i, b) = (Interpolation::Bilinear, Border::Constant(7));
            match (threads, fixed) {
                (None, false) => remap(&src, &map_x, &map_y, &mut dst, i, b),
                (None, true) => remap_fixed(&src, &xy, &frac, &mut dst, i, b),
                (Some(t), false) => remap_parallel(&src, &map_x, &map_y, &mut dst, i, b, t),
                (Some(t), true) => remap_fixed_parallel(&src, &xy, &frac, &mut dst, i, b, t),
            }
            .unwrap();
            out
        };
        for fixed in [false, true] {
            let one = run(None, fixed);
            for threads in [0, 1, 2, 3, 8, 77, 1000] {
                assert!(
                    run(Some(threads), fixed) == one,
                    "{threads} threads, fixed {fixed}"
                );
            }
        }
    }

    /// Every band is worked on once, whatever the threads, and the error returned is the
    /// one of the first failing band in row order.
    #[test]
    fn every_band_is_worked_once_and_the_first_error_is_returned() {
        let (w, h) = (5usize, 97usize);
        let runners: Vec<Runner> = vec![
            on_new_threads,
            #[cfg(feature = "parallel")]
            on_pool,
        ];
        for (run, threads) in runners
            .into_iter()
            .flat_map(|run| [1, 2, 3, 7, 200].map(|t| (run, t)))
        {
            for align in [1, 8] {
                let mut data = vec![0u8; w * h];
                let mut dst = ImageMut {
                    data: &mut data,
                    width: w as u32,
                    height: h as u32,
                    stride: w,
                    channels: 1,
                };
                let result = in_bands_on(run, &mut dst, threads, align, |first, band| {
                    assert!(first % align == 0, "a band at row {first}");
                    band.data.iter_mut().for_each(|v| *v += 1);
                    match first {
                        f if f >= 60 => Err(Error::invalid("late", "a band from row 60 on")),
                        f if f >= 30 => Err(Error::invalid("early", "a band from row 30 on")),
                        _ => Ok(()),
                    }
                });
                assert!(
                    data.iter().all(|&v| v == 1),
                    "{threads} threads, align {align}"
                );
                if threads == 1 {
                    // One band, from row 0.
                    assert!(result.is_ok(), "{result:?}");
                } else {
                    // Several bands, one of them from a row in 30..60 and one from 60 on.
                    let message = format!("{:?}", result.unwrap_err());
                    assert!(
                        message.contains("early") && !message.contains("late"),
                        "{threads} threads, align {align}: {message}"
                    );
                }
            }
        }
    }

    #[test]
    fn short_maps_and_bad_layouts_are_errors() {
        let data = [0u8; 12];
        let src = ImageRef {
            data: &data,
            width: 4,
            height: 3,
            stride: 4,
            channels: 1,
        };
        let mut out = [0u8; 12];
        let mut dst = ImageMut {
            data: &mut out,
            width: 4,
            height: 3,
            stride: 4,
            channels: 1,
        };
        let (i, b) = (Interpolation::Nearest, Border::Replicate);
        assert!(remap_parallel(&src, &[0.0; 11], &[0.0; 12], &mut dst, i, b, 2).is_err());
        assert!(remap_fixed_parallel(&src, &[0; 23], &[0; 12], &mut dst, i, b, 2).is_err());
        dst.stride = 3;
        assert!(remap_parallel(&src, &[0.0; 12], &[0.0; 12], &mut dst, i, b, 2).is_err());
    }
}
