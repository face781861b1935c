//! Map generation and remap at 1920×1080, single thread, and the remaps on every core: RGB
//! (`remap-rgb8`), and gray and RGBA on one thread (`remap-gray8`, `remap-rgba8`).
//!
//! `cargo bench --bench maps` measures this crate; `python3 benches/compare_opencv.py` runs
//! it and OpenCV in the same session and prints the ratios.

use std::hint::black_box;

use brown_conrady::maps::OutputCamera;
use brown_conrady::mesh::{remap_mesh, remap_mesh_parallel, Mesh, MeshFormat, MeshGrid};
use brown_conrady::remap::{
    remap, remap_fixed, remap_fixed_parallel, remap_parallel, Border, ImageMut, ImageRef,
    Interpolation,
};
use brown_conrady::{Camera, Distortion, ImageSize, Real};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};

const W: u32 = 1920;
const H: u32 = 1080;

/// The strong lens of benches/points.rs (`benches/compare_opencv.py` uses the same numbers).
fn camera<T: Real>() -> Camera<T> {
    let size = ImageSize::new(W, H).expect("size");
    let c = T::from_f64;
    let pinhole = Camera::from_hfov(c(90.0), size, c(959.5), c(539.5)).expect("camera");
    let [k1, k2, k3, p1, p2] = [-0.28, 0.09, -0.012, 0.0007, -0.0004].map(c);
    pinhole
        .with_distortion(Distortion { k1, k2, k3, p1, p2 })
        .expect("camera")
}

/// A textured frame of `channels` (1, 3 or 4): the RGB texture, its first channel alone
/// for gray, and an alpha of `(u + v) % 256` for RGBA (`benches/compare_opencv.py` builds
/// the same).
fn frame(channels: usize) -> Vec<u8> {
    (0..H)
        .flat_map(|v| {
            (0..W).flat_map(move |u| {
                let rgba = [
                    (u % 251) as u8,
                    (v % 241) as u8,
                    ((u ^ v) % 256) as u8,
                    ((u + v) % 256) as u8,
                ];
                rgba.into_iter().take(channels)
            })
        })
        .collect()
}

fn maps(c: &mut Criterion) {
    let size = ImageSize::new(W, H).expect("size");
    let n = size.pixel_count();
    let mut group = c.benchmark_group("maps");
    group.throughput(Throughput::Elements(n as u64));
    let (mut mx, mut my) = (vec![0f32; n], vec![0f32; n]);
    let cam64 = camera::<f64>();
    let out64 = OutputCamera::same_as(&cam64);
    group.bench_function("undistort_map-f64", |b| {
        b.iter(|| {
            cam64
                .undistort_map(black_box(&out64), size, &mut mx, &mut my)
                .expect("map")
        })
    });
    let cam32 = camera::<f32>();
    let out32 = OutputCamera::same_as(&cam32);
    group.bench_function("undistort_map-f32", |b| {
        b.iter(|| {
            cam32
                .undistort_map(black_box(&out32), size, &mut mx, &mut my)
                .expect("map")
        })
    });
    let (mut xy, mut frac) = (vec![0i16; 2 * n], vec![0u16; n]);
    group.bench_function("undistort_map_fixed-f64", |b| {
        b.iter(|| {
            cam64
                .undistort_map_fixed(black_box(&out64), size, &mut xy, &mut frac)
                .expect("map")
        })
    });
    group.finish();

    cam64
        .undistort_map(&out64, size, &mut mx, &mut my)
        .expect("map");
    let grid = MeshGrid::new(size, 3).expect("grid");
    let mut ti = vec![0i16; grid.table_len(MeshFormat::TiLdc)];
    cam64.mesh_ti_ldc(&out64, size, 3, &mut ti).expect("mesh");
    let maps = Maps {
        float: (&mx, &my),
        fixed: (&xy, &frac),
        grid,
        ti: &ti,
    };
    remaps(c, "remap-rgb8", 3, &maps, true);
    remaps(c, "remap-gray8", 1, &maps, false);
    remaps(c, "remap-rgba8", 4, &maps, false);
}

/// The three kinds of map of one camera for the remap benchmarks.
struct Maps<'a> {
    float: (&'a [f32], &'a [f32]),
    fixed: (&'a [i16], &'a [u16]),
    grid: MeshGrid,
    ti: &'a [i16],
}

/// The remaps of a frame of `channels` through each map on one thread, and on every core
/// where `all_cores`.
fn remaps(c: &mut Criterion, name: &str, channels: u32, maps: &Maps<'_>, all_cores: bool) {
    let n = (W * H) as usize;
    let row = channels as usize * W as usize;
    let src_data = frame(channels as usize);
    let src = ImageRef {
        data: &src_data,
        width: W,
        height: H,
        stride: row,
        channels,
    };
    let mut out = vec![0u8; row * H as usize];
    let ((mx, my), (xy, frac), grid, ti) = (maps.float, maps.fixed, maps.grid, maps.ti);
    let mut group = c.benchmark_group(name);
    group.throughput(Throughput::Elements(n as u64));
    let mut run = |name: &str, f: &dyn Fn(&mut ImageMut<'_, u8>)| {
        group.bench_function(name, |b| {
            b.iter(|| {
                let mut dst = ImageMut {
                    data: &mut out,
                    width: W,
                    height: H,
                    stride: row,
                    channels,
                };
                f(&mut dst)
            })
        });
    };
    run("float-map", &|dst| {
        remap(
            &src,
            mx,
            my,
            dst,
            Interpolation::Bilinear,
            Border::Constant(0),
        )
        .expect("remap")
    });
    run("fixed-map", &|dst| {
        remap_fixed(
            &src,
            xy,
            frac,
            dst,
            Interpolation::Bilinear,
            Border::Constant(0),
        )
        .expect("remap")
    });
    run("ti-ldc-mesh-m3", &|dst| {
        let mesh = Mesh::TiLdc(grid, ti);
        remap_mesh(
            &src,
            &mesh,
            dst,
            Interpolation::Bilinear,
            Border::Constant(0),
        )
        .expect("remap")
    });
    if !all_cores {
        return group.finish();
    }
    // The same on every core (row bands; the same bytes as one thread).
    run("float-map-all-cores", &|dst| {
        let (i, b) = (Interpolation::Bilinear, Border::Constant(0));
        remap_parallel(&src, mx, my, dst, i, b, 0).expect("remap")
    });
    run("fixed-map-all-cores", &|dst| {
        let (i, b) = (Interpolation::Bilinear, Border::Constant(0));
        remap_fixed_parallel(&src, xy, frac, dst, i, b, 0).expect("remap")
    });
    run("ti-ldc-mesh-m3-all-cores", &|dst| {
        let (i, b) = (Interpolation::Bilinear, Border::Constant(0));
        remap_mesh_parallel(&src, &Mesh::TiLdc(grid, ti), dst, i, b, 0).expect("remap")
    });
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10).measurement_time(std::time::Duration::from_secs(3));
    targets = maps
}
criterion_main!(benches);
