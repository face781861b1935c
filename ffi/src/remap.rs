//! Remap of 8-bit, 16-bit and float images through float maps, fixed-point maps and mesh
//! tables, with the interpolation, border and thread count the caller chooses.

use core::ffi::c_void;

use brown_conrady::mesh::{Mesh, MeshFormat, MeshGrid};
use brown_conrady::remap::{
    image_samples, remap_from_parallel, Border, ImageMut, ImageRef, Interpolation, Sample,
    SourceMap,
};

use crate::guard::{
    boundary, checked_bytes, decode, ensure_disjoint, input, map_extent, output, slice, slice_mut,
    Failure,
};
use crate::mesh::mesh_format;
use crate::{bc_mesh_format_value, bc_status};

/// The type of one sample (one channel of one pixel).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum bc_pixel_type {
    /// uint8_t (OpenCV's CV_8U).
    BC_PIXEL_U8 = 0,
    /// uint16_t (CV_16U).
    BC_PIXEL_U16 = 1,
    /// float (CV_32F).
    BC_PIXEL_F32 = 2,
}

/// How a position between pixel centres is sampled. The numbers are OpenCV's.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum bc_interpolation {
    /// The nearest pixel (cv::INTER_NEAREST).
    BC_INTER_NEAREST = 0,
    /// Bilinear interpolation of the four nearest pixels (cv::INTER_LINEAR).
    BC_INTER_LINEAR = 1,
}

/// What lies outside the source image. The numbers are OpenCV's.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum bc_border_mode {
    /// The options' border_value in every channel (cv::BORDER_CONSTANT).
    BC_BORDER_CONSTANT = 0,
    /// The nearest edge pixel (cv::BORDER_REPLICATE).
    BC_BORDER_REPLICATE = 1,
}

/// A view of an image in the caller's memory: rows of width · channels interleaved samples
/// of pixel_type, stride bytes apart (OpenCV's cv::Mat data, cols, rows, step, channels()
/// and depth()). The library never keeps, frees or reallocates data. A source image's data
/// is only read; a destination's is written.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct bc_image {
    /// The first sample of the first row, aligned for pixel_type.
    pub data: *mut c_void,
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Bytes from the start of one row to the next: a multiple of the sample size, at least
    /// width · channels samples.
    pub stride: usize,
    /// Channels per pixel: 1, 3 or 4.
    pub channels: u32,
    /// The type of each sample, a bc_pixel_type (a fixed-size integer: enum sizes differ
    /// between compilers).
    pub pixel_type: u32,
}

/// How bc_remap, bc_remap_fixed and bc_remap_mesh sample. Start from
/// bc_remap_options_default; every field is validated.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct bc_remap_options {
    /// A bc_interpolation: BC_INTER_LINEAR (the default) or BC_INTER_NEAREST.
    pub interpolation: u32,
    /// A bc_border_mode: BC_BORDER_CONSTANT (the default) or BC_BORDER_REPLICATE.
    pub border: u32,
    /// The value outside the source under BC_BORDER_CONSTANT (default 0), in the pixel
    /// type's units: rounded and saturated for integer images. Must be finite.
    pub border_value: f64,
    /// Threads to run on: 1 (the default) runs on the calling thread; 0 means one per
    /// available core. The destination is cut into bands of rows, a few per thread, on
    /// threads started and joined within the call (or, for a library built with the
    /// feature `parallel`, a pool of the library's own kept between calls); the result is
    /// the same to the bit for every count.
    pub threads: u32,
}

impl Default for bc_remap_options {
    fn default() -> Self {
        bc_remap_options {
            interpolation: bc_interpolation::BC_INTER_LINEAR as u32,
            border: bc_border_mode::BC_BORDER_CONSTANT as u32,
            border_value: 0.0,
            threads: 1,
        }
    }
}

