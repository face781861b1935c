//! Undistortion and distortion maps, and the 8-bit remap calls kept from the first ABI.

use brown_conrady::maps::OutputCamera;
use brown_conrady::{Camera, ImageSize};

use crate::guard::{
    boundary, checked_bytes, ensure_disjoint, input, map_extent, output, slice, slice_mut, Failure,
};
use crate::remap::{bc_image, bc_pixel_type, bc_remap, bc_remap_options};
use crate::{bc_camera, bc_status};

/// The camera and the output view of a map call: `new_cam` NULL means `cam`'s intrinsics,
/// `rotation` NULL the identity (else 9 doubles, row-major).
///
/// # Safety
/// `cam` points to a `bc_camera`, a non-NULL `new_cam` too, a non-NULL `rotation` to 9
/// doubles (NULL `cam` is an error).
pub(crate) unsafe fn map_cameras(
    cam: *const bc_camera,
    rotation: *const f64,
    new_cam: *const bc_camera,
) -> Result<(Camera<f64>, OutputCamera<f64>), Failure> {
    let camera = input!(cam).to_camera()?;
    let mut output = if new_cam.is_null() {
        OutputCamera::same_as(&camera)
    } else {
        let n = input!(new_cam);
        OutputCamera::new(brown_conrady::Intrinsics {
            fx: n.fx,
            fy: n.fy,
            cx: n.cx,
            cy: n.cy,
        })
    };
    if !rotation.is_null() {
        // SAFETY: the caller's contract: 9 readable doubles at a non-NULL `rotation`.
        let r = unsafe { slice(rotation, 9, "R")? };
        output.rotation = [[r[0], r[1], r[2]], [r[3], r[4], r[5]], [r[6], r[7], r[8]]];
    }
    Ok((camera, output))
}

/// The size of a map, its row stride (0: the width) and the entries one plane spans,
/// checked against `len`.
fn map_layout(
    width: u32,
    height: u32,
    map_stride: usize,
    len: usize,
) -> Result<(ImageSize, usize, usize), Failure> {
    let size = ImageSize::new(width, height)?;
    let (stride, needed) = map_extent(width, height, map_stride)?;
    if len < needed {
        return Err(brown_conrady::Error::BufferTooSmall {
            needed,
            actual: len,
        }
        .into());
    }
    Ok((size, stride, needed))
}

/// Two float planes of `len` entries at `map_x` and `map_y`, checked not to overlap.
///
/// # Safety
/// `map_x` and `map_y` point to `len` writable floats each.
unsafe fn float_planes<'a>(
    map_x: *mut f32,
    map_y: *mut f32,
    len: usize,
) -> Result<(&'a mut [f32], &'a mut [f32]), Failure> {
    let bytes = checked_bytes::<f32>(len, "len")?;
    ensure_disjoint(
        (map_x as usize, bytes),
        (map_y as usize, bytes),
        "map_x and map_y",
    )?;
    // SAFETY: the caller's contract; the two maps are disjoint (checked).
    unsafe {
        Ok((
            slice_mut(map_x, len, "map_x")?,
            slice_mut(map_y, len, "map_y")?,
        ))
    }
}

/// For each pixel of the undistorted `width × height` output, where to sample the distorted
/// image of `cam`: OpenCV's `initUndistortRectifyMap(K, D, R=None, newK, size, CV_32FC1)`.
/// `new_cam` NULL means the same intrinsics as `cam` (as `cv::undistort`); only its fx, fy,
/// cx, cy are used. `len` is the element count of each map and must be at least
/// `width · height` (else `BC_BUFFER_TOO_SMALL`); the maps are row-major and must not
/// overlap. Nothing is written on failure. The camera is evaluated in f32, as the map is
/// stored (within 1e-3 px of the f64 evaluation on a 1920 px image, and faster).
/// `bc_undistort_rectify_map_f32` adds a rotation and a row stride.
///
/// # Safety
/// `cam` (and a non-NULL `new_cam`) point to a `bc_camera`; `map_x` and `map_y` to `len`
/// writable floats each.
#[no_mangle]
pub unsafe extern "C" fn bc_undistort_map_f32(
    cam: *const bc_camera,
    new_cam: *const bc_camera,
    width: u32,
    height: u32,
    map_x: *mut f32,
    map_y: *mut f32,
    len: usize,
) -> bc_status {
    // SAFETY: the caller's contract, passed on.
    unsafe {
        bc_undistort_rectify_map_f32(
            cam,
            core::ptr::null(),
            new_cam,
            width,
            height,
            map_x,
            map_y,
            0,
            len,
        )
    }
}

