//! Running the batch loops with the widest vector instructions the CPU has.
//!
//! The kernels are plain loops over arrays of lanes that the compiler vectorizes for the
//! target it builds for: SSE2 (two f64 lanes) on a default x86-64 build. On x86-64 with
//! `std`, a function defined with [`simd_dispatched!`] is also compiled for AVX2 (four f64
//! lanes), and that copy runs when the CPU has AVX2, detected once at run time. The two
//! copies do the same IEEE operations in the same order (Rust never fuses a multiply and
//! an add on its own), so they give the same results to the bit; unit tests check it.
//!
//! The copies and the detection are made by the `multiversion` crate: calling code compiled
//! for features the build does not assume needs `unsafe`, which this crate forbids in its
//! own code, and `multiversion` makes that call only after the check.

/// Defines each function given to it in two copies, as built and for AVX2, with a dispatcher
/// under the function's name (x86-64 with `std`; elsewhere the function as written).
///
/// Only what the body inlines is compiled into the copies, so the loops must be reached
/// through `#[inline(always)]` functions. Closures count as functions of their own: one
/// written in the body is copied with it, but one written elsewhere is a single function
/// shared by both copies, which is not inlined (so the chunk loops take a
/// `batch::ChunkKernel` instead).
macro_rules! simd_dispatched {
    ($($function:item)*) => {
        $(
            #[cfg_attr(
                all(feature = "std", target_arch = "x86_64"),
                multiversion::multiversion(targets("x86_64+avx2"))
            )]
            $function
        )*
    };
}

/// The width in bytes of the vector registers that the enclosing copy of a
/// [`simd_dispatched!`] function is compiled for: 32 with AVX2, else 16 (SSE2, or a target
/// that this crate does not tune for).
#[cfg(all(feature = "std", target_arch = "x86_64"))]
macro_rules! vector_bytes {
    () => {
        if multiversion::target::target_cfg_f!(target_feature = "avx2") {
            32
        } else {
            16
        }
    };
}

#[cfg(not(all(feature = "std", target_arch = "x86_64")))]
macro_rules! vector_bytes {
    () => {
        if cfg!(target_feature = "avx2") {
            32
        } else {
            16
        }
    };
}

pub(crate) use {simd_dispatched, vector_bytes};

#[cfg(test)]
mod tests {
    use crate::sampler::SplitMix64;
    use crate::{Camera, Criteria, Distortion, ImageSize, Real};

    /// The benchmark's strong lens on a 1920×1080, 90° camera.
    fn camera<T: Real>() -> Camera<T> {
        let c = T::from_f64;
        let size = ImageSize::new(1920, 1080).expect("size");
        let pinhole = Camera::from_hfov(c(90.0), size, c(959.5), c(539.5)).expect("camera");
        let [k1, k2, k3, p1, p2] = [-0.28, 0.09, -0.012, 0.0007, -0.0004].map(c);
        pinhole
            .with_distortion(Distortion { k1, k2, k3, p1, p2 })
            .expect("camera")
    }

    /// Pixels over and well beyond the image (some outside the valid domain), a NaN and an
    /// infinity; an odd count, so that the batches end in a short chunk.
    fn pixels<T: Real>() -> Vec<T::Vec2> {
        let mut rng = SplitMix64::new(7);
        let mut pixels: Vec<T::Vec2> = (0..3001)
            .map(|_| {
                let u = rng.next_f64() * 4000.0 - 1000.0;
                let v = rng.next_f64() * 3000.0 - 1000.0;
                T::vec2(T::from_f64(u), T::from_f64(v))
            })
            .collect();
        pixels[10] = T::vec2(T::NAN, T::ZERO);
        pixels[20] = T::vec2(T::ZERO, T::INFINITY);
        pixels
    }

    fn bits<T: Real>(points: &[T::Vec2]) -> Vec<[u64; 2]> {
        let bits = |v: T| v.to_f64().to_bits();
        points
            .iter()
            .map(|&p| {
                let (x, y) = T::xy(p);
                [bits(x), bits(y)]
            })
            .collect()
    }

