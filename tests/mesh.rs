//! Mesh tables: sizes, layouts decoded independently, error bounds, and remap from a mesh.

mod support;

use brown_conrady::maps::OutputCamera;
use brown_conrady::mesh::{remap_mesh, Mesh, MeshFormat, MeshGrid};
use brown_conrady::remap::{remap, remap_fixed, Border, ImageMut, ImageRef, Interpolation};
use brown_conrady::{Error, ImageSize};

const W: u32 = 640;
const H: u32 = 480;

fn camera() -> brown_conrady::Camera<f64> {
    support::camera::<f64>(
        [480.0, 480.0, 319.5, 239.5],
        [-0.28, 0.08, -0.01, 0.0008, -0.0005],
    )
}

fn dense_map() -> (Vec<f32>, Vec<f32>) {
    let cam = camera();
    let n = (W * H) as usize;
    let (mut mx, mut my) = (vec![0f32; n], vec![0f32; n]);
    cam.undistort_map(
        &OutputCamera::same_as(&cam),
        ImageSize::new(W, H).unwrap(),
        &mut mx,
        &mut my,
    )
    .unwrap();
    (mx, my)
}

#[test]
fn table_sizes_are_known_up_front() {
    const GRID: MeshGrid = MeshGrid::of(1920, 1080, 3);
    assert_eq!((GRID.cols, GRID.rows), (241, 136));
    // TI LDC rows: 241 vertices × 4 bytes = 964, padded to 976 bytes = 488 i16.
    assert_eq!(GRID.row_len(MeshFormat::TiLdc), 488);
    assert_eq!(GRID.row_len(MeshFormat::TiLdc) * 2 % 16, 0);
    assert_eq!(GRID.table_len(MeshFormat::F32), 241 * 136 * 2);
    let dw = MeshGrid::of(1920, 1080, 4);
    assert_eq!(dw.table_len(MeshFormat::Dw100), 121 * 69);
    // A static table sized at compile time.
    static TABLE: [u32; MeshGrid::of(320, 240, 4).table_len(MeshFormat::Dw100)] =
        [0; MeshGrid::of(320, 240, 4).table_len(MeshFormat::Dw100)];
    assert_eq!(TABLE.len(), 21 * 16);
    assert!(MeshGrid::new(ImageSize::new(10, 10).unwrap(), 11).is_err());
}

/// Bilinear interpolation of a decoded vertex grid, written independently of the library.
fn interpolate(
    vertex: &dyn Fn(usize, usize) -> (f64, f64),
    m: u32,
    u: usize,
    v: usize,
) -> (f64, f64) {
    let s = 1usize << m;
    let (c, r) = (u / s, v / s);
    let (fu, fv) = ((u % s) as f64 / s as f64, (v % s) as f64 / s as f64);
    let p = |a: (f64, f64), b: (f64, f64), t: f64| (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t);
    p(
        p(vertex(c, r), vertex(c + 1, r), fu),
        p(vertex(c, r + 1), vertex(c + 1, r + 1), fu),
        fv,
    )
}

fn max_error(vertex: &dyn Fn(usize, usize) -> (f64, f64), m: u32, mx: &[f32], my: &[f32]) -> f64 {
    let mut worst = 0.0f64;
    for v in 0..H as usize {
        for u in 0..W as usize {
            let (x, y) = interpolate(vertex, m, u, v);
            let i = v * W as usize + u;
            worst = worst.max((x - f64::from(mx[i])).hypot(y - f64::from(my[i])));
        }
    }
    worst
}

