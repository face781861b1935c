//! Remap: exact bilinear interpolation, borders, bad inputs, and a distort → undistort round
//! trip of a grid whose lines stay straight.

mod support;

use brown_conrady::maps::OutputCamera;
use brown_conrady::remap::{remap, Border, ImageMut, ImageRef, Interpolation, Sample};
use brown_conrady::sampler::SplitMix64;
use brown_conrady::{Error, ImageSize};

/// A photo-like test image: smooth shading, fine texture and noise, `channels` interleaved.
fn texture(width: u32, height: u32, channels: u32, seed: u64) -> Vec<u8> {
    let mut rng = SplitMix64::new(seed);
    let mut data = Vec::with_capacity((width * height * channels) as usize);
    for v in 0..height {
        for u in 0..width {
            for c in 0..channels {
                let (x, y) = (f64::from(u), f64::from(v));
                let shade = 90.0 + 60.0 * (x / 37.0 + f64::from(c)).sin() * (y / 23.0).cos();
                let fine = 40.0 * ((x * 0.9 + y * 1.7).sin() * (x * 0.31 - y * 0.6).cos());
                let noise = 20.0 * rng.next_f64();
                data.push((shade + fine + noise).clamp(0.0, 255.0) as u8);
            }
        }
    }
    data
}

/// Bilinear interpolation in f64 with a constant border, as the reference.
fn exact_bilinear(src: &ImageRef<'_, u8>, x: f64, y: f64, c: usize, border: f64) -> f64 {
    let (x0, y0) = (x.floor(), y.floor());
    let (ax, ay) = (x - x0, y - y0);
    let at = |xi: f64, yi: f64| {
        if xi < 0.0 || yi < 0.0 || xi >= f64::from(src.width) || yi >= f64::from(src.height) {
            border
        } else {
            f64::from(src.data[yi as usize * src.stride + xi as usize * src.channels as usize + c])
        }
    };
    (1.0 - ay) * ((1.0 - ax) * at(x0, y0) + ax * at(x0 + 1.0, y0))
        + ay * ((1.0 - ax) * at(x0, y0 + 1.0) + ax * at(x0 + 1.0, y0 + 1.0))
}

#[test]
fn bilinear_remap_is_within_one_grey_level_of_exact_interpolation() {
    let (w, h) = (320u32, 240u32);
    let size = ImageSize::new(w, h).unwrap();
    let cam = support::camera::<f64>(
        [250.0, 250.0, 159.5, 119.5],
        [-0.3, 0.09, -0.01, 0.001, -0.0007],
    );
    let n = size.pixel_count();
    let (mut mx, mut my) = (vec![0f32; n], vec![0f32; n]);
    cam.undistort_map(&OutputCamera::same_as(&cam), size, &mut mx, &mut my)
        .unwrap();
    for channels in [1u32, 3, 4] {
        let src_data = texture(w, h, channels, u64::from(channels));
        let src = ImageRef {
            data: &src_data,
            width: w,
            height: h,
            stride: (w * channels) as usize,
            channels,
        };
        // A padded destination stride, to exercise strides.
        let stride = (w * channels) as usize + 7;
        let mut out = vec![0u8; stride * h as usize];
        let mut dst = ImageMut {
            data: &mut out,
            width: w,
            height: h,
            stride,
            channels,
        };
        remap(
            &src,
            &mx,
            &my,
            &mut dst,
            Interpolation::Bilinear,
            Border::Constant(0),
        )
        .unwrap();
        let mut worst = 0.0f64;
        for i in 0..n {
            for c in 0..channels as usize {
                let exact = exact_bilinear(&src, f64::from(mx[i]), f64::from(my[i]), c, 0.0);
                let got = f64::from(
                    out[(i / w as usize) * stride + (i % w as usize) * channels as usize + c],
                );
                worst = worst.max((got - exact).abs());
            }
        }
        assert!(
            worst <= 1.0,
            "{channels} channels: worst {worst} grey levels"
        );
    }
}