    /// The public batches run the copy for the best instructions this CPU has; the
    /// `*_for` / `undistort_batch*` functions called here are compiled as built (SSE2 chunk
    /// widths passed explicitly).
    fn the_copies_agree<T: Real>() {
        let cam = camera::<T>();
        let input = pixels::<T>();

        let mut dispatched = input.clone();
        let mut built = input.clone();
        let forward = cam.distort_pixels(&input, &mut dispatched);
        assert_eq!(forward, cam.distort_batch_for(&input, &mut built, 16));
        assert_eq!(bits::<T>(&dispatched), bits::<T>(&built));
        let mut in_place = input.clone();
        assert_eq!(forward, cam.distort_pixels_in_place(&mut in_place));
        assert_eq!(bits::<T>(&in_place), bits::<T>(&built));
        let mut in_place = input.clone();
        assert_eq!(forward, cam.distort_batch_in_place_for(&mut in_place, 16));
        assert_eq!(bits::<T>(&in_place), bits::<T>(&built));

        let criteria = Criteria::default();
        let report = cam.undistort_pixels(&input, &mut dispatched, &criteria);
        assert_eq!(report, cam.undistort_batch(&input, &mut built, &criteria));
        let report = report.expect("sizes");
        assert!(
            report.out_of_domain > 0 && report.invalid == 2,
            "{report:?}"
        );
        assert_eq!(bits::<T>(&dispatched), bits::<T>(&built));
        let mut in_place = input.clone();
        assert_eq!(
            report,
            cam.undistort_pixels_in_place(&mut in_place, &criteria)
        );
        assert_eq!(bits::<T>(&in_place), bits::<T>(&built));
        let mut in_place = input.clone();
        assert_eq!(
            report,
            cam.undistort_batch_in_place(&mut in_place, &criteria)
        );
        assert_eq!(bits::<T>(&in_place), bits::<T>(&built));
    }

    /// The dispatched maps against [`Camera::source_of`], pointwise and as built.
    fn the_maps_agree<T: Real>() {
        use crate::maps::OutputCamera;
        use crate::maps::{fixed_point, FIXED_BITS};
        use crate::Intrinsics;

        let cam = camera::<T>();
        let size = ImageSize::new(203, 37).expect("size");
        let n = size.pixel_count();
        let c = T::from_f64;
        let (s, co) = (c(0.1f64.sin()), c(0.1f64.cos()));
        let zoomed = Intrinsics {
            fx: c(700.0),
            fy: c(650.0),
            cx: c(101.0),
            cy: c(18.0),
        };
        let tilted = OutputCamera {
            intrinsics: zoomed,
            rotation: [
                [co, T::ZERO, s],
                [T::ZERO, T::ONE, T::ZERO],
                [-s, T::ZERO, co],
            ],
        };
        for output in [OutputCamera::new(zoomed), tilted] {
            let ray = output.pixel_to_ray().expect("output");
            let (mut mx, mut my) = (vec![0f32; n], vec![0f32; n]);
            cam.undistort_map(&output, size, &mut mx, &mut my)
                .expect("map");
            let (mut xy, mut frac) = (vec![0i32; 2 * n], vec![0u16; n]);
            cam.undistort_map_fixed32(&output, size, &mut xy, &mut frac)
                .expect("map");
            for i in 0..n {
                let (u, v) = (c((i % 203) as f64), c((i / 203) as f64));
                let (su, sv) = cam.source_of(&ray, u, v);
                let f32_bits = |t: T| (t.to_f64() as f32).to_bits();
                assert_eq!(
                    [mx[i].to_bits(), my[i].to_bits()],
                    [f32_bits(su), f32_bits(sv)]
                );
                let (iu, iv, f) = fixed_point(su, sv);
                assert_eq!(
                    (xy[2 * i], xy[2 * i + 1], frac[i]),
                    (iu >> FIXED_BITS, iv >> FIXED_BITS, f)
                );
            }
        }
    }

    #[test]
    fn the_dispatched_maps_equal_the_pointwise_positions_to_the_bit() {
        the_maps_agree::<f64>();
        the_maps_agree::<f32>();
    }

    #[test]
    fn the_dispatched_batches_equal_the_built_ones_to_the_bit_in_f64() {
        the_copies_agree::<f64>();
    }

    #[test]
    fn the_dispatched_batches_equal_the_built_ones_to_the_bit_in_f32() {
        the_copies_agree::<f32>();
    }
}