/// OpenCV's `initUndistortRectifyMap(K, D, R, newK, size, CV_32FC1)` in full: for each pixel
/// `(u, v)` of the `width × height` output seen by `new_cam` (or `cam`'s intrinsics when
/// NULL; only its fx, fy, cx, cy are used) after the rectifying rotation `R` (9 doubles,
/// row-major, as `cv::stereoRectify` gives it; NULL is the identity), where to sample the
/// distorted image of `cam`, written at `v · map_stride + u` (`map_stride` 0 means
/// `width`; the entries between rows are left as they are). Each map holds `len` floats, at
/// least `(height - 1) · map_stride + width` (else `BC_BUFFER_TOO_SMALL`); the two must
/// not overlap. The camera is evaluated in f32, as the map is stored (within 1e-3 px of
/// the f64 evaluation on a 1920 px image). Nothing is written on failure.
///
/// # Safety
/// `cam` (and a non-NULL `new_cam`) point to a `bc_camera`; a non-NULL `R` to 9 doubles;
/// `map_x` and `map_y` to `len` writable floats each.
#[no_mangle]
#[allow(non_snake_case)] // `R`, as OpenCV names it
pub unsafe extern "C" fn bc_undistort_rectify_map_f32(
    cam: *const bc_camera,
    R: *const f64,
    new_cam: *const bc_camera,
    width: u32,
    height: u32,
    map_x: *mut f32,
    map_y: *mut f32,
    map_stride: usize,
    len: usize,
) -> bc_status {
    boundary(|| {
        // SAFETY: the caller's contract.
        let (camera, output) = unsafe { map_cameras(cam, R, new_cam)? };
        let (size, stride, _) = map_layout(width, height, map_stride, len)?;
        // SAFETY: the caller's contract.
        let (mx, my) = unsafe { float_planes(map_x, map_y, len)? };
        // The map is f32: evaluated in f32 (within 1e-3 px of f64 at 1920 px, about 1.6
        // times faster).
        let (camera, output) = (camera.to_f32()?, output.to_f32());
        Ok(camera.undistort_map_strided(&output, size, stride, mx, my)?)
    })
}

/// `bc_undistort_map_f32` in OpenCV's fixed-point layout (`CV_16SC2` + `CV_16UC1`, for
/// `cv::remap`): `xy` holds `2·len` values, the integer parts `(x, y)` of each pixel;
/// `frac[i] = (fy·32 + fx)` with the fractions in 1/32 px. Identical to OpenCV but for rare
/// rounding ties. Coordinates saturate at ±32767. `bc_undistort_rectify_map_fixed` adds a
/// rotation and a row stride.
///
/// # Safety
/// `cam` (and a non-NULL `new_cam`) point to a `bc_camera`; `xy` to `2·len` writable
/// int16 and `frac` to `len` writable uint16.
#[no_mangle]
pub unsafe extern "C" fn bc_undistort_map_fixed(
    cam: *const bc_camera,
    new_cam: *const bc_camera,
    width: u32,
    height: u32,
    xy: *mut i16,
    frac: *mut u16,
    len: usize,
) -> bc_status {
    // SAFETY: the caller's contract, passed on.
    unsafe {
        bc_undistort_rectify_map_fixed(
            cam,
            core::ptr::null(),
            new_cam,
            width,
            height,
            xy,
            frac,
            0,
            len,
        )
    }
}