#[test]
fn bilinear_remap_of_a_real_photo_is_within_one_grey_level_of_exact_interpolation() {
    let photo = brown_conrady::image::load_from_memory(include_bytes!("data/chelsea.png"))
        .unwrap()
        .to_rgb8();
    let (w, h) = photo.dimensions();
    let size = ImageSize::new(w, h).unwrap();
    let cam = support::camera::<f64>(
        [380.0, 380.0, 225.0, 149.5],
        [-0.27, 0.07, -0.005, 0.0009, -0.0006],
    );
    let n = size.pixel_count();
    let (mut mx, mut my) = (vec![0f32; n], vec![0f32; n]);
    let wide = cam
        .optimal_new_intrinsics(size, 1.0, size)
        .unwrap()
        .intrinsics;
    cam.undistort_map(&OutputCamera::new(wide), size, &mut mx, &mut my)
        .unwrap();
    let src = ImageRef {
        data: photo.as_raw(),
        width: w,
        height: h,
        stride: 3 * w as usize,
        channels: 3,
    };
    let worst = worst_bilinear_error(&src, &mx, &my, w, h);
    assert!(worst <= 1.0, "worst {worst} grey levels");
}

/// Remaps `src` bilinearly (constant border 0) through `(mx, my)` into a tightly packed
/// `width × height` image; returns the worst difference from exact interpolation, in grey
/// levels.
fn worst_bilinear_error(
    src: &ImageRef<'_, u8>,
    mx: &[f32],
    my: &[f32],
    width: u32,
    height: u32,
) -> f64 {
    let channels = src.channels as usize;
    let n = (width * height) as usize;
    let mut out = vec![0u8; channels * n];
    let mut dst = ImageMut {
        data: &mut out,
        width,
        height,
        stride: channels * width as usize,
        channels: src.channels,
    };
    remap(
        src,
        mx,
        my,
        &mut dst,
        Interpolation::Bilinear,
        Border::Constant(0),
    )
    .unwrap();
    let mut worst = 0.0f64;
    for i in 0..n {
        for c in 0..channels {
            let exact = exact_bilinear(src, f64::from(mx[i]), f64::from(my[i]), c, 0.0);
            worst = worst.max((f64::from(out[channels * i + c]) - exact).abs());
        }
    }
    worst
}

#[test]
fn the_last_cell_of_tightly_packed_rgb_blends_like_the_others() {
    // The fast 8-bit blend reads four bytes per neighbour; at the bottom-right cell of a
    // tightly packed RGB image the fourth byte lies past the data, and the per-channel
    // blend takes over. Both must match exact interpolation.
    let (w, h) = (5u32, 4u32);
    let data = texture(w, h, 3, 7);
    let src = ImageRef {
        data: &data,
        width: w,
        height: h,
        stride: 3 * w as usize,
        channels: 3,
    };
    let mx = [3.25f32, 3.9, 0.5, 2.75, 3.999, 1.125];
    let my = [2.5f32, 2.01, 0.5, 2.25, 2.999, 1.875];
    // Half a level of rounding, plus the fast blend's 1/256.
    let worst = worst_bilinear_error(&src, &mx, &my, 6, 1);
    assert!(worst <= 0.51, "worst {worst} grey levels");
}

/// Remaps a one-channel `src` (4 × 3) through the six positions `(mx, my)` into one row.
fn remap_row<S: Sample>(
    src: &[S],
    mx: &[f32; 6],
    my: &[f32; 6],
    interpolation: Interpolation,
    border: Border<S>,
) -> [S; 6] {
    let src = ImageRef {
        data: src,
        width: 4,
        height: 3,
        stride: 4,
        channels: 1,
    };
    let mut out = [S::default(); 6];
    let mut dst = ImageMut {
        data: &mut out,
        width: 6,
        height: 1,
        stride: 6,
        channels: 1,
    };
    remap(&src, mx, my, &mut dst, interpolation, border).unwrap();
    out
}

