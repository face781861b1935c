//! Map generation and remap at 1920×1080, single thread, and the remaps on every core.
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

/// A textured RGB frame.
fn frame() -> Vec<u8> {
    (0..H)
        .flat_map(|v| {
            (0..W).flat_map(move |u| [(u % 251) as u8, (v % 241) as u8, ((u ^ v) % 256) as u8])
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

    let src_data = frame();
    let src = ImageRef {
        data: &src_data,
        width: W,
        height: H,
        stride: 3 * W as usize,
        channels: 3,
    };
    let mut out = vec![0u8; 3 * n];
    cam64
        .undistort_map(&out64, size, &mut mx, &mut my)
        .expect("map");
    let grid = MeshGrid::new(size, 3).expect("grid");
    let mut ti = vec![0i16; grid.table_len(MeshFormat::TiLdc)];
    cam64.mesh_ti_ldc(&out64, size, 3, &mut ti).expect("mesh");
    let mut group = c.benchmark_group("remap-rgb8");
    group.throughput(Throughput::Elements(n as u64));
    let mut run = |name: &str, f: &dyn Fn(&mut ImageMut<'_, u8>)| {
        group.bench_function(name, |b| {
            b.iter(|| {
                let mut dst = ImageMut {
                    data: &mut out,
                    width: W,
                    height: H,
                    stride: 3 * W as usize,
                    channels: 3,
                };
                f(&mut dst)
            })
        });
    };
    run("float-map", &|dst| {
        remap(
            &src,
            &mx,
            &my,
            dst,
            Interpolation::Bilinear,
            Border::Constant(0),
        )
        .expect("remap")
    });
    run("fixed-map", &|dst| {
        remap_fixed(
            &src,
            &xy,
            &frac,
            dst,
            Interpolation::Bilinear,
            Border::Constant(0),
        )
        .expect("remap")
    });
    run("ti-ldc-mesh-m3", &|dst| {
        remap_mesh(
            &src,
            &Mesh::TiLdc(grid, &ti),
            dst,
            Interpolation::Bilinear,
            Border::Constant(0),
        )
        .expect("remap")
    });
    // The same on every core (row bands; the same bytes as one thread).
    run("float-map-all-cores", &|dst| {
        remap_parallel(
            &src,
            &mx,
            &my,
            dst,
            Interpolation::Bilinear,
            Border::Constant(0),
            0,
        )
        .expect("remap")
    });
    run("fixed-map-all-cores", &|dst| {
        remap_fixed_parallel(
            &src,
            &xy,
            &frac,
            dst,
            Interpolation::Bilinear,
            Border::Constant(0),
            0,
        )
        .expect("remap")
    });
    run("ti-ldc-mesh-m3-all-cores", &|dst| {
        remap_mesh_parallel(
            &src,
            &Mesh::TiLdc(grid, &ti),
            dst,
            Interpolation::Bilinear,
            Border::Constant(0),
            0,
        )
        .expect("remap")
    });
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10).measurement_time(std::time::Duration::from_secs(3));
    targets = maps
}
criterion_main!(benches);
