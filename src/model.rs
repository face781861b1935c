//! The forward Brown-Conrady model and its analytic Jacobian.
//!
//! For a normalized ideal point `(x, y)` with `r² = x² + y²`, the paper's equation (OpenCV's
//! plumb-bob model for these five coefficients):
//!
//! ```text
//! radial = 1 + k1·r² + k2·r⁴ + k3·r⁶
//! x_d = x·radial + 2·p1·x·y + p2·(r² + 2·x²)
//! y_d = y·radial + p1·(r² + 2·y²) + 2·p2·x·y
//! ```
//!
//! Layer: the core. Uses [`crate::camera`]; its functions are methods of [`crate::Distortion`]
//! and [`crate::Camera`].

use crate::batch::{map_chunks_in_place, map_chunks_into, ChunkKernel, FiniteProbe, Interleaved};
use crate::dispatch::{simd_dispatched, vector_bytes};
use crate::{Camera, Distortion, Error, Real};

/// The displacement of one normalized point and the model's Jacobian there.
///
/// The Jacobian of this model is symmetric (`∂x_d/∂y = ∂y_d/∂x`), so three entries suffice.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Local<T> {
    /// `x_d - x`.
    pub dx: T,
    /// `y_d - y`.
    pub dy: T,
    /// `∂x_d/∂x`.
    pub j00: T,
    /// `∂x_d/∂y = ∂y_d/∂x`.
    pub j01: T,
    /// `∂y_d/∂y`.
    pub j11: T,
}

impl<T: Real> Local<T> {
    /// Determinant of the Jacobian.
    #[inline(always)]
    pub fn determinant(&self) -> T {
        self.j00 * self.j11 - self.j01 * self.j01
    }
}

impl<T: Real> Distortion<T> {
    /// No distortion.
    pub const NONE: Self = Distortion {
        k1: T::ZERO,
        k2: T::ZERO,
        k3: T::ZERO,
        p1: T::ZERO,
        p2: T::ZERO,
    };

    /// `x_d - x`, `y_d - y`, evaluated without forming `x_d` so that small displacements
    /// keep their relative precision.
    #[inline(always)]
    pub(crate) fn displacement_xy(&self, x: T, y: T) -> (T, T) {
        let x2 = x * x;
        let y2 = y * y;
        let xy = x * y;
        let r2 = x2 + y2;
        let radial_excess = r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3));
        let (tx, ty) = self.tangential_terms(x2, y2, xy, r2);
        (x * radial_excess + tx, y * radial_excess + ty)
    }

    /// The tangential part of the displacement alone.
    #[inline(always)]
    pub(crate) fn tangential_xy(&self, x: T, y: T) -> (T, T) {
        let x2 = x * x;
        let y2 = y * y;
        self.tangential_terms(x2, y2, x * y, x2 + y2)
    }

    #[inline(always)]
    fn tangential_terms(&self, x2: T, y2: T, xy: T, r2: T) -> (T, T) {
        let two_xy = xy + xy;
        (
            self.p1 * two_xy + self.p2 * (r2 + x2 + x2),
            self.p1 * (r2 + y2 + y2) + self.p2 * two_xy,
        )
    }

    /// The Jacobian's three distinct entries `(∂x_d/∂x, ∂x_d/∂y = ∂y_d/∂x, ∂y_d/∂y)`.
    #[inline(always)]
    pub(crate) fn jacobian_xy(&self, x: T, y: T) -> (T, T, T) {
        let x2 = x * x;
        let y2 = y * y;
        let xy = x * y;
        let r2 = x2 + y2;
        let radial = T::ONE + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3));
        // d(radial)/d(r²), doubled: ∂radial/∂x = 2x·slope.
        let three = T::from_f64(3.0);
        let slope2 = T::TWO * (self.k1 + r2 * (T::TWO * self.k2 + three * r2 * self.k3));
        let two_p1 = self.p1 + self.p1;
        let two_p2 = self.p2 + self.p2;
        (
            radial + x2 * slope2 + two_p1 * y + three * two_p2 * x,
            xy * slope2 + two_p1 * x + two_p2 * y,
            radial + y2 * slope2 + three * two_p1 * y + two_p2 * x,
        )
    }

    /// Displacement and Jacobian at one normalized point.
    #[inline(always)]
    pub(crate) fn local(&self, x: T, y: T) -> Local<T> {
        let (dx, dy) = self.displacement_xy(x, y);
        let (j00, j01, j11) = self.jacobian_xy(x, y);
        Local {
            dx,
            dy,
            j00,
            j01,
            j11,
        }
    }

    /// Distorts a normalized ideal point.
    ///
    /// See also [`Distortion::jacobian`], and [`Camera::undistort_normalized`] for the inverse.
    #[must_use]
    #[inline(always)]
    pub fn distort(&self, point: T::Vec2) -> T::Vec2 {
        let (x, y) = T::xy(point);
        let (dx, dy) = self.displacement_xy(x, y);
        T::vec2(x + dx, y + dy)
    }

    /// `distort(p) - p`: how far the model moves a normalized point.
    #[must_use]
    #[inline(always)]
    pub fn displacement(&self, point: T::Vec2) -> T::Vec2 {
        let (x, y) = T::xy(point);
        let (dx, dy) = self.displacement_xy(x, y);
        T::vec2(dx, dy)
    }

    /// The analytic 2×2 Jacobian `∂(x_d, y_d)/∂(x, y)` at a normalized ideal point.
    #[must_use]
    #[inline(always)]
    pub fn jacobian(&self, point: T::Vec2) -> T::Mat2 {
        let (x, y) = T::xy(point);
        let l = self.local(x, y);
        T::mat2(l.j00, l.j01, l.j01, l.j11)
    }
}