#[test]
fn every_format_decodes_as_documented_and_reports_its_error() {
    let cam = camera();
    let out = OutputCamera::same_as(&cam);
    let size = ImageSize::new(W, H).unwrap();
    let (mx, my) = dense_map();
    for m in [2, 3, 4, 5] {
        let grid = MeshGrid::new(size, m).unwrap();
        // f32: absolute positions.
        let mut f = vec![0f32; grid.table_len(MeshFormat::F32)];
        cam.mesh_f32(&out, size, m, &mut f).unwrap();
        let row = grid.row_len(MeshFormat::F32);
        let fv = |c: usize, r: usize| {
            (
                f64::from(f[r * row + 2 * c]),
                f64::from(f[r * row + 2 * c + 1]),
            )
        };
        let reported = cam.mesh_error(&out, size, &Mesh::F32(grid, &f)).unwrap();
        let ours = max_error(&fv, m, &mx, &my);
        assert!(
            (reported.max_px - ours).abs() < 1e-3,
            "f32 m={m}: {reported:?} vs {ours}"
        );
        // TI LDC: S16Q3 offsets from the vertex's own output pixel, zero padding.
        let mut t = vec![7i16; grid.table_len(MeshFormat::TiLdc)];
        cam.mesh_ti_ldc(&out, size, m, &mut t).unwrap();
        let row = grid.row_len(MeshFormat::TiLdc);
        assert!(
            t.chunks(row)
                .all(|r| r[2 * grid.cols as usize..].iter().all(|&p| p == 0)),
            "padding"
        );
        let s = f64::from(1u32 << m);
        let tv = |c: usize, r: usize| {
            (
                c as f64 * s + f64::from(t[r * row + 2 * c]) / 8.0,
                r as f64 * s + f64::from(t[r * row + 2 * c + 1]) / 8.0,
            )
        };
        let reported_ti = cam.mesh_error(&out, size, &Mesh::TiLdc(grid, &t)).unwrap();
        let ours_ti = max_error(&tv, m, &mx, &my);
        assert!(
            (reported_ti.max_px - ours_ti).abs() < 1e-3,
            "TI m={m}: {reported_ti:?} vs {ours_ti}"
        );
        // Quantization to 1/8 px adds at most half a step per axis.
        assert!(
            ours_ti <= ours + 0.0625f64.hypot(0.0625) + 1e-6,
            "TI m={m}: {ours_ti} vs {ours}"
        );
        eprintln!(
            "m = {m}: f32 mesh {:.4} px, TI LDC {:.4} px (max)",
            reported.max_px, reported_ti.max_px
        );
    }
    // DW100: UQ12.4, x low and y high.
    let grid = MeshGrid::new(size, 4).unwrap();
    let mut d = vec![0u32; grid.table_len(MeshFormat::Dw100)];
    cam.mesh_dw100(&out, size, &mut d).unwrap();
    let cols = grid.cols as usize;
    let dv = |c: usize, r: usize| {
        let e = d[r * cols + c];
        (f64::from(e & 0xFFFF) / 16.0, f64::from(e >> 16) / 16.0)
    };
    let reported = cam.mesh_error(&out, size, &Mesh::Dw100(grid, &d)).unwrap();
    assert!((reported.max_px - max_error(&dv, 4, &mx, &my)).abs() < 1e-3);
    assert!(reported.max_px < 0.5, "{reported:?}");
    // Finer meshes are closer.
    let err = |m| {
        let g = MeshGrid::new(size, m).unwrap();
        let mut f = vec![0f32; g.table_len(MeshFormat::F32)];
        cam.mesh_f32(&out, size, m, &mut f).unwrap();
        cam.mesh_error(&out, size, &Mesh::F32(g, &f))
            .unwrap()
            .max_px
    };
    assert!(err(2) < err(3) && err(3) < err(4) && err(4) < err(5));
}

