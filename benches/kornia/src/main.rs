//! Map generation and remap at 1920×1080 against kornia-rs, the Rust peer: the camera and
//! frame of `benches/maps.rs` (the strong lens, a textured RGB frame), both remaps reading
//! the same float maps (ours). Best of 15, one thread (kornia inside a one-thread rayon
//! pool) and every core (kornia on rayon's default pool; ours in row bands). Prints a table
//! and one JSON line (milliseconds); `benches/compare_opencv.py --kornia` adds it as a
//! column beside OpenCV.

use std::time::Instant;

use brown_conrady::maps::OutputCamera;
use brown_conrady::remap::{remap, remap_parallel, Border, ImageMut, ImageRef, Interpolation};
use brown_conrady::{Camera, Distortion, ImageSize};
use kornia_image::{Image, ImageSize as KorniaSize};
use kornia_imgproc::calibration::distortion::{
    generate_correction_map_polynomial, PolynomialDistortion,
};
use kornia_imgproc::calibration::{CameraExtrinsic, CameraIntrinsic};
use kornia_imgproc::interpolation::{remap_u8, InterpolationMode};

const W: u32 = 1920;
const H: u32 = 1080;
const LENS: [f64; 5] = [-0.28, 0.09, -0.012, 0.0007, -0.0004];

fn best_of(repeats: usize, mut f: impl FnMut()) -> f64 {
    (0..repeats)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64() * 1e3
        })
        .fold(f64::INFINITY, f64::min)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let size = ImageSize::new(W, H)?;
    let n = size.pixel_count();
    let [k1, k2, k3, p1, p2] = LENS;
    let camera = Camera::from_hfov(90.0, size, 959.5, 539.5)?.with_distortion(Distortion {
        k1,
        k2,
        k3,
        p1,
        p2,
    })?;
    let k = *camera.intrinsics();
    let frame: Vec<u8> = (0..H)
        .flat_map(|v| {
            (0..W).flat_map(move |u| [(u % 251) as u8, (v % 241) as u8, ((u ^ v) % 256) as u8])
        })
        .collect();

    // Maps: ours (f64 camera, f32 output) and kornia's polynomial correction map.
    let (mut mx, mut my) = (vec![0f32; n], vec![0f32; n]);
    let output = OutputCamera::same_as(&camera);
    let ours_map = best_of(15, || {
        camera
            .undistort_map(&output, size, &mut mx, &mut my)
            .expect("map");
    });
    let ksize = KorniaSize {
        width: W as usize,
        height: H as usize,
    };
    let intrinsic = CameraIntrinsic {
        fx: k.fx,
        fy: k.fy,
        cx: k.cx,
        cy: k.cy,
    };
    let extrinsic = CameraExtrinsic {
        rotation: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        translation: [0.0; 3],
    };
    let distortion = PolynomialDistortion {
        k1,
        k2,
        k3,
        k4: 0.0,
        k5: 0.0,
        k6: 0.0,
        p1,
        p2,
    };
    let one_thread = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    let mut kornia_maps = None;
    let kornia_map = best_of(15, || {
        kornia_maps = Some(one_thread.install(|| {
            generate_correction_map_polynomial(
                &intrinsic,
                &extrinsic,
                &intrinsic,
                &distortion,
                &ksize,
            )
            .expect("kornia map")
        }));
    });
    let (kx, ky) = kornia_maps.expect("ran");
    assert_eq!(
        (kx.as_slice().len(), ky.as_slice().len()),
        (n, n),
        "kornia's maps"
    );
    let map_gap = mx
        .iter()
        .zip(kx.as_slice())
        .chain(my.iter().zip(ky.as_slice()))
        .map(|(a, b)| (a - b).abs())
        .fold(0f32, f32::max);

    // Remap through the same (our) float maps.
    let src = ImageRef::new(&frame, W, H, 3 * W as usize, 3)?;
    let mut ours_out = vec![0u8; 3 * n];
    let mut run_ours = |threads: Option<usize>| {
        best_of(15, || {
            let mut dst = ImageMut::new(&mut ours_out, W, H, 3 * W as usize, 3).expect("view");
            match threads {
                None => remap(
                    &src,
                    &mx,
                    &my,
                    &mut dst,
                    Interpolation::Bilinear,
                    Border::Constant(0),
                ),
                Some(t) => remap_parallel(
                    &src,
                    &mx,
                    &my,
                    &mut dst,
                    Interpolation::Bilinear,
                    Border::Constant(0),
                    t,
                ),
            }
            .expect("remap");
        })
    };
    let ours_remap = run_ours(None);
    let ours_remap_all = run_ours(Some(0));
    let ksrc = Image::<u8, 3>::new(ksize, frame.clone())?;
    let (kmx, kmy) = (
        Image::<f32, 1>::new(ksize, mx.clone())?,
        Image::<f32, 1>::new(ksize, my.clone())?,
    );
    let mut kdst = Image::<u8, 3>::from_size_val(ksize, 0)?;
    let mut run_kornia = || {
        remap_u8(&ksrc, &mut kdst, &kmx, &kmy, InterpolationMode::Bilinear).expect("kornia remap")
    };
    let kornia_remap = best_of(15, || one_thread.install(&mut run_kornia));
    let kornia_remap_all = best_of(15, &mut run_kornia);
    // The two remaps do the same job: their outputs differ by interpolation rounding only
    // (kornia weighs in 1/1024 px, we in 1/2048).
    assert_eq!(kdst.as_slice().len(), ours_out.len(), "kornia's output");
    let diff: Vec<u32> = ours_out
        .iter()
        .zip(kdst.as_slice())
        .map(|(&a, &b)| u32::from(a.abs_diff(b)))
        .collect();
    let max_diff = diff.iter().copied().max().unwrap_or(0);
    let mean_diff = diff.iter().map(|&d| f64::from(d)).sum::<f64>() / diff.len() as f64;

    let threads = rayon::current_num_threads();
    println!("{W}x{H} RGB u8, bilinear; milliseconds per frame, best of 15 (ratio: kornia time / ours, > 1 is faster)");
    println!(
        "{:<34} {:>8}   {:<44} {:>8}  {:>6}",
        "this crate", "ms", "kornia-rs 0.2", "ms", "ratio"
    );
    let rows = [
        (
            "undistort_map, one thread",
            ours_map,
            "generate_correction_map_polynomial",
            kornia_map,
        ),
        (
            "remap, float map, one thread",
            ours_remap,
            "remap_u8 Bilinear (1-thread pool)",
            kornia_remap,
        ),
        (
            "remap_parallel, every core",
            ours_remap_all,
            "remap_u8 Bilinear (rayon default pool)",
            kornia_remap_all,
        ),
    ];
    for (ours_name, ours, name, theirs) in rows {
        println!(
            "{ours_name:<34} {ours:8.2}   {name:<44} {theirs:8.2}  {:5.2}x",
            theirs / ours
        );
    }
    println!("maps agree within {map_gap:.2e} px; remap outputs: max difference {max_diff} levels, mean {mean_diff:.3}; rayon threads {threads}");
    println!(
        "{}",
        serde_json::json!({
            "undistort_map_ms": ours_map, "kornia_map_ms": kornia_map,
            "remap_ms": ours_remap, "kornia_remap_ms": kornia_remap,
            "remap_all_cores_ms": ours_remap_all, "kornia_remap_all_cores_ms": kornia_remap_all,
            "map_gap_px": map_gap, "max_level_difference": max_diff, "rayon_threads": threads,
        })
    );
    Ok(())
}
