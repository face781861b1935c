//! Dense undistortion and distortion maps, written into caller-provided slices.
//!
//! A map holds, for each pixel of an output image (row-major, `width · height` entries per
//! axis), the position in the input image to sample, in pixels (centres at integers): what
//! OpenCV's `initUndistortRectifyMap` makes and `remap` consumes. Two directions:
//!
//! - [`Camera::undistort_map`]: for each pixel of the undistorted output (seen by an
//!   [`OutputCamera`]), where to sample this camera's distorted image. The forward model
//!   only, so every output pixel gets a position.
//! - [`Camera::distort_map`]: for each pixel of this camera's distorted image, where to sample
//!   a pinhole image; used to synthesize distorted images. Needs the inverse, so pixels that
//!   cannot be undistorted get NaN.
//!
//! The fixed-point forms of OpenCV (`CV_16SC2` + `CV_16UC1`) are in [`Camera::undistort_map_fixed`].
//! The output camera of an undistorted image (OpenCV's `getOptimalNewCameraMatrix`) is
//! [`Camera::optimal_new_intrinsics`], with its [`NewIntrinsics`] and [`Roi`].
//!
//! Layer: the tables. Uses the core; [`remap`](mod@crate::remap) consumes what it makes.

use crate::batch::LANES;
use crate::dispatch::simd_dispatched;
use crate::error::{ensure_capacity, ensure_finite, ensure_positive};
use crate::inverse::BatchReport;
use crate::{Camera, Criteria, Error, ImageSize, Intrinsics, Real};

pub use crate::optimal::{NewIntrinsics, Roi};

/// The pinhole camera of a map's undistorted side: intrinsics and a rectifying rotation
/// (OpenCV's `newCameraMatrix` and `R`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OutputCamera<T: Real = f64> {
    /// Intrinsics of the undistorted image.
    pub intrinsics: Intrinsics<T>,
    /// Rotation from the distorted camera's frame to the output's, row-major (`R` of
    /// `cv::stereoRectify`); the identity for plain undistortion.
    pub rotation: [[T; 3]; 3],
}

impl OutputCamera<f64> {
    /// The same output in f32, each value rounded to the nearest f32.
    #[must_use]
    pub fn to_f32(&self) -> OutputCamera<f32> {
        OutputCamera {
            intrinsics: self.intrinsics.to_f32(),
            rotation: self.rotation.map(|row| row.map(|v| v as f32)),
        }
    }
}

impl<T: Real> OutputCamera<T> {
    /// The identity rotation.
    pub const IDENTITY: [[T; 3]; 3] = [
        [T::ONE, T::ZERO, T::ZERO],
        [T::ZERO, T::ONE, T::ZERO],
        [T::ZERO, T::ZERO, T::ONE],
    ];

    /// An output with these intrinsics and no rotation.
    #[must_use]
    pub fn new(intrinsics: Intrinsics<T>) -> Self {
        OutputCamera {
            intrinsics,
            rotation: Self::IDENTITY,
        }
    }

    /// The same intrinsics as `camera` (as `cv::undistort` does by default).
    #[must_use]
    pub fn same_as(camera: &Camera<T>) -> Self {
        Self::new(*camera.intrinsics())
    }

    /// `(K·R)⁻¹`, row-major: output pixel (homogeneous) → ray in the distorted camera.
    pub(crate) fn pixel_to_ray(&self) -> Result<[[T; 3]; 3], Error> {
        let k = &self.intrinsics;
        ensure_positive("new_fx", k.fx)?;
        ensure_positive("new_fy", k.fy)?;
        ensure_finite("new_cx", k.cx)?;
        ensure_finite("new_cy", k.cy)?;
        for &v in self.rotation.iter().flatten() {
            ensure_finite("rotation", v)?;
        }
        // K⁻¹ = [[1/fx, 0, -cx/fx], [0, 1/fy, -cy/fy], [0, 0, 1]]; (K·R)⁻¹ = Rᵀ·K⁻¹ for a
        // rotation, but R is inverted in general so that any invertible matrix works.
        let k_inv = [
            [T::ONE / k.fx, T::ZERO, -k.cx / k.fx],
            [T::ZERO, T::ONE / k.fy, -k.cy / k.fy],
            [T::ZERO, T::ZERO, T::ONE],
        ];
        let r_inv =
            invert3(&self.rotation).ok_or(Error::invalid("rotation", "must be invertible"))?;
        Ok(multiply3(&r_inv, &k_inv))
    }

