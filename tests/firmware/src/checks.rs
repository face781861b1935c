//! What the firmware checks, in f32 with no allocation. Each check prints one line of exact
//! values (f32 bit patterns, integer checksums), which `run.sh` compares between the
//! device and the host, and fails on its own when a result is wrong.

use core::fmt::Write;

use brown_conrady::glam::Vec2;
use brown_conrady::maps::OutputCamera;
use brown_conrady::mesh::{remap_mesh, Mesh, MeshFormat};
use brown_conrady::remap::{Border, ImageMut, ImageRef, Interpolation};
#[cfg(feature = "meshes")]
use brown_conrady::ImageSize;
use brown_conrady::{Camera, Criteria, Distortion, Intrinsics};

/// Points in the round trip.
const POINTS: usize = 1000;
/// The frame of the mesh checks.
#[cfg(feature = "meshes")]
const WIDTH: u32 = 128;
#[cfg(feature = "meshes")]
const HEIGHT: u32 = 96;
/// Mesh vertices 16 px apart.
#[cfg(feature = "meshes")]
const STEP_LOG2: u32 = 4;

/// Runs every check, printing its line; whether all passed.
pub fn run(out: &mut impl Write) -> bool {
    let Ok(camera) = camera() else {
        let _ = writeln!(out, "FAIL camera");
        return false;
    };
    #[allow(unused_mut)]
    let mut passed = round_trip(&camera, out);
    #[cfg(feature = "meshes")]
    {
        passed &= meshes(&camera, out);
    }
    let _ = writeln!(out, "{}", if passed { "PASS" } else { "FAIL" });
    passed
}

/// A 1280×720 camera with a clear barrel distortion.
fn camera() -> Result<Camera<f32>, brown_conrady::Error> {
    Camera::new(
        Intrinsics {
            fx: 800.0,
            fy: 800.0,
            cx: 639.5,
            cy: 359.5,
        },
        Distortion {
            k1: -0.12,
            k2: 0.02,
            k3: 0.0,
            p1: 0.0004,
            p2: -0.0003,
        },
    )
}

/// Folds `bits` into a running FNV-1a hash.
fn hash(h: u32, bits: u32) -> u32 {
    (h ^ bits).wrapping_mul(0x0100_0193)
}

/// 1000 pixels over the image distorted and undistorted back: within 1e-3 px.
fn round_trip(camera: &Camera<f32>, out: &mut impl Write) -> bool {
    let mut ideal = [Vec2::ZERO; POINTS];
    for (i, p) in ideal.iter_mut().enumerate() {
        // A 40 × 25 lattice over the 1280 × 720 image.
        let (col, row) = ((i % 40) as f32, (i / 40) as f32);
        *p = Vec2::new(col * 1279.0 / 39.0, row * 719.0 / 24.0);
    }
    let mut distorted = [Vec2::ZERO; POINTS];
    let mut back = [Vec2::ZERO; POINTS];
    let ok = camera.distort_pixels(&ideal, &mut distorted).is_ok()
        && camera
            .undistort_pixels(&distorted, &mut back, &Criteria::default())
            .is_ok_and(|r| r.invalid + r.out_of_domain + r.not_converged == 0);
    let (mut worst, mut h) = (0.0f32, 0x811c_9dc5u32);
    for ((p, d), b) in ideal.iter().zip(&distorted).zip(&back) {
        worst = worst.max((*b - *p).length());
        h = hash(hash(h, d.x.to_bits()), d.y.to_bits());
        h = hash(hash(h, b.x.to_bits()), b.y.to_bits());
    }
    let passed = ok && worst < 1e-3;
    let _ = writeln!(
        out,
        "points {} worst_px {:#010x} hash {h:#010x}",
        if passed { "ok" } else { "FAIL" },
        worst.to_bits()
    );
    passed
}

/// TI LDC and DW100 meshes of a 128 × 96 frame into fixed tables, and the frame remapped
/// from the TI LDC mesh: every vertex within a quantization step of the exact map.
#[cfg(feature = "meshes")]
fn meshes(camera: &Camera<f32>, out: &mut impl Write) -> bool {
    let Ok(size) = ImageSize::new(WIDTH, HEIGHT) else {
        return false;
    };
    // The same lens on a 128 px wide sensor.
    let Ok(small) = Camera::new(
        Intrinsics {
            fx: 80.0,
            fy: 80.0,
            cx: 63.5,
            cy: 47.5,
        },
        *camera.distortion(),
    ) else {
        return false;
    };
    let output = OutputCamera::same_as(&small);
    let (mut ti, mut dw) = ([0i16; 256], [0u32; 128]);
    let (Ok(grid), Ok(dw_grid)) = (
        small.mesh_ti_ldc(&output, size, STEP_LOG2, &mut ti),
        small.mesh_dw100(&output, size, &mut dw),
    ) else {
        let _ = writeln!(out, "meshes FAIL build");
        return false;
    };
    let ti = &ti[..grid.table_len(MeshFormat::TiLdc)];
    let dw = &dw[..dw_grid.table_len(MeshFormat::Dw100)];
    let ti_hash = ti
        .iter()
        .fold(0x811c_9dc5, |h, &v| hash(h, v as u16 as u32));
    let dw_hash = dw.iter().fold(0x811c_9dc5, |h, &v| hash(h, v));
    // Every TI LDC vertex is the exact source within its S16Q3 step (1/8 px).
    let row_len = grid.row_len(MeshFormat::TiLdc);
    let mut worst = 0.0f32;
    for r in 0..grid.rows as usize {
        for c in 0..grid.cols as usize {
            let (u, v) = ((c << STEP_LOG2) as f32, (r << STEP_LOG2) as f32);
            let source = small.distort_pixel(Vec2::new(u, v));
            let mesh = Vec2::new(
                u + f32::from(ti[r * row_len + 2 * c]) / 8.0,
                v + f32::from(ti[r * row_len + 2 * c + 1]) / 8.0,
            );
            worst = worst.max((mesh - source).length());
        }
    }
    let meshes_ok = worst <= 0.0625 * core::f32::consts::SQRT_2 + 1e-4;
    // The frame: a pattern remapped from the TI LDC mesh, bilinear.
    let mut src = [0u8; (WIDTH * HEIGHT) as usize];
    for (i, p) in src.iter_mut().enumerate() {
        let (x, y) = (i as u32 % WIDTH, i as u32 / WIDTH);
        *p = ((x * 7 + y * 13) ^ (x * y)) as u8;
    }
    let mut dst = [0u8; (WIDTH * HEIGHT) as usize];
    let remapped = remap_mesh(
        &ImageRef {
            data: &src,
            width: WIDTH,
            height: HEIGHT,
            stride: WIDTH as usize,
            channels: 1,
        },
        &Mesh::TiLdc(grid, ti),
        &mut ImageMut {
            data: &mut dst,
            width: WIDTH,
            height: HEIGHT,
            stride: WIDTH as usize,
            channels: 1,
        },
        Interpolation::Bilinear,
        Border::Constant(0),
    )
    .is_ok();
    let frame_hash = dst.iter().fold(0x811c_9dc5, |h, &v| hash(h, u32::from(v)));
    let sum: u32 = dst.iter().map(|&v| u32::from(v)).sum();
    let passed = meshes_ok && remapped && sum > 0;
    let _ = writeln!(
        out,
        "meshes {} ti_ldc {ti_hash:#010x} dw100 {dw_hash:#010x} worst_px {:#010x} frame {frame_hash:#010x} sum {sum}",
        if passed { "ok" } else { "FAIL" },
        worst.to_bits()
    );
    passed
}
