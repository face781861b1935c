//! Cameras to and from OpenCV's camera matrix and distortion vector. OpenCV orders the
//! coefficients k1, k2, p1, p2, k3 (then k4, k5, k6 of its rational model), while
//! `bc_camera` orders them k1, k2, k3, p1, p2: these two calls are the safe way between.

use brown_conrady::{Camera, Distortion, Intrinsics};

use crate::guard::{boundary, ensure_disjoint, output, slice, slice_mut, Failure};
use crate::{bc_camera, bc_status};

/// A camera from OpenCV's camera matrix `K` (3×3, row-major: fx, 0, cx, 0, fy, cy, 0, 0, 1)
/// and distortion vector `D` of `n` coefficients in OpenCV's order: n = 4 (k1, k2, p1, p2),
/// 5 (k1, k2, p1, p2, k3) or 8 (the rational model's k4, k5, k6 after those, which must be
/// zero: the Brown-Conrady model has no denominator). `D` may be NULL when `n` is 0 (no
/// distortion).
///
/// Returns `BC_INVALID_ARGUMENT` for another `n`, non-zero rational terms, a skew or a last
/// row other than (0, 0, 1), or a value that is not finite or a focal length not above
/// zero; `out` is written only on success. Reentrant.
///
/// # Safety
/// `K` points to 9 readable doubles, `D` (unless NULL with `n` 0) to `n`; `out` to a
/// writable `bc_camera`.
#[no_mangle]
#[allow(non_snake_case)]
pub unsafe extern "C" fn bc_camera_from_opencv(
    K: *const f64,
    D: *const f64,
    n: usize,
    out: *mut bc_camera,
) -> bc_status {
    boundary(|| {
        // SAFETY: the caller passes 9 readable doubles at K.
        let k = unsafe { slice(K, 9, "K") }?;
        let d: &[f64] = if n == 0 && D.is_null() {
            &[]
        } else {
            // SAFETY: the caller passes n readable doubles at D.
            unsafe { slice(D, n, "D") }?
        };
        let out = output!(out);
        let camera = from_opencv(k, d)?;
        *out = bc_camera::from_camera(&camera);
        Ok(())
    })
}

/// OpenCV's camera matrix `K` (3×3, row-major) and 5-coefficient distortion vector `D`
/// (k1, k2, p1, p2, k3) of `cam`: what `cv::initUndistortRectifyMap` and
/// `cv::undistortPoints` take. Both are written only on success. Reentrant.
///
/// # Safety
/// `cam` points to a `bc_camera`; `K` to 9 writable doubles, `D` to 5, not overlapping.
#[no_mangle]
#[allow(non_snake_case)]
pub unsafe extern "C" fn bc_camera_to_opencv(
    cam: *const bc_camera,
    K: *mut f64,
    D: *mut f64,
) -> bc_status {
    boundary(|| {
        let camera = crate::guard::input!(cam).to_camera()?;
        let (matrix, coefficients) = to_opencv(&camera);
        ensure_disjoint(
            (K as usize, 9 * size_of::<f64>()),
            (D as usize, 5 * size_of::<f64>()),
            "K and D",
        )?;
        // SAFETY: the caller passes 9 writable doubles at K and 5 at D; they do not
        // overlap (checked).
        let (k, d) = unsafe { (slice_mut(K, 9, "K")?, slice_mut(D, 5, "D")?) };
        k.copy_from_slice(&matrix);
        d.copy_from_slice(&coefficients);
        Ok(())
    })
}

fn from_opencv(k: &[f64], d: &[f64]) -> Result<Camera<f64>, Failure> {
    if k[1] != 0.0 || k[3] != 0.0 || k[6] != 0.0 || k[7] != 0.0 || k[8] != 1.0 {
        return Err(Failure::invalid(
            "K must be (fx, 0, cx, 0, fy, cy, 0, 0, 1): no skew, last row (0, 0, 1)".into(),
        ));
    }
    let at = |i: usize| d.get(i).copied().unwrap_or(0.0);
    match d.len() {
        0 | 4 | 5 => {}
        8 if d[5..].iter().all(|&v| v == 0.0) => {}
        8 => {
            return Err(Failure::invalid(
                "D's rational terms k4, k5, k6 must be zero: the Brown-Conrady model has none"
                    .into(),
            ))
        }
        n => {
            return Err(Failure::invalid(format!(
                "D has {n} coefficients: 4, 5 or 8 (OpenCV's orders) are understood"
            )))
        }
    }
    Ok(Camera::new(
        Intrinsics {
            fx: k[0],
            fy: k[4],
            cx: k[2],
            cy: k[5],
        },
        Distortion {
            k1: at(0),
            k2: at(1),
            p1: at(2),
            p2: at(3),
            k3: at(4),
        },
    )?)
}