    /// `K·R`, row-major: ray in the distorted camera → output pixel (homogeneous).
    fn ray_to_pixel(&self) -> Result<[[T; 3]; 3], Error> {
        let inverse = self.pixel_to_ray()?;
        invert3(&inverse).ok_or(Error::invalid("rotation", "must be invertible"))
    }
}

fn multiply3<T: Real>(a: &[[T; 3]; 3], b: &[[T; 3]; 3]) -> [[T; 3]; 3] {
    let mut m = [[T::ZERO; 3]; 3];
    for (i, row) in m.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
        }
    }
    m
}

fn invert3<T: Real>(m: &[[T; 3]; 3]) -> Option<[[T; 3]; 3]> {
    let c = |i: usize, j: usize| {
        let (r0, r1) = ((i + 1) % 3, (i + 2) % 3);
        let (c0, c1) = ((j + 1) % 3, (j + 2) % 3);
        m[r0][c0] * m[r1][c1] - m[r0][c1] * m[r1][c0]
    };
    let det = m[0][0] * c(0, 0) + m[0][1] * c(0, 1) + m[0][2] * c(0, 2);
    if det == T::ZERO || !det.is_finite() {
        return None;
    }
    let mut inv = [[T::ZERO; 3]; 3];
    for (i, row) in inv.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = c(j, i) / det; // adjugate: transposed cofactors
        }
    }
    Some(inv)
}

/// Checks a map pair of `size`, rows `stride` entries apart, against the lengths of its two
/// planes; returns the entries one plane spans.
fn map_len(size: ImageSize, stride: usize, map_x: usize, map_y: usize) -> Result<usize, Error> {
    let n = crate::remap::map_entries(size.width(), size.height(), stride)?;
    ensure_capacity(n, map_x)?;
    ensure_capacity(n, map_y)?;
    Ok(n)
}