/// `bc_undistort_rectify_map_f32` in OpenCV's fixed-point layout (`CV_16SC2` + `CV_16UC1`):
/// pixel `i = v · map_stride + u` has its integer parts at `xy[2i]`, `xy[2i + 1]` and
/// `frac[i] = (fy·32 + fx)` with the fractions in 1/32 px; `xy` holds `2·len` values and
/// `frac` `len`. Evaluated in f64; identical to OpenCV but for rare rounding ties;
/// coordinates saturate at ±32767.
///
/// # Safety
/// As `bc_undistort_rectify_map_f32`, with `xy` pointing to `2·len` writable int16 and
/// `frac` to `len` writable uint16.
#[no_mangle]
#[allow(non_snake_case)] // `R`, as OpenCV names it
pub unsafe extern "C" fn bc_undistort_rectify_map_fixed(
    cam: *const bc_camera,
    R: *const f64,
    new_cam: *const bc_camera,
    width: u32,
    height: u32,
    xy: *mut i16,
    frac: *mut u16,
    map_stride: usize,
    len: usize,
) -> bc_status {
    boundary(|| {
        // SAFETY: the caller's contract.
        let (camera, output) = unsafe { map_cameras(cam, R, new_cam)? };
        let (size, stride, _) = map_layout(width, height, map_stride, len)?;
        let xy_len = len
            .checked_mul(2)
            .ok_or_else(|| Failure::invalid("len is too large".to_owned()))?;
        let (xy_bytes, frac_bytes) = (
            checked_bytes::<i16>(xy_len, "xy")?,
            checked_bytes::<u16>(len, "frac")?,
        );
        ensure_disjoint(
            (xy as usize, xy_bytes),
            (frac as usize, frac_bytes),
            "xy and frac",
        )?;
        // SAFETY: the caller's contract; the two buffers are disjoint (checked).
        let (xy, frac) = unsafe { (slice_mut(xy, xy_len, "xy")?, slice_mut(frac, len, "frac")?) };
        Ok(camera.undistort_map_fixed_strided(&output, size, stride, xy, frac)?)
    })
}

/// The other direction: for each pixel `(u, v)` of the distorted `width × height` image of
/// `cam`, where to sample a pinhole image seen by `source_cam` (or `cam`'s intrinsics when
/// NULL; only its fx, fy, cx, cy are used) after the rotation `R` (NULL: the identity),
/// written at `v · map_stride + u` as in `bc_undistort_rectify_map_f32`. Remapping a pinhole
/// image through it renders the image the camera would take. The inverse model is solved
/// per pixel (in f64); pixels that cannot be undistorted get NaN, which remap turns into
/// the border value, and a non-NULL `unmapped` receives how many there are. Nothing is
/// written on failure.
///
/// # Safety
/// As `bc_undistort_rectify_map_f32`; a non-NULL `unmapped` points to a writable `size_t`.
#[no_mangle]
#[allow(non_snake_case)] // `R`, as OpenCV names it
pub unsafe extern "C" fn bc_distort_map_f32(
    cam: *const bc_camera,
    R: *const f64,
    source_cam: *const bc_camera,
    width: u32,
    height: u32,
    map_x: *mut f32,
    map_y: *mut f32,
    map_stride: usize,
    len: usize,
    unmapped: *mut usize,
) -> bc_status {
    boundary(|| {
        // SAFETY: the caller's contract.
        let (camera, source) = unsafe { map_cameras(cam, R, source_cam)? };
        let (size, stride, _) = map_layout(width, height, map_stride, len)?;
        if !unmapped.is_null() {
            crate::guard::check_pointer(unmapped.cast_const(), "unmapped")?;
        }
        // SAFETY: the caller's contract.
        let (mx, my) = unsafe { float_planes(map_x, map_y, len)? };
        let report = camera.distort_map_strided(&source, size, stride, mx, my)?;
        if !unmapped.is_null() {
            *output!(unmapped) = report.invalid + report.out_of_domain + report.not_converged;
        }
        Ok(())
    })
}