#[test]
fn borders_nearest_and_odd_maps() {
    let src: Vec<u16> = (0..12).map(|v| v * 1000).collect();
    // Inside, between pixels, far outside, NaN, infinity, just beyond the last pixel.
    let mx = [1.0f32, 1.5, -100.0, f32::NAN, f32::INFINITY, 3.25];
    let my = [1.0f32, 0.5, 1.0, 1.0, 1.0, 2.0];
    // (1.5, 0.5) averages 1000, 2000, 5000, 6000; (3.25, 2) mixes 11000 with the border 9.
    let mixed = (0.75f32 * 11000.0 + 0.25 * 9.0 + 0.5) as u16;
    let bilinear = remap_row(&src, &mx, &my, Interpolation::Bilinear, Border::Constant(9));
    assert_eq!(bilinear, [5000, 3500, 9, 9, 9, mixed]);
    let replicate = remap_row(&src, &mx, &my, Interpolation::Bilinear, Border::Replicate);
    assert_eq!(replicate, [5000, 3500, 4000, 0, 0, 11000]);
    // Nearest rounds ties to even: (1.5, 0.5) -> (2, 0).
    let nearest = remap_row(&src, &mx, &my, Interpolation::Nearest, Border::Constant(9));
    assert_eq!(nearest, [5000, 2000, 9, 9, 9, 11000]);
    // f32 images interpolate without rounding.
    let fsrc: Vec<f32> = src.iter().map(|&v| f32::from(v) / 1000.0).collect();
    let f = remap_row(
        &fsrc,
        &mx,
        &my,
        Interpolation::Bilinear,
        Border::Constant(0.0),
    );
    assert_eq!(f[1], 3.5);
}

#[test]
fn bad_layouts_are_errors() {
    let data = [0u8; 12];
    let src = ImageRef {
        data: &data,
        width: 4,
        height: 3,
        stride: 4,
        channels: 1,
    };
    let maps = [0f32; 12];
    let mut out = [0u8; 12];
    let run = |src: &ImageRef<'_, u8>,
               out: &mut [u8],
               w: u32,
               h: u32,
               stride: usize,
               ch: u32,
               maps: &[f32]| {
        let mut dst = ImageMut {
            data: out,
            width: w,
            height: h,
            stride,
            channels: ch,
        };
        remap(
            src,
            maps,
            maps,
            &mut dst,
            Interpolation::Bilinear,
            Border::Constant(0),
        )
    };
    assert!(matches!(
        run(&src, &mut out, 0, 3, 4, 1, &maps),
        Err(Error::InvalidArgument { name: "image", .. })
    ));
    assert!(matches!(
        run(&src, &mut out, 4, 3, 3, 1, &maps),
        Err(Error::InvalidArgument { name: "stride", .. })
    ));
    assert!(matches!(
        run(&src, &mut out, 2, 2, 4, 2, &maps),
        Err(Error::InvalidArgument {
            name: "channels",
            ..
        })
    ));
    assert!(matches!(
        run(&src, &mut out, 2, 2, 6, 3, &maps),
        Err(Error::InvalidArgument {
            name: "channels",
            ..
        })
    ));
    assert_eq!(
        run(&src, &mut out, 4, 4, 4, 1, &maps),
        Err(Error::BufferTooSmall {
            needed: 16,
            actual: 12
        })
    );
    assert_eq!(
        run(&src, &mut out, 4, 3, 4, 1, &maps[..11]),
        Err(Error::BufferTooSmall {
            needed: 12,
            actual: 11
        })
    );
    let short = ImageRef {
        data: &data[..11],
        ..src
    };
    assert_eq!(
        run(&short, &mut out, 4, 3, 4, 1, &maps),
        Err(Error::BufferTooSmall {
            needed: 12,
            actual: 11
        })
    );
    assert!(run(&src, &mut out, 4, 3, 4, 1, &maps).is_ok());
}

/// The x positions (intensity centroids) of the dark vertical lines crossing row `v`.
fn line_centres(img: &[u8], w: usize, v: usize) -> Vec<f64> {
    let row = &img[v * w..(v + 1) * w];
    let mut centres = Vec::new();
    let mut u = 0;
    while u < w {
        if row[u] < 128 {
            let (mut sum, mut weight) = (0.0, 0.0);
            while u < w && row[u] < 200 {
                let darkness = 255.0 - f64::from(row[u]);
                sum += darkness * u as f64;
                weight += darkness;
                u += 1;
            }
            centres.push(sum / weight);
        }
        u += 1;
    }
    centres
}