impl<T: Real> Camera<T> {
    /// Where each pixel of the undistorted `size` image seen by `output` samples this
    /// camera's distorted image: OpenCV's `initUndistortRectifyMap(K, D, R, newK, size,
    /// CV_32FC1)`, computed in `T` and stored as `f32`. The forward model only: every pixel
    /// gets a finite position (which may lie outside the source image).
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] for a bad output camera (non-finite, focal
    /// lengths not above zero, singular rotation); [`Error::BufferTooSmall`] when a map holds
    /// fewer than `width · height` entries.
    pub fn undistort_map(
        &self,
        output: &OutputCamera<T>,
        size: ImageSize,
        map_x: &mut [f32],
        map_y: &mut [f32],
    ) -> Result<(), Error> {
        undistort_map_dispatched(self, output, size, size.width() as usize, map_x, map_y)
    }

    /// [`Camera::undistort_map`] into maps whose rows are `stride` entries apart (a view into
    /// a larger map, or a `cv::Mat` with padded rows): entry `v · stride + u` is pixel
    /// `(u, v)`'s; the entries between rows are left as they are.
    ///
    /// # Errors
    /// As [`Camera::undistort_map`]; [`Error::InvalidArgument`] for a stride below the width.
    pub fn undistort_map_strided(
        &self,
        output: &OutputCamera<T>,
        size: ImageSize,
        stride: usize,
        map_x: &mut [f32],
        map_y: &mut [f32],
    ) -> Result<(), Error> {
        undistort_map_dispatched(self, output, size, stride, map_x, map_y)
    }

    /// [`Camera::undistort_map`] in OpenCV's fixed-point form, the `CV_16SC2` + `CV_16UC1`
    /// pair that `cv::remap` takes: with `iu = round(u·32)` and `iv = round(v·32)` (ties to
    /// even, as `cvRound`), `xy[2i..2i+2] = (iu >> 5, iv >> 5)` saturated to `i16`, and
    /// `frac[i] = (iv & 31)·32 + (iu & 31)`. `xy` holds `2·width·height` values.
    ///
    /// # Errors
    /// As [`Camera::undistort_map`].
    pub fn undistort_map_fixed(
        &self,
        output: &OutputCamera<T>,
        size: ImageSize,
        xy: &mut [i16],
        frac: &mut [u16],
    ) -> Result<(), Error> {
        self.undistort_map_fixed_strided(output, size, size.width() as usize, xy, frac)
    }

    /// [`Camera::undistort_map_fixed`] into maps whose rows are `stride` pixels apart:
    /// `frac[v · stride + u]` and `xy[2 · (v · stride + u)..][..2]` are pixel `(u, v)`'s.
    ///
    /// # Errors
    /// As [`Camera::undistort_map_strided`].
    pub fn undistort_map_fixed_strided(
        &self,
        output: &OutputCamera<T>,
        size: ImageSize,
        stride: usize,
        xy: &mut [i16],
        frac: &mut [u16],
    ) -> Result<(), Error> {
        let saturate = |v: i32| v.clamp(i32::from(i16::MIN), i32::from(i16::MAX)) as i16;
        fixed_map_dispatched(self, output, size, stride, xy, frac, saturate)
    }

    /// The 32-bit twin of [`Camera::undistort_map_fixed`], for images wider or taller than
    /// 32767 px (where OpenCV's 16-bit map overflows; OpenCV issues 7544, 26860): the same
    /// layout with `i32` coordinates.
    ///
    /// # Errors
    /// As [`Camera::undistort_map`].
    pub fn undistort_map_fixed32(
        &self,
        output: &OutputCamera<T>,
        size: ImageSize,
        xy: &mut [i32],
        frac: &mut [u16],
    ) -> Result<(), Error> {
        fixed_map_dispatched(self, output, size, size.width() as usize, xy, frac, |v| v)
    }

    /// Calls `write(index, us, vs)` with the source positions of the output pixels from
    /// `index` on (row-major, rows `stride` entries apart), a chunk at a time.
    /// Positions are computed a chunk of [`LANES`] pixels at a time, in loops the compiler
    /// vectorizes.
    #[inline(always)]
    fn for_each_undistorted_source(
        &self,
        output: &OutputCamera<T>,
        size: ImageSize,
        stride: usize,
        write: &mut impl FnMut(usize, &[T], &[T]),
    ) -> Result<(), Error> {
        let ray = output.pixel_to_ray()?;
        // Without rotation the ray's third coordinate is 1: no division per pixel.
        if ray[2] == [T::ZERO, T::ZERO, T::ONE] {
            self.for_each_source_in_rows::<false>(&ray, size, stride, write);
        } else {
            self.for_each_source_in_rows::<true>(&ray, size, stride, write);
        }
        Ok(())
    }

    #[inline(always)]
    fn for_each_source_in_rows<const PROJECTIVE: bool>(
        &self,
        ray: &[[T; 3]; 3],
        size: ImageSize,
        stride: usize,
        write: &mut impl FnMut(usize, &[T], &[T]),
    ) {
        let width = size.width() as usize;
        let mut lane_offsets = [T::ZERO; LANES];
        for (k, o) in lane_offsets.iter_mut().enumerate() {
            *o = T::from_usize(k);
        }
        for row in 0..size.height() as usize {
            let v = T::from_usize(row);
            for start in (0..width).step_by(LANES) {
                let u0 = T::from_usize(start);
                let (mut su, mut sv) = ([T::ZERO; LANES], [T::ZERO; LANES]);
                for k in 0..LANES {
                    (su[k], sv[k]) = self.source_of_ray::<PROJECTIVE>(ray, u0 + lane_offsets[k], v);
                }
                let len = LANES.min(width - start);
                write(row * stride + start, &su[..len], &sv[..len]);
            }
        }
    }

    /// The source position of output pixel `(u, v)`, given `ray = (K·R)⁻¹` of the output.
    #[inline(always)]
    pub(crate) fn source_of(&self, ray: &[[T; 3]; 3], u: T, v: T) -> (T, T) {
        self.source_of_ray::<true>(ray, u, v)
    }

    /// [`Camera::source_of`]; `PROJECTIVE = false` when the ray's third row is `(0, 0, 1)`.
    #[inline(always)]
    fn source_of_ray<const PROJECTIVE: bool>(&self, ray: &[[T; 3]; 3], u: T, v: T) -> (T, T) {
        let mut x = ray[0][0] * u + ray[0][1] * v + ray[0][2];
        let mut y = ray[1][0] * u + ray[1][1] * v + ray[1][2];
        if PROJECTIVE {
            let w = T::ONE / (ray[2][0] * u + ray[2][1] * v + ray[2][2]);
            (x, y) = (x * w, y * w);
        }
        let (dx, dy) = self.distortion().displacement_xy(x, y);
        self.pixel_xy(x + dx, y + dy)
    }

    /// Where each pixel of this camera's distorted `size` image samples a pinhole image seen
    /// by `source`: the inverse model, then `source`'s projection. Used to render distorted
    /// images from pinhole ones. Pixels that cannot be undistorted get NaN (remap gives them
    /// the border value) and are counted in the report.
    ///
    /// # Errors
    /// As [`Camera::undistort_map`].
    pub fn distort_map(
        &self,
        source: &OutputCamera<T>,
        size: ImageSize,
        map_x: &mut [f32],
        map_y: &mut [f32],
    ) -> Result<BatchReport<T>, Error> {
        self.distort_map_strided(source, size, size.width() as usize, map_x, map_y)
    }

    /// [`Camera::distort_map`] into maps whose rows are `stride` entries apart, as
    /// [`Camera::undistort_map_strided`].
    ///
    /// # Errors
    /// As [`Camera::undistort_map_strided`].
    pub fn distort_map_strided(
        &self,
        source: &OutputCamera<T>,
        size: ImageSize,
        stride: usize,
        map_x: &mut [f32],
        map_y: &mut [f32],
    ) -> Result<BatchReport<T>, Error> {
        /// Pixels undistorted at a time, in a stack buffer.
        const BLOCK: usize = 64;
        map_len(size, stride, map_x.len(), map_y.len())?;
        let project = source.ray_to_pixel()?;
        let criteria = Criteria::default();
        let mut report = BatchReport::default();
        let width = size.width() as usize;
        let mut block = [T::vec2(T::ZERO, T::ZERO); BLOCK];
        for row in 0..size.height() as usize {
            for start in (0..width).step_by(BLOCK) {
                let len = BLOCK.min(width - start);
                let points = &mut block[..len];
                for (k, p) in points.iter_mut().enumerate() {
                    *p = T::vec2(T::from_usize(start + k), T::from_usize(row));
                }
                let part = self.undistort_pixels_in_place(points, &criteria);
                report.merge(&part);
                for (k, p) in points.iter().enumerate() {
                    let (x, y) = T::xy(self.to_normalized(*p));
                    let r = &project;
                    let w = T::ONE / (r[2][0] * x + r[2][1] * y + r[2][2]);
                    let u = (r[0][0] * x + r[0][1] * y + r[0][2]) * w;
                    let v = (r[1][0] * x + r[1][1] * y + r[1][2]) * w;
                    let i = row * stride + start + k;
                    map_x[i] = u.to_f64() as f32;
                    map_y[i] = v.to_f64() as f32;
                }
            }
        }
        Ok(report)
    }
}