impl<T: Real> Camera<T> {
    /// Distorts a normalized ideal point (the camera's [`Distortion::distort`]).
    #[must_use]
    #[inline(always)]
    pub fn distort_normalized(&self, point: T::Vec2) -> T::Vec2 {
        self.distortion().distort(point)
    }

    /// Ideal (undistorted) pixel → distorted pixel, as `cv::projectPoints` with the camera
    /// at the origin maps the point `((u - cx) / fx, (v - cy) / fy, 1)`.
    ///
    /// NaN in gives NaN out; see [`Camera::distort_pixels`] for the checked batch form.
    #[must_use]
    #[inline(always)]
    pub fn distort_pixel(&self, ideal: T::Vec2) -> T::Vec2 {
        self.to_pixel(self.distort_normalized(self.to_normalized(ideal)))
    }

    /// `|distort_pixel(p) - p|` in pixels, computed from the displacement itself so that it
    /// stays exact for small shifts far from the origin.
    #[must_use]
    #[inline(always)]
    pub fn displacement_px(&self, ideal: T::Vec2) -> T {
        self.normalized_length_px(self.distortion().displacement(self.to_normalized(ideal)))
    }

    /// The length in pixels of a normalized offset.
    #[inline(always)]
    pub(crate) fn normalized_length_px(&self, offset: T::Vec2) -> T {
        let (dx, dy) = T::xy(offset);
        let k = self.intrinsics();
        let (du, dv) = (k.fx * dx, k.fy * dy);
        (du * du + dv * dv).sqrt()
    }

    /// The Jacobian of [`Camera::distort_pixel`]: `∂(u_d, v_d)/∂(u, v)`.
    #[must_use]
    pub fn pixel_jacobian(&self, ideal: T::Vec2) -> T::Mat2 {
        let (x, y) = T::xy(self.to_normalized(ideal));
        let l = self.distortion().local(x, y);
        let k = self.intrinsics();
        let ratio = k.fx / k.fy;
        T::mat2(l.j00, l.j01 * ratio, l.j01 / ratio, l.j11)
    }

    /// Distorts a batch of ideal pixels into `output` (which may be longer than `input`).
    ///
    /// # Errors
    /// [`Error::BufferTooSmall`] when `output` is shorter than `input`;
    /// [`Error::InvalidArgument`] when an input point is not finite or lands at infinity
    /// (all points are still written, those as NaN or infinity).
    pub fn distort_pixels(&self, input: &[T::Vec2], output: &mut [T::Vec2]) -> Result<(), Error> {
        distort_pixels_dispatched(self, input, output)
    }

    /// [`Camera::distort_pixels`] compiled for the caller's instructions, in chunks that fill
    /// four vector registers of `vector_bytes`.
    #[inline(always)]
    pub(crate) fn distort_batch_for(
        &self,
        input: &[T::Vec2],
        output: &mut [T::Vec2],
        vector_bytes: usize,
    ) -> Result<(), Error> {
        match chunk_points::<T>(vector_bytes) {
            ..=4 => self.distort_batch::<4, 8>(input, output),
            8 => self.distort_batch::<8, 16>(input, output),
            _ => self.distort_batch::<16, 32>(input, output),
        }
    }

    /// Distorts a batch of ideal pixels in place.
    ///
    /// # Errors
    /// As [`Camera::distort_pixels`].
    pub fn distort_pixels_in_place(&self, points: &mut [T::Vec2]) -> Result<(), Error> {
        distort_pixels_in_place_dispatched(self, points)
    }

    /// [`Camera::distort_pixels_in_place`] as [`Camera::distort_batch_for`].
    #[inline(always)]
    pub(crate) fn distort_batch_in_place_for(
        &self,
        points: &mut [T::Vec2],
        vector_bytes: usize,
    ) -> Result<(), Error> {
        match chunk_points::<T>(vector_bytes) {
            ..=4 => self.distort_batch_in_place::<4, 8>(points),
            8 => self.distort_batch_in_place::<8, 16>(points),
            _ => self.distort_batch_in_place::<16, 32>(points),
        }
    }