#[test]
fn a_grid_distorted_then_undistorted_keeps_straight_lines() {
    let (w, h) = (480u32, 360u32);
    let size = ImageSize::new(w, h).unwrap();
    // A pinhole grid: anti-aliased dark vertical lines every 24 px, 2 px wide.
    let grid: Vec<u8> = (0..h)
        .flat_map(|_| (0..w).map(|u| if u % 24 < 2 { 20 } else { 235 }))
        .collect();
    let src = ImageRef {
        data: &grid,
        width: w,
        height: h,
        stride: w as usize,
        channels: 1,
    };
    let cam = support::camera::<f64>(
        [330.0, 330.0, 239.5, 179.5],
        [-0.22, 0.05, 0.0, 0.0006, -0.0004],
    );
    let same = OutputCamera::same_as(&cam);
    let n = size.pixel_count();
    let (mut mx, mut my) = (vec![0f32; n], vec![0f32; n]);
    // Render the distorted image of the grid, then undistort it again.
    assert_eq!(
        cam.distort_map(&same, size, &mut mx, &mut my)
            .unwrap()
            .status(),
        Ok(())
    );
    let mut distorted = vec![0u8; n];
    let mut dst = ImageMut {
        data: &mut distorted,
        width: w,
        height: h,
        stride: w as usize,
        channels: 1,
    };
    remap(
        &src,
        &mx,
        &my,
        &mut dst,
        Interpolation::Bilinear,
        Border::Replicate,
    )
    .unwrap();
    cam.undistort_map(&same, size, &mut mx, &mut my).unwrap();
    let dsrc = ImageRef {
        data: &distorted,
        width: w,
        height: h,
        stride: w as usize,
        channels: 1,
    };
    let mut back = vec![0u8; n];
    let mut dst = ImageMut {
        data: &mut back,
        width: w,
        height: h,
        stride: w as usize,
        channels: 1,
    };
    remap(
        &dsrc,
        &mx,
        &my,
        &mut dst,
        Interpolation::Bilinear,
        Border::Replicate,
    )
    .unwrap();
    // The distorted lines bend; the restored ones are straight to 0.5 px (in the rows where
    // the restored image has content: the corners sample outside the distorted frame).
    let bend = |img: &[u8]| {
        let (top, mid) = (
            line_centres(img, w as usize, 60),
            line_centres(img, w as usize, 180),
        );
        top.iter()
            .zip(&mid)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max)
    };
    assert!(
        bend(&distorted) > 2.0,
        "the distortion should bend the lines"
    );
    let reference = line_centres(&back, w as usize, 180);
    assert!(reference.len() >= 15, "{reference:?}");
    for v in (60..300).step_by(20) {
        let centres = line_centres(&back, w as usize, v);
        assert_eq!(centres.len(), reference.len(), "row {v}");
        for (c, r) in centres.iter().zip(&reference) {
            assert!((c - r).abs() <= 0.5, "row {v}: line at {c} vs {r}");
        }
    }
}

/// `dense` (rows `width` entries apart, `per_pixel` values per entry) copied into rows
/// `stride` entries apart, the gaps filled with `fill`.
fn padded<T: Copy>(dense: &[T], width: usize, stride: usize, per_pixel: usize, fill: T) -> Vec<T> {
    let rows = dense.len() / (width * per_pixel);
    let mut out = vec![fill; ((rows - 1) * stride + width) * per_pixel];
    for (r, row) in dense.chunks_exact(width * per_pixel).enumerate() {
        out[r * stride * per_pixel..][..width * per_pixel].copy_from_slice(row);
    }
    out
}