/// Writes the default remap options into out: bilinear, constant border 0, one thread.
/// Reentrant.
///
/// # Safety
/// `out` points to a writable `bc_remap_options`.
#[no_mangle]
pub unsafe extern "C" fn bc_remap_options_default(out: *mut bc_remap_options) -> bc_status {
    boundary(|| {
        *output!(out) = bc_remap_options::default();
        Ok(())
    })
}

/// The checked options: interpolation, border value as f64 (NaN for replicate), threads.
struct Options {
    interpolation: Interpolation,
    border: Option<f64>,
    threads: usize,
}

impl Options {
    /// The checked options behind a possibly NULL pointer (the defaults for NULL).
    ///
    /// # Safety
    /// A non-NULL `options` points to a `bc_remap_options`.
    unsafe fn from_c(options: *const bc_remap_options) -> Result<Options, Failure> {
        let o = if options.is_null() {
            bc_remap_options::default()
        } else {
            input!(options)
        };
        let interpolation = decode!(o.interpolation, "options.interpolation", bc_interpolation {
            BC_INTER_NEAREST => Interpolation::Nearest,
            BC_INTER_LINEAR => Interpolation::Bilinear,
        })?;
        let constant = decode!(o.border, "options.border", bc_border_mode {
            BC_BORDER_CONSTANT => true,
            BC_BORDER_REPLICATE => false,
        })?;
        if constant && !o.border_value.is_finite() {
            return Err(Failure::invalid(
                "options.border_value is not finite".to_owned(),
            ));
        }
        let border = constant.then_some(o.border_value);
        Ok(Options {
            interpolation,
            border,
            threads: o.threads as usize,
        })
    }

    fn border<S: Sample>(&self) -> Border<S> {
        match self.border {
            Some(v) => Border::Constant(S::from_f32(v as f32)),
            None => Border::Replicate,
        }
    }
}

/// An image view's samples: the checked slice length for samples of `S`.
fn samples<S>(image: &bc_image, name: &str) -> Result<(usize, usize), Failure> {
    let size = size_of::<S>();
    if !image.stride.is_multiple_of(size) {
        return Err(Failure::invalid(format!(
            "{name}.stride is not a multiple of the sample size ({size} bytes)"
        )));
    }
    let len = image_samples(
        image.width,
        image.height,
        image.stride / size,
        image.channels,
    )
    .map_err(|e| Failure::invalid(format!("{name}: {e}")))?;
    Ok((len, checked_bytes::<S>(len, name)?))
}

/// Remaps `src` into `dst` through `map`, whose buffers span `inputs` (address,
/// bytes) and must not overlap `dst`.
///
/// # Safety
/// The views' data point to the layouts they describe: `src` readable, `dst` writable, and
/// nothing else writes them during the call.
pub(crate) unsafe fn remap_views(
    src: *const bc_image,
    dst: *const bc_image,
    map: SourceMap<'_>,
    inputs: &[(usize, usize)],
    options: *const bc_remap_options,
) -> Result<(), Failure> {
    let (src, dst) = (input!(src), input!(dst));
    // SAFETY: the caller's contract.
    let options = unsafe { Options::from_c(options)? };
    if src.pixel_type != dst.pixel_type {
        return Err(Failure::invalid(
            "src and dst have different pixel types".to_owned(),
        ));
    }
    let pixel_type = decode!(src.pixel_type, "src.pixel_type", bc_pixel_type {
        BC_PIXEL_U8 => bc_pixel_type::BC_PIXEL_U8,
        BC_PIXEL_U16 => bc_pixel_type::BC_PIXEL_U16,
        BC_PIXEL_F32 => bc_pixel_type::BC_PIXEL_F32,
    })?;
    // SAFETY (each arm): the caller's contract, passed on.
    match pixel_type {
        bc_pixel_type::BC_PIXEL_U8 => unsafe {
            remap_typed::<u8>(&src, &dst, map, inputs, &options)
        },
        bc_pixel_type::BC_PIXEL_U16 => unsafe {
            remap_typed::<u16>(&src, &dst, map, inputs, &options)
        },
        bc_pixel_type::BC_PIXEL_F32 => unsafe {
            remap_typed::<f32>(&src, &dst, map, inputs, &options)
        },
    }
}