simd_dispatched! {
    // The closure is written in the dispatched body, so that each copy has its own.
    fn undistort_map_dispatched<T: Real>(
        camera: &Camera<T>,
        output: &OutputCamera<T>,
        size: ImageSize,
        stride: usize,
        map_x: &mut [f32],
        map_y: &mut [f32],
    ) -> Result<(), Error> {
        map_len(size, stride, map_x.len(), map_y.len())?;
        let mut write = |i: usize, us: &[T], vs: &[T]| {
            store_f32(&mut map_x[i..i + us.len()], us);
            store_f32(&mut map_y[i..i + vs.len()], vs);
        };
        camera.for_each_undistorted_source(output, size, stride, &mut write)
    }

    /// The fixed-point map with integer parts narrowed to `I` by `narrow`.
    fn fixed_map_dispatched<T: Real, I: Copy, N: Fn(i32) -> I>(
        camera: &Camera<T>,
        output: &OutputCamera<T>,
        size: ImageSize,
        stride: usize,
        xy: &mut [I],
        frac: &mut [u16],
        narrow: N,
    ) -> Result<(), Error> {
        let n = map_len(size, stride, xy.len() / 2, frac.len())?;
        ensure_capacity(2 * n, xy.len())?;
        let mut write = |i: usize, us: &[T], vs: &[T]| {
            let len = us.len();
            store_fixed(
                &mut xy[2 * i..2 * (i + len)],
                &mut frac[i..i + len],
                (us, vs),
                &narrow,
            );
        };
        camera.for_each_undistorted_source(output, size, stride, &mut write)
    }
}

/// Fractional bits of OpenCV's fixed-point maps (`INTER_BITS`).
pub const FIXED_BITS: u32 = 5;

/// `(round(u·32), round(v·32), frac)` of OpenCV's fixed-point maps, saturated to `i32`.
#[inline(always)]
pub(crate) fn fixed_point<T: Real>(u: T, v: T) -> (i32, i32, u16) {
    let scale = T::from_u32(1u32 << FIXED_BITS);
    // Plain arithmetic that vectorizes, where the saturating `as` cast does not: `max` takes
    // NaN to the lowest value; within the clamp, the rounding ties to even.
    let to_int = |t: T| {
        let clamped = (t * scale)
            .to_f64()
            .max(f64::from(i32::MIN))
            .min(f64::from(i32::MAX));
        crate::numeric::rounded_low_bits(clamped) as i32
    };
    let (iu, iv) = (to_int(u), to_int(v));
    let mask = (1 << FIXED_BITS) - 1;
    let frac = ((iv & mask) << FIXED_BITS) + (iu & mask);
    (iu, iv, frac as u16)
}