#[test]
fn strided_maps_hold_the_dense_maps_rows_and_remap_to_the_same_bytes() {
    use brown_conrady::remap::{remap_fixed, remap_from, SourceMap};
    let (w, h, stride) = (97u32, 61u32, 131usize);
    let size = ImageSize::new(w, h).unwrap();
    let cam = support::camera::<f64>(
        [80.0, 81.0, 48.3, 30.1],
        [-0.28, 0.08, -0.01, 0.0011, -0.0006],
    );
    let out = OutputCamera::same_as(&cam);
    let n = size.pixel_count();
    let (mut mx, mut my) = (vec![0f32; n], vec![0f32; n]);
    cam.undistort_map(&out, size, &mut mx, &mut my).unwrap();
    let (mut xy, mut frac) = (vec![0i16; 2 * n], vec![0u16; n]);
    cam.undistort_map_fixed(&out, size, &mut xy, &mut frac)
        .unwrap();

    // Strided maps: the same rows, the gaps untouched.
    let m = (h as usize - 1) * stride + w as usize;
    let (mut sx, mut sy) = (vec![-7f32; m], vec![-7f32; m]);
    cam.undistort_map_strided(&out, size, stride, &mut sx, &mut sy)
        .unwrap();
    assert_eq!(sx, padded(&mx, w as usize, stride, 1, -7.0));
    assert_eq!(sy, padded(&my, w as usize, stride, 1, -7.0));
    let (mut sxy, mut sfrac) = (vec![-7i16; 2 * m], vec![7u16; m]);
    cam.undistort_map_fixed_strided(&out, size, stride, &mut sxy, &mut sfrac)
        .unwrap();
    assert_eq!(sxy, padded(&xy, w as usize, stride, 2, -7));
    assert_eq!(sfrac, padded(&frac, w as usize, stride, 1, 7));
    let (mut dx, mut dy) = (vec![0f32; n], vec![0f32; n]);
    cam.distort_map(&out, size, &mut dx, &mut dy).unwrap();
    let (mut sdx, mut sdy) = (vec![-7f32; m], vec![-7f32; m]);
    cam.distort_map_strided(&out, size, stride, &mut sdx, &mut sdy)
        .unwrap();
    let same = |a: &[f32], b: &[f32]| a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits());
    assert!(same(&sdx, &padded(&dx, w as usize, stride, 1, -7.0)));
    assert!(same(&sdy, &padded(&dy, w as usize, stride, 1, -7.0)));

    // Remap through them: the dense maps' bytes.
    let src_data = texture(w, h, 3, 5);
    let src = ImageRef {
        data: &src_data,
        width: w,
        height: h,
        stride: w as usize * 3,
        channels: 3,
    };
    let remapped = |f: &dyn Fn(&mut ImageMut<'_, u8>)| {
        let mut data = vec![0u8; n * 3];
        let mut dst = ImageMut {
            data: &mut data,
            width: w,
            height: h,
            stride: w as usize * 3,
            channels: 3,
        };
        f(&mut dst);
        data
    };
    let (bi, border) = (Interpolation::Bilinear, Border::Constant(9));
    let dense = remapped(&|d| remap(&src, &mx, &my, d, bi, border).unwrap());
    let float = SourceMap::Float {
        x: &sx,
        y: &sy,
        stride,
    };
    let fixed = SourceMap::Fixed {
        xy: &sxy,
        frac: &sfrac,
        stride,
    };
    let strided = remapped(&|d| remap_from(&src, &float, d, bi, border).unwrap());
    assert_eq!(dense, strided);
    let dense = remapped(&|d| remap_fixed(&src, &xy, &frac, d, bi, border).unwrap());
    let strided = remapped(&|d| remap_from(&src, &fixed, d, bi, border).unwrap());
    assert_eq!(dense, strided);
    #[cfg(feature = "std")]
    for threads in [2, 3, 64] {
        use brown_conrady::remap::remap_from_parallel;
        let parallel =
            remapped(&|d| remap_from_parallel(&src, &float, d, bi, border, threads).unwrap());
        assert_eq!(
            parallel,
            remapped(&|d| remap(&src, &mx, &my, d, bi, border).unwrap())
        );
        let parallel =
            remapped(&|d| remap_from_parallel(&src, &fixed, d, bi, border, threads).unwrap());
        assert_eq!(strided, parallel);
    }

    // A stride below the width, and maps one entry short.
    let mut data = vec![0u8; n * 3];
    let mut dst = ImageMut {
        data: &mut data,
        width: w,
        height: h,
        stride: w as usize * 3,
        channels: 3,
    };
    assert!(matches!(
        remap_from(
            &src,
            &SourceMap::Float {
                x: &sx,
                y: &sy,
                stride: w as usize - 1
            },
            &mut dst,
            bi,
            border
        ),
        Err(Error::InvalidArgument { .. })
    ));
    assert!(matches!(
        remap_from(
            &src,
            &SourceMap::Float {
                x: &sx[..m - 1],
                y: &sy,
                stride
            },
            &mut dst,
            bi,
            border
        ),
        Err(Error::BufferTooSmall { .. })
    ));
    assert!(matches!(
        cam.undistort_map_strided(&out, size, stride, &mut sx[..m - 1], &mut sy),
        Err(Error::BufferTooSmall { .. })
    ));
    assert!(matches!(
        cam.undistort_map_fixed_strided(&out, size, w as usize - 1, &mut sxy, &mut sfrac),
        Err(Error::InvalidArgument { .. })
    ));
}

