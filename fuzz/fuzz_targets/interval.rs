//! The interval search never panics, and a returned interval keeps the point within budget
//! at both ends.
#![no_main]

use brown_conrady::glam::DVec2;
use brown_conrady::ranges::{BisectionCriteria, Coefficient, ShiftBudget};
use brown_conrady::{Camera, Distortion, Intrinsics};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if data.len() < 1 + 8 * 12 {
        return;
    }
    let which = Coefficient::ALL[usize::from(data[0]) % 5];
    let v: Vec<f64> = data[1..]
        .chunks_exact(8)
        .take(12)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
        .collect();
    let Ok(camera) = Camera::new(
        Intrinsics {
            fx: v[0],
            fy: v[1],
            cx: v[2],
            cy: v[3],
        },
        Distortion {
            k1: v[4],
            k2: v[5],
            k3: v[6],
            p1: v[7],
            p2: v[8],
        },
    ) else {
        return;
    };
    let budget = ShiftBudget {
        max_shift_px: v[9],
        point_of_interest: DVec2::new(v[10], v[11]),
    };
    if let Ok(range) = camera.coefficient_interval(which, &budget, &BisectionCriteria::default()) {
        for end in [range.lo, range.hi] {
            // An end so large that its camera cannot be evaluated is refused by Camera::new.
            let d = which.set(*camera.distortion(), end);
            if let (true, Ok(moved)) = (end.is_finite(), camera.with_distortion(d)) {
                let shifted = moved.displacement_px(budget.point_of_interest);
                assert!(
                    shifted <= budget.max_shift_px,
                    "end {end} moves {shifted} > {}",
                    budget.max_shift_px
                );
            }
        }
    }
});
