//! The library in one screen: a camera from its field of view, a distortion sampled like
//! the paper's training data, its valid domain and adaptive ranges, and points sent through
//! the model and back.
//!
//! ```text
//! cargo run --release --example quickstart [-- --hfov 90 --width 1920 --height 1080 --budget 40 --seed 42]
//! ```

use std::process::ExitCode;

use brown_conrady::glam::DVec2;
use brown_conrady::ranges::{BisectionCriteria, Coefficient, ShiftBudget};
use brown_conrady::sampler::SplitMix64;
use brown_conrady::{Camera, Criteria, ImageSize};

struct Options {
    hfov_deg: f64,
    width: u32,
    height: u32,
    budget_px: f64,
    seed: u64,
}

fn parse() -> Result<Options, String> {
    let mut o = Options {
        hfov_deg: 90.0,
        width: 1920,
        height: 1080,
        budget_px: 40.0,
        seed: 42,
    };
    let mut args = std::env::args().skip(1);
    while let Some(flag) = args.next() {
        let value = args.next().ok_or_else(|| format!("{flag} needs a value"))?;
        let bad = |e: &dyn std::fmt::Display| format!("{flag} {value}: {e}");
        match flag.as_str() {
            "--hfov" => o.hfov_deg = value.parse().map_err(|e| bad(&e))?,
            "--width" => o.width = value.parse().map_err(|e| bad(&e))?,
            "--height" => o.height = value.parse().map_err(|e| bad(&e))?,
            "--budget" => o.budget_px = value.parse().map_err(|e| bad(&e))?,
            "--seed" => o.seed = value.parse().map_err(|e| bad(&e))?,
            _ => {
                return Err(format!(
                    "unknown flag {flag}; flags: --hfov --width --height --budget --seed"
                ))
            }
        }
    }
    Ok(o)
}

fn run(o: &Options) -> Result<(), brown_conrady::Error> {
    let size = ImageSize::new(o.width, o.height)?;
    let (cx, cy) = (f64::from(o.width - 1) / 2.0, f64::from(o.height - 1) / 2.0);
    let pinhole = Camera::<f64>::from_hfov(o.hfov_deg, size, cx, cy)?;
    let k = pinhole.intrinsics();
    println!(
        "pinhole camera: {}×{}, H-FOV {}°, fx = fy = {:.3}, principal point ({cx}, {cy})",
        o.width, o.height, o.hfov_deg, k.fx
    );

    let budget = ShiftBudget::at_top_left(o.budget_px);
    println!(
        "\nadaptive ranges for a {} px budget at pixel (0, 0), each coefficient alone:",
        o.budget_px
    );
    for c in Coefficient::ALL {
        let r = pinhole.coefficient_interval(c, &budget, &BisectionCriteria::default())?;
        println!("  {c:?}: [{:+.6e}, {:+.6e}]", r.lo, r.hi);
    }

    let camera = pinhole.sample_distortion(size, &budget, &mut SplitMix64::new(o.seed))?;
    let d = camera.distortion();
    println!("\nsampled distortion (seed {}):", o.seed);
    println!(
        "  k1 = {:+.6}, k2 = {:+.6}, k3 = {:+.6}, p1 = {:+.6}, p2 = {:+.6}",
        d.k1, d.k2, d.k3, d.p1, d.p2
    );
    println!(
        "  pixel (0, 0) moves {:.3} px",
        camera.displacement_px(DVec2::ZERO)
    );
    println!(
        "  fold radius r_max = {:.4} (normalized); whole image invertible: {}",
        d.fold_radius(),
        camera.image_in_domain(size)
    );
    println!(
        "  focal scale without black pixels: {:.4}",
        camera.focal_scale_without_black_pixels(size)?
    );

    println!("\nideal pixel → distorted → undistorted (damped Newton, 1e-12 px):");
    let (w, h) = (f64::from(o.width - 1), f64::from(o.height - 1));
    for ideal in [
        DVec2::ZERO,
        DVec2::new(cx, cy),
        DVec2::new(w, 0.0),
        DVec2::new(w / 4.0, h * 0.8),
        DVec2::new(w, h),
    ] {
        let distorted = camera.distort_pixel(ideal);
        let back = camera.undistort_pixel(distorted, &Criteria::default())?;
        println!(
            "  ({:7.1}, {:7.1}) → ({:9.3}, {:9.3}) → ({:7.1}, {:7.1})  {} steps, residual {:.1e} px",
            ideal.x, ideal.y, distorted.x, distorted.y, back.point.x, back.point.y, back.iterations, back.residual_px
        );
    }
    Ok(())
}

fn main() -> ExitCode {
    match parse() {
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
        Ok(o) => match run(&o) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::FAILURE
            }
        },
    }
}