/// [`remap_views`] once the sample type is known.
///
/// # Safety
/// As [`remap_views`].
unsafe fn remap_typed<S: Sample + Send + Sync>(
    src: &bc_image,
    dst: &bc_image,
    map: SourceMap<'_>,
    inputs: &[(usize, usize)],
    options: &Options,
) -> Result<(), Failure> {
    let (src_len, src_bytes) = samples::<S>(src, "src")?;
    let (dst_len, dst_bytes) = samples::<S>(dst, "dst")?;
    let dst_span = (dst.data as usize, dst_bytes);
    ensure_disjoint((src.data as usize, src_bytes), dst_span, "src and dst")?;
    for &input in inputs {
        ensure_disjoint(input, dst_span, "a map and dst")?;
    }
    // SAFETY: the caller's contract; dst overlaps none of the inputs (checked).
    let (src_data, dst_data) = unsafe {
        (
            slice(src.data.cast_const().cast::<S>(), src_len, "src.data")?,
            slice_mut(dst.data.cast::<S>(), dst_len, "dst.data")?,
        )
    };
    let size = size_of::<S>();
    let src = ImageRef::new(
        src_data,
        src.width,
        src.height,
        src.stride / size,
        src.channels,
    )?;
    let mut dst = ImageMut::new(
        dst_data,
        dst.width,
        dst.height,
        dst.stride / size,
        dst.channels,
    )?;
    let (interpolation, border, threads) = (
        options.interpolation,
        options.border::<S>(),
        options.threads,
    );
    Ok(remap_from_parallel(
        &src,
        &map,
        &mut dst,
        interpolation,
        border,
        threads,
    )?)
}

/// The entries a map for the destination spans and the map stride to use (0 means the
/// destination's width).
///
/// # Safety
/// `dst` points to a `bc_image` (NULL is an error).
unsafe fn map_layout(dst: *const bc_image, map_stride: usize) -> Result<(usize, usize), Failure> {
    let d = input!(dst);
    let (stride, n) = map_extent(d.width, d.height, map_stride)?;
    Ok((n, stride))
}

/// Remaps an image through float maps: `dst(u, v) = src(map_x[i], map_y[i])` with
/// `i = v · map_stride + u` (map_stride 0 means dst's width), as cv::remap with CV_32FC1 maps.
/// src and dst have the same pixel type and channels; their sizes may differ. A NaN or
/// infinite map entry gives the border value (black under BC_BORDER_REPLICATE). options
/// NULL means bc_remap_options_default. The maps and src must not overlap dst. Integer
/// images blend in fixed point, within half a level plus 1/256 of a level of exact
/// bilinear interpolation.
///
/// # Safety
/// `src` and `dst` point to `bc_image`s whose data hold the layouts they describe (src
/// readable, dst writable); the maps to `(dst.height - 1) · map_stride + dst.width` floats
/// each; `options` is NULL or points to a `bc_remap_options`.
#[no_mangle]
pub unsafe extern "C" fn bc_remap(
    src: *const bc_image,
    map_x: *const f32,
    map_y: *const f32,
    map_stride: usize,
    dst: *const bc_image,
    options: *const bc_remap_options,
) -> bc_status {
    boundary(|| {
        // SAFETY: the caller's contract.
        let (n, stride) = unsafe { map_layout(dst, map_stride)? };
        let bytes = checked_bytes::<f32>(n, "maps")?;
        // SAFETY: the caller's contract: n floats at each map.
        let (x, y) = unsafe { (slice(map_x, n, "map_x")?, slice(map_y, n, "map_y")?) };
        let inputs = [(map_x as usize, bytes), (map_y as usize, bytes)];
        let map = SourceMap::Float { x, y, stride };
        // SAFETY: the caller's contract, passed on.
        unsafe { remap_views(src, dst, map, &inputs, options) }
    })
}

