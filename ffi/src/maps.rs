//! Undistortion maps and remap.

use brown_conrady::{
    remap_parallel, Border, Camera, Error, ImageMut, ImageRef, ImageSize, Interpolation,
    OutputCamera,
};

use crate::guard::{
    boundary, checked_bytes, ensure_disjoint, image_extent, input, slice, slice_mut, Failure,
};
use crate::{bc_camera, bc_status};

/// The camera and the output view of a map call: `new_cam` NULL means `cam`'s intrinsics.
pub(crate) fn map_cameras(
    cam: *const bc_camera,
    new_cam: *const bc_camera,
) -> Result<(Camera<f64>, OutputCamera<f64>), Failure> {
    let camera = input!(cam).to_camera()?;
    let output = if new_cam.is_null() {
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
    Ok((camera, output))
}

/// The image size of a map and the entries it needs, checked against `len`.
fn map_size(width: u32, height: u32, len: usize) -> Result<ImageSize, Failure> {
    let size = ImageSize::new(width, height)?;
    let needed = size.pixel_count();
    if len < needed {
        return Err(Error::BufferTooSmall {
            needed,
            actual: len,
        }
        .into());
    }
    Ok(size)
}

/// For each pixel of the undistorted `width × height` output, where to sample the distorted
/// image of `cam`: OpenCV's `initUndistortRectifyMap(K, D, R=None, newK, size, CV_32FC1)`.
/// `new_cam` NULL means the same intrinsics as `cam` (as `cv::undistort`); only its fx, fy,
/// cx, cy are used. `len` is the element count of each map and must be at least
/// `width · height` (else `BC_BUFFER_TOO_SMALL`); the maps are row-major and must not
/// overlap. Nothing is written on failure. The camera is evaluated in f32, as the map is
/// stored (within 1e-3 px of the f64 evaluation on a 1920 px image, and faster).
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
    boundary(|| {
        let (camera, output) = map_cameras(cam, new_cam)?;
        let size = map_size(width, height, len)?;
        let bytes = checked_bytes::<f32>(len, "len")?;
        ensure_disjoint(
            (map_x as usize, bytes),
            (map_y as usize, bytes),
            "`map_x` and `map_y`",
        )?;
        // SAFETY: the caller's contract; the two maps are disjoint (checked).
        let (mx, my) = unsafe {
            (
                slice_mut(map_x, len, "map_x")?,
                slice_mut(map_y, len, "map_y")?,
            )
        };
        // The map is f32: evaluated in f32 (within 1e-3 px of f64 at 1920 px, about 1.6
        // times faster).
        let (camera, output) = (camera.to_f32()?, output.to_f32());
        Ok(camera.undistort_map(&output, size, mx, my)?)
    })
}

/// [`bc_undistort_map_f32`] in OpenCV's fixed-point layout (`CV_16SC2` + `CV_16UC1`, for
/// `cv::remap`): `xy` holds `2·len` values, the integer parts `(x, y)` of each pixel;
/// `frac[i] = (fy·32 + fx)` with the fractions in 1/32 px. Identical to OpenCV but for rare
/// rounding ties. Coordinates saturate at ±32767.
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
    boundary(|| {
        let (camera, output) = map_cameras(cam, new_cam)?;
        let size = map_size(width, height, len)?;
        let xy_len = len
            .checked_mul(2)
            .ok_or_else(|| Failure::invalid("`len` is too large".to_owned()))?;
        let (xy_bytes, frac_bytes) = (
            checked_bytes::<i16>(xy_len, "xy")?,
            checked_bytes::<u16>(len, "frac")?,
        );
        ensure_disjoint(
            (xy as usize, xy_bytes),
            (frac as usize, frac_bytes),
            "`xy` and `frac`",
        )?;
        // SAFETY: the caller's contract; the two buffers are disjoint (checked).
        let (xy, frac) = unsafe { (slice_mut(xy, xy_len, "xy")?, slice_mut(frac, len, "frac")?) };
        Ok(camera.undistort_map_fixed(&output, size, xy, frac)?)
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
/// into bands of rows, one per thread, started and joined within the call; the result is
/// the same to the bit as with one thread. Reentrant: calls on other threads may run at
/// the same time.
///
/// # Safety
/// As `bc_remap_u8`.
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
    boundary(|| {
        let extent = |w, h, stride, name| image_extent(w, h, stride, channels, name);
        if !matches!(channels, 1 | 3 | 4) {
            return Err(Error::InvalidArgument {
                name: "channels",
                reason: "must be 1, 3 or 4",
            }
            .into());
        }
        let (src_len, dst_len) = (
            extent(src_w, src_h, src_stride, "src")?,
            extent(dst_w, dst_h, dst_stride, "dst")?,
        );
        let map_len = dst_w as usize * dst_h as usize;
        ensure_disjoint(
            (src as usize, src_len),
            (dst as usize, dst_len),
            "`src` and `dst`",
        )?;
        let map_bytes = checked_bytes::<f32>(map_len, "maps")?;
        ensure_disjoint(
            (map_x as usize, map_bytes),
            (dst as usize, dst_len),
            "`map_x` and `dst`",
        )?;
        ensure_disjoint(
            (map_y as usize, map_bytes),
            (dst as usize, dst_len),
            "`map_y` and `dst`",
        )?;
        // SAFETY: the caller's contract; `dst` overlaps none of the inputs (checked).
        let (src, mx, my, dst) = unsafe {
            (
                slice(src, src_len, "src")?,
                slice(map_x, map_len, "map_x")?,
                slice(map_y, map_len, "map_y")?,
                slice_mut(dst, dst_len, "dst")?,
            )
        };
        let src = ImageRef {
            data: src,
            width: src_w,
            height: src_h,
            stride: src_stride,
            channels,
        };
        let mut dst = ImageMut {
            data: dst,
            width: dst_w,
            height: dst_h,
            stride: dst_stride,
            channels,
        };
        Ok(remap_parallel(
            &src,
            mx,
            my,
            &mut dst,
            Interpolation::Bilinear,
            Border::Constant(0),
            threads as usize,
        )?)
    })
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
