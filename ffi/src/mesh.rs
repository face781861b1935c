//! Mesh tables for ISP warp blocks, and the optimal new camera.

use brown_conrady::maps::OutputCamera;
use brown_conrady::mesh::{Mesh, MeshFormat, MeshGrid};
use brown_conrady::{Camera, ImageSize};

use crate::guard::{boundary, check_pointer, decode, input, output, slice, slice_mut, Failure};
use crate::maps::map_cameras;
use crate::{bc_camera, bc_status};

/// A pixel rectangle: top-left pixel and size.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct bc_roi {
    /// Left column.
    pub x: u32,
    /// Top row.
    pub y: u32,
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
}

/// A mesh table's encoding (see `bc_mesh_size` for the layouts).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum bc_mesh_format {
    /// `float` absolute source positions, `x, y` per vertex.
    BC_MESH_F32 = 0,
    /// TI LDC: `int16_t` S16Q3 (1/8 px) offsets from the vertex's output pixel, `x, y` per
    /// vertex, each row padded with zeros to a multiple of 16 bytes.
    BC_MESH_TI_LDC = 1,
    /// NXP i.MX8MP DW100: `uint32_t` UQ12.4 (1/16 px) absolute positions, `x` in bits 0-15
    /// and `y` in bits 16-31, 16×16 blocks (`step_log2` = 4).
    BC_MESH_DW100 = 2,
}

/// How a `bc_mesh_format` arrives as an argument: any integer (shown as `bc_mesh_format`).
pub type bc_mesh_format_value = u32;

pub(crate) fn mesh_format(value: bc_mesh_format_value) -> Result<MeshFormat, Failure> {
    decode!(value, "format", bc_mesh_format {
        BC_MESH_F32 => MeshFormat::F32,
        BC_MESH_TI_LDC => MeshFormat::TiLdc,
        BC_MESH_DW100 => MeshFormat::Dw100,
    })
}

/// The size of a mesh table before filling it: the grid is `cols × rows` vertices, `2^step_log2`
/// output pixels apart (`cols = ⌈width / 2^m⌉ + 1`, `rows = ⌈height / 2^m⌉ + 1`), and the table
/// holds `*elements` values of the format's element type (`float`, `int16_t` or
/// `uint32_t`). `step_log2` is at most 10, and 4 for `BC_MESH_DW100`. `cols` and `rows` may be
/// NULL.
///
/// # Safety
/// `elements` points to a writable `size_t`; non-NULL `cols` and `rows` to writable `uint32_t`.
#[no_mangle]
pub unsafe extern "C" fn bc_mesh_size(
    width: u32,
    height: u32,
    step_log2: u32,
    format: bc_mesh_format_value,
    elements: *mut usize,
    cols: *mut u32,
    rows: *mut u32,
) -> bc_status {
    boundary(|| {
        let format = mesh_format(format)?;
        let out = output!(elements);
        let grid = MeshGrid::for_format(ImageSize::new(width, height)?, step_log2, format)?;
        *out = grid.table_len(format);
        // SAFETY: optional outputs, written when non-NULL (alignment checked by `output!`).
        if !cols.is_null() {
            *output!(cols) = grid.cols;
        }
        if !rows.is_null() {
            *output!(rows) = grid.rows;
        }
        Ok(())
    })
}