#[test]
fn fixed_maps_remap_as_the_float_positions_they_encode_for_every_sample_type() {
    use brown_conrady::remap::remap_fixed;
    // Wider than two segments of 128 pixels, and a wide view of a strong lens: the middle
    // segments sample inside (the fixed-point fast path), those at the sides partly outside
    // (the border path).
    let (w, h) = (300u32, 57u32);
    let size = ImageSize::new(w, h).unwrap();
    let cam = support::camera::<f64>(
        [160.0, 161.0, 150.3, 28.1],
        [-0.45, 0.2, -0.03, 0.002, -0.001],
    );
    let out = OutputCamera::new(brown_conrady::Intrinsics {
        fx: 90.0,
        fy: 90.0,
        cx: 150.0,
        cy: 28.0,
    });
    let n = size.pixel_count();
    let (mut xy, mut frac) = (vec![0i16; 2 * n], vec![0u16; n]);
    cam.undistort_map_fixed(&out, size, &mut xy, &mut frac)
        .unwrap();
    let decode = |i: usize| {
        let f = frac[i] & 1023;
        (
            f32::from(xy[2 * i]) + f32::from(f & 31) / 32.0,
            f32::from(xy[2 * i + 1]) + f32::from(f >> 5) / 32.0,
        )
    };
    let (mx, my): (Vec<f32>, Vec<f32>) = (0..n).map(decode).unzip();
    assert!(mx.iter().any(|&x| x < 0.0), "some positions fall outside");
    let row = 28 * w as usize;
    assert!(
        mx[row + 128..row + 256]
            .iter()
            .all(|&x| x >= 0.0 && x < w as f32 - 1.0),
        "a middle segment samples inside"
    );
    fn check<S: Sample>(
        src_data: &[S],
        (w, h, channels): (u32, u32, u32),
        (xy, frac): (&[i16], &[u16]),
        (mx, my): (&[f32], &[f32]),
        border: Border<S>,
    ) {
        let src = ImageRef {
            data: src_data,
            width: w,
            height: h,
            stride: (w * channels) as usize,
            channels,
        };
        let len = (w * h * channels) as usize;
        let (mut a, mut b) = (vec![S::default(); len], vec![S::default(); len]);
        let view = |data| ImageMut {
            data,
            width: w,
            height: h,
            stride: (w * channels) as usize,
            channels,
        };
        remap_fixed(
            &src,
            xy,
            frac,
            &mut view(&mut a),
            Interpolation::Bilinear,
            border,
        )
        .unwrap();
        remap(
            &src,
            mx,
            my,
            &mut view(&mut b),
            Interpolation::Bilinear,
            border,
        )
        .unwrap();
        assert!(a == b, "{} channels, {border:?}", channels);
    }
    for channels in [1u32, 3, 4] {
        let bytes = texture(w, h, channels, 9);
        let words: Vec<u16> = bytes.iter().map(|&v| u16::from(v) * 257 + 3).collect();
        let floats: Vec<f32> = bytes.iter().map(|&v| f32::from(v) / 7.0 - 3.0).collect();
        let maps = ((&xy[..], &frac[..]), (&mx[..], &my[..]));
        for border in [Border::Constant(17u8), Border::Replicate] {
            check(&bytes, (w, h, channels), maps.0, maps.1, border);
        }
        for border in [Border::Constant(600u16), Border::Replicate] {
            check(&words, (w, h, channels), maps.0, maps.1, border);
        }
        for border in [Border::Constant(-1.5f32), Border::Replicate] {
            check(&floats, (w, h, channels), maps.0, maps.1, border);
        }
    }
}

