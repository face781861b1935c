//! The paper's error map of an estimated camera against the true one.
//!
//! ```text
//! cargo run --release --example error_map -- --truth T.json --estimate E.json [--json] [--png OUT.png]
//! ```
//!
//! Camera files: `{"width", "height", "fx", "fy", "cx", "cy", "k1", "k2", "k3", "p1", "p2"}`
//! (the library's `CameraRecord`, which `calibrate` and `generate` write; missing
//! coefficients are zero). Prints the summary readably, or with `--json` one JSON
//! object with `top`, `middle` and `bottom` (each `[min, max]`), `invalid_fraction`, `mean`
//! and `max`. `--png` writes a heat map of the error map above a plot of the three line
//! profiles.

use std::process::ExitCode;

use brown_conrady::image::{Rgb, RgbImage};
use brown_conrady::io::CameraRecord;
use brown_conrady::metrics::{error_map, line_profiles};
use brown_conrady::{Camera, ImageSize};
use serde_json::json;

struct Options {
    truth: String,
    estimate: String,
    json: bool,
    png: Option<String>,
}

fn parse() -> Result<Options, String> {
    let (mut truth, mut estimate, mut json, mut png) = (None, None, false, None);
    let mut args = std::env::args().skip(1);
    while let Some(flag) = args.next() {
        match flag.as_str() {
            "--truth" => truth = args.next(),
            "--estimate" => estimate = args.next(),
            "--png" => png = Some(args.next().ok_or("--png needs a file")?),
            "--json" => json = true,
            other => return Err(format!("unknown argument {other}")),
        }
    }
    let usage = "usage: error_map --truth T.json --estimate E.json [--json] [--png OUT.png]";
    Ok(Options {
        truth: truth.ok_or(usage)?,
        estimate: estimate.ok_or(usage)?,
        json,
        png,
    })
}

/// A camera file (the library's `CameraRecord`): its camera and image size.
fn read_camera(path: &str) -> Result<(Camera<f64>, ImageSize), String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{path}: {e}"))?;
    let record = CameraRecord::from_json(&text).map_err(|e| format!("{path}: {e}"))?;
    Ok((record.camera, record.size))
}

/// A blue → red colour ramp for `t` in [0, 1].
fn ramp(t: f64) -> Rgb<u8> {
    let t = t.clamp(0.0, 1.0);
    let channel = |c: f64| (255.0 * c.clamp(0.0, 1.0)) as u8;
    Rgb([
        channel(1.5 * t - 0.25),
        channel(1.0 - (2.0 * t - 1.0).abs()),
        channel(1.25 - 1.5 * t),
    ])
}

/// The heat map above a plot of the top, middle and bottom rows.
fn picture(errors: &[f64], size: ImageSize) -> RgbImage {
    const PLOT: u32 = 200;
    let (w, h) = (size.width(), size.height());
    let max = errors.iter().copied().fold(f64::MIN_POSITIVE, f64::max);
    let mut img = RgbImage::from_pixel(w, h + PLOT, Rgb([255, 255, 255]));
    for (i, &e) in errors.iter().enumerate() {
        img.put_pixel(i as u32 % w, i as u32 / w, ramp(e / max));
    }
    let colours = [Rgb([200, 0, 0]), Rgb([0, 140, 0]), Rgb([0, 0, 220])];
    for (row, colour) in [0, h / 2, h - 1].into_iter().zip(colours) {
        for u in 0..w {
            let e = errors[(row * w + u) as usize];
            let y = h + PLOT - 1 - ((e / max) * f64::from(PLOT - 1)).round() as u32;
            img.put_pixel(u, y, colour);
        }
    }
    img
}

fn run(o: &Options) -> Result<(), String> {
    let (truth, size) = read_camera(&o.truth)?;
    let (estimate, estimate_size) = read_camera(&o.estimate)?;
    if size != estimate_size {
        return Err(format!(
            "the two cameras have different image sizes: {size:?} and {estimate_size:?}"
        ));
    }
    let mut errors = vec![0.0; size.pixel_count()];
    let summary = error_map(&truth, &estimate, size, &mut errors).map_err(|e| e.to_string())?;
    let p = line_profiles(&errors, size).map_err(|e| e.to_string())?;
    if o.json {
        let out = json!({
            "width": size.width(), "height": size.height(),
            "top": [p.top.min, p.top.max], "middle": [p.middle.min, p.middle.max], "bottom": [p.bottom.min, p.bottom.max],
            "invalid_fraction": summary.invalid_fraction, "mean": summary.mean, "max": summary.max,
        });
        println!("{out}");
    } else {
        println!(
            "error map {}×{} (distance / width):",
            size.width(),
            size.height()
        );
        println!(
            "  mean {:.3e}, max {:.3e}, invalid pixels {:.2} %",
            summary.mean,
            summary.max,
            100.0 * summary.invalid_fraction
        );
        for (name, r) in [("top", p.top), ("middle", p.middle), ("bottom", p.bottom)] {
            println!("  {name:>6} row: min {:.3e}, max {:.3e}", r.min, r.max);
        }
    }
    if let Some(path) = &o.png {
        picture(&errors, size)
            .save(path)
            .map_err(|e| format!("{path}: {e}"))?;
    }
    Ok(())
}

fn main() -> ExitCode {
    match parse().and_then(|o| run(&o)) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
