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