/// A map position for a `size`-pixel axis: mostly inside, some on integers and
/// half-integers, some on the last pixel and just past it, some outside, NaN and infinite.
fn any_position(rng: &mut SplitMix64, size: u32) -> f32 {
    let unit = (rng.next_u64() >> 40) as f32 / (1u64 << 24) as f32;
    let last = (size - 1) as f32;
    match rng.next_u64() % 20 {
        0 => f32::NAN,
        1 => [f32::INFINITY, f32::NEG_INFINITY, -0.0, f32::MAX][(rng.next_u64() % 4) as usize],
        2 => last,
        3 => last - 1.0 / 4096.0,
        4 | 5 => (unit * (last + 1.0) * 2.0).floor() * 0.5,
        6 | 7 => unit * (last + 6.0) - 3.0,
        _ => unit * last,
    }
}

/// A remap of a view into another, with the constant border's value.
type RemapWith<'f, S> = &'f dyn Fn(&ImageRef<'_, S>, &mut ImageMut<'_, S>, S) -> Result<(), Error>;

/// Remaps `src` (8-bit samples) through `map` as `u8` and as `u16` (the same values): the
/// first takes the vectorized blends where the CPU has them, the second one pixel at a
/// time; returns both outputs as 16-bit values.
fn remap_both(
    src: (&[u8], u32, u32, usize, u32),
    map: RemapWith<'_, u8>,
    map16: RemapWith<'_, u16>,
    border: u8,
) -> (Vec<u16>, Vec<u16>) {
    let (data, w, h, stride, channels) = src;
    let words: Vec<u16> = data.iter().map(|&v| u16::from(v)).collect();
    let len = stride * (h as usize - 1) + (w * channels) as usize;
    let (mut a, mut b) = (vec![0u8; len], vec![0u16; len]);
    let src8 = ImageRef {
        data,
        width: w,
        height: h,
        stride,
        channels,
    };
    let src16 = ImageRef {
        data: &words,
        width: w,
        height: h,
        stride,
        channels,
    };
    let mut dst8 = ImageMut {
        data: &mut a,
        width: w,
        height: h,
        stride,
        channels,
    };
    let mut dst16 = ImageMut {
        data: &mut b,
        width: w,
        height: h,
        stride,
        channels,
    };
    map(&src8, &mut dst8, border).unwrap();
    map16(&src16, &mut dst16, u16::from(border)).unwrap();
    (a.iter().map(|&v| u16::from(v)).collect(), b)
}