    /// [`Camera::distort_pixels`] in chunks of `P` points (`C = 2·P` coordinates).
    #[inline(always)]
    fn distort_batch<const P: usize, const C: usize>(
        &self,
        input: &[T::Vec2],
        output: &mut [T::Vec2],
    ) -> Result<(), Error> {
        let mut kernel = ForwardKernel {
            camera: self,
            probe: FiniteProbe::new(),
        };
        map_chunks_into::<T, Interleaved<T, P, C>, P>(input, output, &mut kernel)?;
        kernel.probe.finish("points")
    }

    /// [`Camera::distort_pixels_in_place`] in chunks of `P` points.
    #[inline(always)]
    fn distort_batch_in_place<const P: usize, const C: usize>(
        &self,
        points: &mut [T::Vec2],
    ) -> Result<(), Error> {
        let mut kernel = ForwardKernel {
            camera: self,
            probe: FiniteProbe::new(),
        };
        map_chunks_in_place::<T, Interleaved<T, P, C>, P>(points, &mut kernel);
        kernel.probe.finish("points")
    }

    /// The forward model on interleaved coordinates: lane `i` holds x where `i` is even
    /// and y where it is odd, and its partner coordinate is at `i ^ 1`. Each line is the
    /// same arithmetic as [`Distortion::displacement_xy`] and [`Camera::pixel_xy`] in the
    /// same order (up to commuting), so the batch equals [`Camera::distort_pixel`] to the
    /// bit; it needs no split of the coordinates and vectorizes in memory order.
    #[inline(always)]
    fn distort_chunk<const P: usize, const C: usize>(
        &self,
        chunk: &mut Interleaved<T, P, C>,
        probe: &mut FiniteProbe<T, C>,
    ) {
        let k = self.intrinsics();
        let d = self.distortion();
        let per_axis =
            |x: T, y: T| core::array::from_fn::<T, C, _>(|i| if i % 2 == 0 { x } else { y });
        let centre = per_axis(k.cx, k.cy);
        let focal = per_axis(k.fx, k.fy);
        let (ix, iy) = self.inverse_focal();
        let inv_focal = per_axis(ix, iy);
        // x: p1·2xy + p2·(r² + 2x²); y: p2·2xy + p1·(r² + 2y²).
        let cross = per_axis(d.p1, d.p2);
        let along = per_axis(d.p2, d.p1);
        let v = &mut chunk.v;
        let mut n = [T::ZERO; C];
        for i in 0..C {
            n[i] = (v[i] - centre[i]) * inv_focal[i];
        }
        let mut sq = [T::ZERO; C];
        for i in 0..C {
            sq[i] = n[i] * n[i];
        }
        for i in 0..C {
            let r2 = sq[i] + sq[i ^ 1];
            let two_xy = n[i] * n[i ^ 1] + n[i] * n[i ^ 1];
            let radial_excess = r2 * (d.k1 + r2 * (d.k2 + r2 * d.k3));
            let tangential = cross[i] * two_xy + along[i] * (r2 + sq[i] + sq[i]);
            v[i] = focal[i] * (n[i] + (n[i] * radial_excess + tangential)) + centre[i];
        }
        probe.feed(chunk);
    }
}

/// [`Camera::distort_chunk`] with its arguments, for the chunk loops.
struct ForwardKernel<'a, T: Real, const C: usize> {
    camera: &'a Camera<T>,
    probe: FiniteProbe<T, C>,
}

impl<T: Real, const P: usize, const C: usize> ChunkKernel<Interleaved<T, P, C>>
    for ForwardKernel<'_, T, C>
{
    #[inline(always)]
    fn apply(&mut self, chunk: &mut Interleaved<T, P, C>) {
        self.camera.distort_chunk(chunk, &mut self.probe);
    }
}

simd_dispatched! {
    fn distort_pixels_dispatched<T: Real>(
        camera: &Camera<T>,
        input: &[T::Vec2],
        output: &mut [T::Vec2],
    ) -> Result<(), Error> {
        camera.distort_batch_for(input, output, vector_bytes!())
    }

    fn distort_pixels_in_place_dispatched<T: Real>(
        camera: &Camera<T>,
        points: &mut [T::Vec2],
    ) -> Result<(), Error> {
        camera.distort_batch_in_place_for(points, vector_bytes!())
    }
}

/// Points of `T` in a chunk of the forward batch: as many as four vector registers of
/// `vector_bytes` hold: 4 f64 or 8 f32 points in SSE2, 8 or 16 in AVX2. For f64 that was the
/// fastest of 4, 8 and 16 points at both widths; f32 in AVX2 measured the same at 8 and 16
/// (the batch is then bound by memory).
#[inline(always)]
const fn chunk_points<T>(vector_bytes: usize) -> usize {
    4 * vector_bytes / (2 * core::mem::size_of::<T>())
}