/// The fixed-point entries of positions `(us[k], vs[k])` into `xy[2k..2k + 2]` and
/// `frac[k]`. A full chunk stores with a fixed length, as [`store_f32`].
#[inline(always)]
fn store_fixed<T: Real, I: Copy>(
    xy: &mut [I],
    frac: &mut [u16],
    (us, vs): (&[T], &[T]),
    narrow: &impl Fn(i32) -> I,
) {
    let store = |xy: &mut [I], frac: &mut [u16], us: &[T], vs: &[T]| {
        for (((pair, f), &u), &v) in xy.chunks_exact_mut(2).zip(frac).zip(us).zip(vs) {
            let (iu, iv, fraction) = fixed_point(u, v);
            (pair[0], pair[1], *f) = (narrow(iu >> FIXED_BITS), narrow(iv >> FIXED_BITS), fraction);
        }
    };
    if let (Ok(xy), Ok(frac), Ok(us), Ok(vs)) = (
        <&mut [I; 2 * LANES]>::try_from(&mut *xy),
        <&mut [u16; LANES]>::try_from(&mut *frac),
        <&[T; LANES]>::try_from(us),
        <&[T; LANES]>::try_from(vs),
    ) {
        return store(xy, frac, us, vs);
    }
    store(xy, frac, us, vs);
}

/// `dst[k] = src[k] as f32`. A full chunk copies with a fixed length: a slice copy of
/// unknown length becomes a call to `memmove` (for `f32`), which cost more than the copy.
#[inline(always)]
fn store_f32<T: Real>(dst: &mut [f32], src: &[T]) {
    if let (Ok(dst), Ok(src)) = (
        <&mut [f32; LANES]>::try_from(&mut *dst),
        <&[T; LANES]>::try_from(src),
    ) {
        for (d, s) in dst.iter_mut().zip(src) {
            *d = s.to_f64() as f32;
        }
        return;
    }
    for (d, s) in dst.iter_mut().zip(src) {
        *d = s.to_f64() as f32;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampler::SplitMix64;

    /// `fixed_point` as plainly written: round ties to even, NaN to `i32::MIN`, saturate.
    fn reference<T: Real>(u: T, v: T) -> (i32, i32, u16) {
        let to_int = |t: T| {
            let r = (t * T::from_f64(32.0)).round_ties_even().to_f64();
            if r.is_nan() {
                i32::MIN
            } else {
                r.clamp(f64::from(i32::MIN), f64::from(i32::MAX)) as i32
            }
        };
        let (iu, iv) = (to_int(u), to_int(v));
        (iu, iv, (((iv & 31) << 5) + (iu & 31)) as u16)
    }

    fn edge_values() -> Vec<f64> {
        let mut values = vec![
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            1e300,
            -1e300,
            0.0,
            -0.0,
            f64::from(i32::MAX) / 32.0,
            f64::from(i32::MIN) / 32.0,
            (f64::from(i32::MAX) + 1.0) / 32.0,
            (f64::from(i32::MIN) - 1.0) / 32.0,
        ];
        // Ties between two 1/32 steps, on both sides of zero, and their neighbours.
        for k in -70..70 {
            let tie = (f64::from(k) + 0.5) / 32.0;
            values.extend([tie, tie + 1e-9, tie - 1e-9]);
        }
        let mut rng = SplitMix64::new(3);
        values.extend((0..2000).map(|_| rng.next_f64() * 8000.0 - 4000.0));
        values
    }

    #[test]
    fn fixed_point_rounds_ties_to_even_and_saturates_like_the_plain_definition() {
        let values = edge_values();
        for pair in values.windows(2) {
            let (u, v) = (pair[0], pair[1]);
            assert_eq!(fixed_point(u, v), reference(u, v), "f64 ({u}, {v})");
            let (u, v) = (u as f32, v as f32);
            assert_eq!(fixed_point(u, v), reference(u, v), "f32 ({u}, {v})");
        }
        assert_eq!(fixed_point(f64::NAN, 1e300).0, i32::MIN);
        assert_eq!(fixed_point(0.5 / 32.0, 1.5 / 32.0), (0, 2, 2 << 5));
    }
}