/// Remaps an 8-bit image with float maps: `dst(u, v) = src(map_x[i], map_y[i])` for
/// `i = v·dst_w + u`, bilinear, constant border 0 (pixels sampled outside `src` are black;
/// NaN map entries too). `channels` is 1, 3 or 4 in both images; strides are in bytes and at
/// least `width · channels`; the maps hold `dst_w · dst_h` elements. `src` and `dst` must
/// not overlap.
///
/// # Safety
/// `src` points to `(src_h - 1)·src_stride + src_w·channels` readable bytes, `dst` to
/// `(dst_h - 1)·dst_stride + dst_w·channels` writable bytes, the maps to `dst_w · dst_h`
/// floats each.
#[no_mangle]
pub unsafe extern "C" fn bc_remap_u8(
    src: *const u8,
    src_w: u32,
    src_h: u32,
    src_stride: usize,
    channels: u32,
    map_x: *const f32,
    map_y: *const f32,
    dst: *mut u8,
    dst_w: u32,
    dst_h: u32,
    dst_stride: usize,
) -> bc_status {
    // SAFETY: the caller's contract, passed on.
    unsafe {
        bc_remap_u8_parallel(
            src, src_w, src_h, src_stride, channels, map_x, map_y, dst, dst_w, dst_h, dst_stride, 1,
        )
    }
}

/// `bc_remap_u8` on `threads` threads (0: one per available core): the destination is cut
/// into bands of rows, a few per thread, as `bc_remap_options.threads` says; the result is
/// the same to the bit as with one thread. `bc_remap` takes the same options and more.
///
/// # Safety
/// As `bc_remap_u8`.
///
/// # Thread safety
/// Reentrant: calls on other threads may run at the same time.
#[no_mangle]
pub unsafe extern "C" fn bc_remap_u8_parallel(
    src: *const u8,
    src_w: u32,
    src_h: u32,
    src_stride: usize,
    channels: u32,
    map_x: *const f32,
    map_y: *const f32,
    dst: *mut u8,
    dst_w: u32,
    dst_h: u32,
    dst_stride: usize,
    threads: u32,
) -> bc_status {
    let view = |data: *const u8, width, height, stride| bc_image {
        data: data.cast_mut().cast(),
        width,
        height,
        stride,
        channels,
        pixel_type: bc_pixel_type::BC_PIXEL_U8 as u32,
    };
    let (src, dst) = (
        view(src, src_w, src_h, src_stride),
        view(dst, dst_w, dst_h, dst_stride),
    );
    let options = bc_remap_options {
        threads,
        ..bc_remap_options::default()
    };
    // SAFETY: the caller's contract, passed on in views.
    unsafe { bc_remap(&src, map_x, map_y, 0, &dst, &options) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_f32_map_is_within_a_thousandth_of_a_pixel_of_the_f64_map() {
        let (w, h) = (1920u32, 1080u32);
        for (k1, k2, k3, p1, p2) in [
            (-0.32, 0.11, -0.015, 0.0008, -0.0005),
            (-0.05, 0.01, 0.0, 0.0, 0.0),
            (0.08, -0.02, 0.004, 0.001, 0.002),
        ] {
            let cam = bc_camera {
                fx: 1000.0,
                fy: 1002.0,
                cx: 959.3,
                cy: 541.1,
                k1,
                k2,
                k3,
                p1,
                p2,
            };
            let n = (w * h) as usize;
            let (mut mx, mut my) = (vec![0f32; n], vec![0f32; n]);
            // SAFETY: valid camera and buffers of n floats.
            let status = unsafe {
                bc_undistort_map_f32(
                    &cam,
                    core::ptr::null(),
                    w,
                    h,
                    mx.as_mut_ptr(),
                    my.as_mut_ptr(),
                    n,
                )
            };
            assert_eq!(status, bc_status::BC_OK);
            let camera = cam.to_camera().unwrap();
            let (mut ex, mut ey) = (vec![0f32; n], vec![0f32; n]);
            camera
                .undistort_map(
                    &OutputCamera::same_as(&camera),
                    ImageSize::new(w, h).unwrap(),
                    &mut ex,
                    &mut ey,
                )
                .unwrap();
            let mut worst = 0.0f64;
            for i in 0..n {
                assert_eq!(mx[i].is_nan(), ex[i].is_nan(), "pixel {i}");
                if ex[i].is_finite() {
                    let d = f64::from(mx[i] - ex[i]).hypot(f64::from(my[i] - ey[i]));
                    worst = worst.max(d);
                }
            }
            assert!(worst < 1e-3, "k1 {k1}: {worst} px");
        }
    }
}
