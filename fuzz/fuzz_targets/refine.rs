//! Refinement never panics, in Rust or through the C ABI, on any image bytes, size, layout,
//! first camera or options: it answers or returns an error.
#![no_main]

use brown_conrady::refine::{refine_u8, RefineOptions};
use brown_conrady::{Camera, Distortion, Intrinsics};
use brown_conrady_ffi::*;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if data.len() < 4 + 8 * 12 {
        return;
    }
    let v: Vec<f64> = data[4..4 + 8 * 12]
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
        .collect();
    let pixels = &data[4 + 8 * 12..];
    let (w, h) = (u32::from(data[0] % 64), u32::from(data[1] % 64));
    let channels = u32::from(data[2] % 5);
    let stride = w as usize * channels as usize + usize::from(data[3] % 4);
    let options = RefineOptions {
        edge_sigma: v[9],
        edge_threshold: v[10],
        min_line_length: v[11].abs().fract().max(1e-3),
        ..RefineOptions::default()
    };
    let intrinsics = Intrinsics {
        fx: v[0],
        fy: v[1],
        cx: v[2],
        cy: v[3],
    };
    let distortion = Distortion {
        k1: v[4],
        k2: v[5],
        k3: v[6],
        p1: v[7],
        p2: v[8],
    };
    if let Ok(camera) = Camera::new(intrinsics, distortion) {
        let _ = refine_u8(&camera, pixels, w, h, stride, channels, &options);
    }
    let cam = bc_camera {
        fx: v[0],
        fy: v[1],
        cx: v[2],
        cy: v[3],
        k1: v[4],
        k2: v[5],
        k3: v[6],
        p1: v[7],
        p2: v[8],
    };
    let c_options = bc_refine_options {
        edge_sigma: v[9],
        edge_threshold: v[10],
        min_lines: u32::from(data[3]),
        min_line_length: v[11],
        prior_sigma: 0.03,
        min_confidence: 0.3,
        max_iterations: 10,
    };
    let mut out = cam;
    let mut report = std::mem::MaybeUninit::<bc_refine_report>::uninit();
    // The C call is told the true length of `pixels` only through the layout: keep it
    // within the buffer so that the contract holds.
    let needed = if w == 0 || h == 0 {
        0
    } else {
        (h as usize - 1) * stride + w as usize * channels as usize
    };
    if needed <= pixels.len() {
        // SAFETY: every pointer refers to a live local; `pixels` holds the layout's bytes.
        let status = unsafe {
            bc_refine_u8(
                &cam,
                pixels.as_ptr(),
                w,
                h,
                stride,
                channels,
                &c_options,
                &mut out,
                report.as_mut_ptr(),
            )
        };
        assert_ne!(status, bc_status::BC_PANIC);
    }
});