proptest::proptest! {
    #![proptest_config(support::config(300))]

    /// 8-bit remaps, which blend eight pixels at a time straight from a float map, OpenCV's
    /// fixed-point entries or a mesh's lines where the CPU has AVX2, give the bytes of the
    /// same remap in 16 bits (one pixel at a time, the same fixed-point arithmetic) for
    /// gray, and stay within one level of it for three and four channels (whose 8-bit blend
    /// rounds its horizontal sums): through maps with positions anywhere, strided images,
    /// both borders.
    #[test]
    fn vectorized_remaps_blend_as_one_pixel_at_a_time(
        seed in proptest::prelude::any::<u64>(),
        w in 1u32..300,
        h in 2u32..24,
        pad in 0usize..5,
        channels in proptest::sample::select(vec![1u32, 3, 4]),
        replicate in proptest::prelude::any::<bool>(),
        step_log2 in 2u32..6,
    ) {
        use brown_conrady::mesh::{remap_mesh, Mesh, MeshFormat, MeshGrid};
        use brown_conrady::remap::remap_fixed;
        let mut rng = SplitMix64::new(seed);
        let stride = (w * channels) as usize + pad;
        let data: Vec<u8> = (0..stride * h as usize).map(|_| rng.next_u64() as u8).collect();
        let n = (w * h) as usize;
        // A third of the rows with every position inside (the vectorized blends' runs), a
        // third inside but for some on the last pixel or just before it (which the
        // blends must leave to the border path, or take), the others anywhere.
        let kind: Vec<u64> = (0..h).map(|_| rng.next_u64() % 3).collect();
        let inside = |rng: &mut SplitMix64, size: u32| {
            (rng.next_u64() >> 40) as f32 / (1u64 << 24) as f32 * (size - 1) as f32
        };
        let mut map_x = Vec::with_capacity(n);
        let mut map_y = Vec::with_capacity(n);
        let (mut xy, mut frac) = (Vec::with_capacity(2 * n), Vec::with_capacity(n));
        for &row_kind in &kind {
            for _ in 0..w {
                let edge = |rng: &mut SplitMix64, size: u32| {
                    let last = (size - 1) as f32;
                    match rng.next_u64() % 16 {
                        0 => last,
                        1 => last - 1.0 / 4096.0,
                        2 => 0.0,
                        _ => inside(rng, size),
                    }
                };
                let (x, y) = match row_kind {
                    0 => (inside(&mut rng, w), inside(&mut rng, h)),
                    1 => (edge(&mut rng, w), edge(&mut rng, h)),
                    _ => (any_position(&mut rng, w), any_position(&mut rng, h)),
                };
                map_x.push(x);
                map_y.push(y);
                // OpenCV's entries: the integer parts of the same, or anywhere near.
                let entry = |v: f32, size: u32, rng: &mut SplitMix64| match v.is_finite() {
                    true => v.floor().clamp(-3.0, size as f32 + 3.0) as i16,
                    false => (rng.next_u64() % 8) as i16 - 4,
                };
                xy.extend([entry(x, w, &mut rng), entry(y, h, &mut rng)]);
                frac.push(rng.next_u64() as u16);
            }
        }
        // A mesh whose vertices (1/8 px from their own pixel) land mostly inside.
        let size = ImageSize::new(w, h).unwrap();
        let grid = MeshGrid::new(size, step_log2).unwrap();
        let step = 1i64 << step_log2;
        let row_len = grid.row_len(MeshFormat::TiLdc);
        let mut table = vec![0i16; grid.table_len(MeshFormat::TiLdc)];
        for (i, t) in table.iter_mut().enumerate() {
            let (row, slot) = (i / row_len, i % row_len);
            let (at, size) = match slot % 2 {
                0 => ((slot / 2) as i64 * step, w),
                _ => (row as i64 * step, h),
            };
            let target = match rng.next_u64() % 8 {
                0 => (rng.next_u64() % (u64::from(size) + 8)) as f64 - 4.0,
                _ => f64::from(inside(&mut rng, size)),
            };
            *t = ((target - at as f64) * 8.0).round().clamp(-32768.0, 32767.0) as i16;
        }
        let border8 = |b: u8| if replicate { Border::Replicate } else { Border::Constant(b) };
        let border16 = |b: u16| if replicate { Border::Replicate } else { Border::Constant(b) };
        let bilinear = Interpolation::Bilinear;
        let src = (&data[..], w, h, stride, channels);
        let mesh = Mesh::TiLdc(grid, &table);
        let runs = [
            ("float map", remap_both(
                src,
                &|s, d, b| remap(s, &map_x, &map_y, d, bilinear, border8(b)),
                &|s, d, b| remap(s, &map_x, &map_y, d, bilinear, border16(b)),
                7,
            )),
            ("fixed map", remap_both(
                src,
                &|s, d, b| remap_fixed(s, &xy, &frac, d, bilinear, border8(b)),
                &|s, d, b| remap_fixed(s, &xy, &frac, d, bilinear, border16(b)),
                7,
            )),
            ("mesh", remap_both(
                src,
                &|s, d, b| remap_mesh(s, &mesh, d, bilinear, border8(b)),
                &|s, d, b| remap_mesh(s, &mesh, d, bilinear, border16(b)),
                7,
            )),
        ];
        for (name, (ours, one)) in runs {
            let worst = ours.iter().zip(&one).map(|(&a, &b)| a.abs_diff(b)).max().unwrap_or(0);
            let allowed = if channels == 1 { 0 } else { 1 };
            proptest::prop_assert!(worst <= allowed, "{name}, {channels} channels: off by {worst}");
        }
    }
}