fn to_opencv(camera: &Camera<f64>) -> ([f64; 9], [f64; 5]) {
    let (k, d) = (camera.intrinsics(), camera.distortion());
    (
        [k.fx, 0.0, k.cx, 0.0, k.fy, k.cy, 0.0, 0.0, 1.0],
        [d.k1, d.k2, d.p1, d.p2, d.k3],
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    const K: [f64; 9] = [500.0, 0.0, 320.5, 0.0, 505.0, 240.25, 0.0, 0.0, 1.0];

    fn from(k: &[f64; 9], d: Option<&[f64]>) -> Result<bc_camera, bc_status> {
        let mut cam = bc_camera::default();
        let (ptr, n) = d.map_or((core::ptr::null(), 0), |d| (d.as_ptr(), d.len()));
        // SAFETY: valid pointers and lengths.
        let status = unsafe { bc_camera_from_opencv(k.as_ptr(), ptr, n, &mut cam) };
        if status == bc_status::BC_OK {
            Ok(cam)
        } else {
            Err(status)
        }
    }

    #[test]
    fn opencv_order_is_read_as_opencv_writes_it() {
        let cam = from(&K, Some(&[-0.2, 0.05, 0.001, -0.002, 0.01])).unwrap();
        assert_eq!(
            (cam.fx, cam.fy, cam.cx, cam.cy),
            (500.0, 505.0, 320.5, 240.25)
        );
        assert_eq!(
            (cam.k1, cam.k2, cam.k3, cam.p1, cam.p2),
            (-0.2, 0.05, 0.01, 0.001, -0.002)
        );
        let four = from(&K, Some(&[-0.2, 0.05, 0.001, -0.002])).unwrap();
        assert_eq!((four.k3, four.p2), (0.0, -0.002));
        let eight = from(&K, Some(&[-0.2, 0.05, 0.001, -0.002, 0.01, 0.0, 0.0, 0.0])).unwrap();
        assert_eq!(eight, cam);
        assert_eq!(from(&K, None).unwrap().k1, 0.0);
        let (mut k, mut d) = ([0.0; 9], [0.0; 5]);
        // SAFETY: valid, disjoint buffers.
        let status = unsafe { bc_camera_to_opencv(&cam, k.as_mut_ptr(), d.as_mut_ptr()) };
        assert_eq!(status, bc_status::BC_OK);
        assert_eq!((k, d), (K, [-0.2, 0.05, 0.001, -0.002, 0.01]));
    }

    #[test]
    fn what_the_model_cannot_hold_is_refused() {
        let bad = bc_status::BC_INVALID_ARGUMENT;
        let rational = [-0.2, 0.05, 0.0, 0.0, 0.0, 0.1, 0.0, 0.0];
        assert_eq!(from(&K, Some(&rational)), Err(bad));
        assert_eq!(from(&K, Some(&[0.1; 12])), Err(bad));
        assert_eq!(from(&K, Some(&[0.1; 3])), Err(bad));
        let mut skew = K;
        skew[1] = 0.5;
        assert_eq!(from(&skew, None), Err(bad));
        let mut nan = K;
        nan[0] = f64::NAN;
        assert_eq!(from(&nan, None), Err(bad));
        let mut cam = bc_camera::default();
        // SAFETY: a NULL K is checked.
        let null =
            unsafe { bc_camera_from_opencv(core::ptr::null(), core::ptr::null(), 0, &mut cam) };
        assert_eq!(null, bc_status::BC_NULL_POINTER);
        let mut both = [0.0; 14];
        let cam = from(&K, None).unwrap();
        // SAFETY: overlapping buffers are checked.
        let overlap =
            unsafe { bc_camera_to_opencv(&cam, both.as_mut_ptr(), both[4..].as_mut_ptr()) };
        assert_eq!(overlap, bad);
    }
}