/// Fills a mesh table of `format` for the undistorted `width × height` output of `cam`
/// (seen with `new_cam`'s intrinsics, or `cam`'s when NULL), vertices `2^step_log2` pixels
/// apart. `table` points to `len` elements of the format's type (`float`, `int16_t` or
/// `uint32_t`), at least what `bc_mesh_size` reports (else `BC_BUFFER_TOO_SMALL`). If
/// `max_error_px` is not NULL it receives the largest distance, over every output pixel,
/// between the table interpolated as the hardware does and the exact map.
///
/// # Safety
/// `cam` (and a non-NULL `new_cam`) point to a `bc_camera`; `table` to `len` writable
/// elements of the format's type, aligned for it; a non-NULL `max_error_px` to a double.
#[no_mangle]
pub unsafe extern "C" fn bc_mesh_build(
    cam: *const bc_camera,
    new_cam: *const bc_camera,
    width: u32,
    height: u32,
    step_log2: u32,
    format: bc_mesh_format_value,
    table: *mut core::ffi::c_void,
    len: usize,
    max_error_px: *mut f64,
) -> bc_status {
    boundary(|| {
        // SAFETY: the caller's contract.
        let (camera, view) = unsafe { map_cameras(cam, core::ptr::null(), new_cam)? };
        let format = mesh_format(format)?;
        let size = ImageSize::new(width, height)?;
        let grid = MeshGrid::for_format(size, step_log2, format)?;
        if !max_error_px.is_null() {
            check_pointer(max_error_px as *const f64, "max_error_px")?;
        }
        // SAFETY: the caller's contract: `len` elements of the format's type at `table`.
        let mesh = unsafe { fill(&camera, &view, size, grid, format, table, len)? };
        if !max_error_px.is_null() {
            *output!(max_error_px) = camera.mesh_error(&view, size, &mesh)?.max_px;
        }
        Ok(())
    })
}

/// # Safety
/// `table` points to `len` writable, aligned elements of `format`'s type.
unsafe fn fill<'a>(
    camera: &Camera<f64>,
    view: &OutputCamera<f64>,
    size: ImageSize,
    grid: MeshGrid,
    format: MeshFormat,
    table: *mut core::ffi::c_void,
    len: usize,
) -> Result<Mesh<'a>, Failure> {
    // SAFETY (all three arms): forwarded from the caller's contract.
    Ok(match format {
        MeshFormat::F32 => {
            let t = unsafe { slice_mut(table.cast::<f32>(), len, "table")? };
            camera.mesh_f32(view, size, grid.step_log2, t)?;
            Mesh::F32(grid, unsafe { slice(table.cast::<f32>(), len, "table")? })
        }
        MeshFormat::TiLdc => {
            let t = unsafe { slice_mut(table.cast::<i16>(), len, "table")? };
            camera.mesh_ti_ldc(view, size, grid.step_log2, t)?;
            Mesh::TiLdc(grid, unsafe { slice(table.cast::<i16>(), len, "table")? })
        }
        MeshFormat::Dw100 => {
            let t = unsafe { slice_mut(table.cast::<u32>(), len, "table")? };
            camera.mesh_dw100(view, size, t)?;
            Mesh::Dw100(grid, unsafe { slice(table.cast::<u32>(), len, "table")? })
        }
    })
}

/// Intrinsics for the undistorted image of `cam`, like OpenCV's `getOptimalNewCameraMatrix`:
/// `alpha = 0` keeps only valid pixels, `alpha = 1` keeps every source pixel. Robust where
/// the distortion folds inside the image (border pixels beyond the valid domain are replaced
/// by the farthest invertible point towards the principal point). `new_cam` receives the
/// intrinsics with zero distortion; a non-NULL `valid_roi` the rectangle of the new
/// `new_width × new_height` image whose pixels all come from inside the source.
///
/// # Safety
/// `cam` points to a `bc_camera`; `new_cam` to a writable `bc_camera`; a non-NULL
/// `valid_roi` to a writable `bc_roi`.
#[no_mangle]
pub unsafe extern "C" fn bc_optimal_new_camera(
    cam: *const bc_camera,
    width: u32,
    height: u32,
    alpha: f64,
    new_width: u32,
    new_height: u32,
    new_cam: *mut bc_camera,
    valid_roi: *mut bc_roi,
) -> bc_status {
    boundary(|| {
        let camera = input!(cam).to_camera()?;
        let out = output!(new_cam);
        if !valid_roi.is_null() {
            check_pointer(valid_roi as *const bc_roi, "valid_roi")?;
        }
        let new = camera.optimal_new_intrinsics(
            ImageSize::new(width, height)?,
            alpha,
            ImageSize::new(new_width, new_height)?,
        )?;
        let k = new.intrinsics;
        *out = bc_camera {
            fx: k.fx,
            fy: k.fy,
            cx: k.cx,
            cy: k.cy,
            ..bc_camera::default()
        };
        if !valid_roi.is_null() {
            let r = new.valid_roi;
            *output!(valid_roi) = bc_roi {
                x: r.x,
                y: r.y,
                width: r.width,
                height: r.height,
            };
        }
        Ok(())
    })
}