/// Remaps an image through OpenCV's fixed-point map pair (CV_16SC2 + CV_16UC1, as
/// bc_undistort_rectify_map_fixed or cv::convertMaps make): pixel i = v · map_stride + u
/// samples src at `xy[2i] + (frac[i] & 31) / 32`, `xy[2i + 1] + (frac[i] >> 5) / 32`.
/// Otherwise as bc_remap.
///
/// # Safety
/// As `bc_remap`, with `xy` pointing to `2 · ((dst.height - 1) · map_stride + dst.width)`
/// int16 and `frac` to half as many uint16.
#[no_mangle]
pub unsafe extern "C" fn bc_remap_fixed(
    src: *const bc_image,
    xy: *const i16,
    frac: *const u16,
    map_stride: usize,
    dst: *const bc_image,
    options: *const bc_remap_options,
) -> bc_status {
    boundary(|| {
        // SAFETY: the caller's contract.
        let (n, stride) = unsafe { map_layout(dst, map_stride)? };
        let (xy_bytes, frac_bytes) = (
            checked_bytes::<[i16; 2]>(n, "xy")?,
            checked_bytes::<u16>(n, "frac")?,
        );
        // SAFETY: the caller's contract: 2n int16 at xy, n uint16 at frac.
        let (xy_s, frac_s) = unsafe { (slice(xy, 2 * n, "xy")?, slice(frac, n, "frac")?) };
        let inputs = [(xy as usize, xy_bytes), (frac as usize, frac_bytes)];
        let map = SourceMap::Fixed {
            xy: xy_s,
            frac: frac_s,
            stride,
        };
        // SAFETY: the caller's contract, passed on.
        unsafe { remap_views(src, dst, map, &inputs, options) }
    })
}

/// Remaps an image straight from a mesh table of format, vertices 2^step_log2 pixels apart
/// over dst's size (as bc_mesh_build fills it), interpolating the mesh bilinearly per pixel
/// as the warp block does: no dense map in memory. table holds len elements of the format's
/// type, at least what bc_mesh_size reports. Otherwise as bc_remap.
///
/// # Safety
/// As `bc_remap`, with `table` pointing to `len` readable elements of the format's type,
/// aligned for it.
#[no_mangle]
pub unsafe extern "C" fn bc_remap_mesh(
    src: *const bc_image,
    table: *const c_void,
    len: usize,
    format: bc_mesh_format_value,
    step_log2: u32,
    dst: *const bc_image,
    options: *const bc_remap_options,
) -> bc_status {
    boundary(|| {
        let format = mesh_format(format)?;
        let d = input!(dst);
        let grid = MeshGrid::for_format(
            brown_conrady::ImageSize::new(d.width, d.height)?,
            step_log2,
            format,
        )?;
        // SAFETY (each arm): the caller's contract: len elements of the format's type.
        let (mesh, bytes) = unsafe {
            match format {
                MeshFormat::F32 => (
                    Mesh::F32(grid, slice(table.cast::<f32>(), len, "table")?),
                    checked_bytes::<f32>(len, "table")?,
                ),
                MeshFormat::TiLdc => (
                    Mesh::TiLdc(grid, slice(table.cast::<i16>(), len, "table")?),
                    checked_bytes::<i16>(len, "table")?,
                ),
                MeshFormat::Dw100 => (
                    Mesh::Dw100(grid, slice(table.cast::<u32>(), len, "table")?),
                    checked_bytes::<u32>(len, "table")?,
                ),
            }
        };
        let inputs = [(table as usize, bytes)];
        // SAFETY: the caller's contract, passed on.
        unsafe { remap_views(src, dst, SourceMap::Mesh(mesh), &inputs, options) }
    })
}