#[test]
fn remap_from_a_mesh_matches_remap_from_the_dense_map() {
    let cam = camera();
    let out = OutputCamera::same_as(&cam);
    let size = ImageSize::new(W, H).unwrap();
    let (mx, my) = dense_map();
    // A smooth RGB image: mesh positions within a fraction of a pixel change it by little.
    let src_data: Vec<u8> = (0..H)
        .flat_map(|v| (0..W).flat_map(move |u| [(u / 3) as u8, (v / 2) as u8, ((u + v) / 5) as u8]))
        .collect();
    let src = ImageRef {
        data: &src_data,
        width: W,
        height: H,
        stride: (W * 3) as usize,
        channels: 3,
    };
    let run = |f: &dyn Fn(&mut ImageMut<'_, u8>)| {
        let mut data = vec![0u8; (W * H * 3) as usize];
        let mut dst = ImageMut {
            data: &mut data,
            width: W,
            height: H,
            stride: (W * 3) as usize,
            channels: 3,
        };
        f(&mut dst);
        data
    };
    let dense = run(&|dst| {
        remap(
            &src,
            &mx,
            &my,
            dst,
            Interpolation::Bilinear,
            Border::Constant(0),
        )
        .unwrap()
    });
    let grid = MeshGrid::new(size, 3).unwrap();
    let mut t = vec![0i16; grid.table_len(MeshFormat::TiLdc)];
    cam.mesh_ti_ldc(&out, size, 3, &mut t).unwrap();
    let meshed = run(&|dst| {
        remap_mesh(
            &src,
            &Mesh::TiLdc(grid, &t),
            dst,
            Interpolation::Bilinear,
            Border::Constant(0),
        )
        .unwrap()
    });
    let n = (W * H) as usize;
    let (mut xy, mut frac) = (vec![0i16; 2 * n], vec![0u16; n]);
    cam.undistort_map_fixed(&out, size, &mut xy, &mut frac)
        .unwrap();
    let fixed = run(&|dst| {
        remap_fixed(
            &src,
            &xy,
            &frac,
            dst,
            Interpolation::Bilinear,
            Border::Constant(0),
        )
        .unwrap()
    });
    // Compare away from the black border, where a sub-pixel shift can flip a pixel.
    let interior = |a: &[u8], b: &[u8]| {
        let mut worst = 0;
        for v in 40..H as usize - 40 {
            for i in 3 * 40..3 * (W as usize - 40) {
                let k = v * 3 * W as usize + i;
                worst = worst.max((i32::from(a[k]) - i32::from(b[k])).abs());
            }
        }
        worst
    };
    assert!(
        interior(&dense, &meshed) <= 2,
        "mesh vs dense: {}",
        interior(&dense, &meshed)
    );
    assert!(
        interior(&dense, &fixed) <= 1,
        "fixed vs dense: {}",
        interior(&dense, &fixed)
    );
}

#[test]
fn meshes_check_their_tables() {
    let cam = camera();
    let out = OutputCamera::same_as(&cam);
    let size = ImageSize::new(W, H).unwrap();
    let grid = MeshGrid::new(size, 3).unwrap();
    let mut short = vec![0f32; grid.table_len(MeshFormat::F32) - 1];
    assert!(matches!(
        cam.mesh_f32(&out, size, 3, &mut short),
        Err(Error::BufferTooSmall { .. })
    ));
    let mut t = vec![0i16; grid.table_len(MeshFormat::TiLdc)];
    assert!(matches!(
        cam.mesh_ti_ldc(&out, size, 11, &mut t),
        Err(Error::InvalidArgument {
            name: "step_log2",
            ..
        })
    ));
    cam.mesh_ti_ldc(&out, size, 3, &mut t).unwrap();
    // The grid of another size, or a DW100 grid that is not 16×16, is refused.
    let other = ImageSize::new(W + 64, H).unwrap();
    assert!(cam.mesh_error(&out, other, &Mesh::TiLdc(grid, &t)).is_err());
    let d = vec![0u32; grid.vertices()];
    assert!(matches!(
        cam.mesh_error(&out, size, &Mesh::Dw100(grid, &d)),
        Err(Error::InvalidArgument { name: "mesh", .. })
    ));
    let src_data = vec![0u8; (W * H) as usize];
    let src = ImageRef {
        data: &src_data,
        width: W,
        height: H,
        stride: W as usize,
        channels: 1,
    };
    let mut out_data = vec![0u8; (W * H) as usize];
    let mut dst = ImageMut {
        data: &mut out_data,
        width: W,
        height: H,
        stride: W as usize,
        channels: 1,
    };
    assert!(matches!(
        remap_mesh(
            &src,
            &Mesh::TiLdc(grid, &t[..t.len() - 1]),
            &mut dst,
            Interpolation::Bilinear,
            Border::Replicate
        ),
        Err(Error::BufferTooSmall { .. })
    ));
}
