//! The inverse never panics, and whatever it calls converged really is a preimage inside
//! the valid domain.
#![no_main]

use brown_conrady::glam::DVec2;
use brown_conrady::{Camera, Criteria, Distortion, Intrinsics};
use libfuzzer_sys::fuzz_target;

fn numbers<const N: usize>(data: &[u8]) -> Option<[f64; N]> {
    let mut out = [0.0; N];
    for (i, v) in out.iter_mut().enumerate() {
        *v = f64::from_le_bytes(data.get(8 * i..8 * i + 8)?.try_into().ok()?);
    }
    Some(out)
}

fuzz_target!(|data: &[u8]| {
    let Some([fx, fy, cx, cy, k1, k2, k3, p1, p2, u, v]) = numbers::<11>(data) else {
        return;
    };
    let Ok(camera) = Camera::new(
        Intrinsics { fx, fy, cx, cy },
        Distortion { k1, k2, k3, p1, p2 },
    ) else {
        return;
    };
    let target = DVec2::new(u, v);
    let criteria = Criteria::default();
    // In normalized coordinates (pixels can lose the point to rounding when cx ≫ fx·x).
    let normalized = camera.to_normalized(target);
    if let Ok(solution) = camera.undistort_normalized(normalized, &criteria) {
        if solution.converged {
            assert!(
                camera.is_valid_normalized(solution.point),
                "converged outside the domain: {solution:?}"
            );
            assert!(solution.residual_px.is_finite());
        }
    }
    let _ = camera.undistort_pixel(target, &criteria);
    let mut batch = [target; 3];
    let _ = camera.undistort_pixels_in_place(&mut batch, &criteria);
});
