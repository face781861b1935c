//! Single-image calibration with the shipped network.
//!
//! ```text
//! cargo run --release --features onnx --example calibrate -- [IMAGE] [--undistorted OUT.png] [--json] [--model MODEL.onnx] [--refine | --no-refine]
//! ```
//!
//! Predicts H-FOV, principal point and k1, k2, k3, p1, p2 of the camera that took IMAGE and
//! prints them readably, or with `--json` as one JSON object with `width`, `height`,
//! `hfov_deg`, `fx`, `fy`, `cx`, `cy`, `k1`, `k2`, `k3`, `p1`, `p2` (the camera file of the
//! `error_map` example). `--undistorted` writes the photo undistorted with the prediction.
//! Without IMAGE it renders a synthetic street through a known fixed-lens barrel camera
//! and compares: the line errors of the uncorrected image and of each estimate.
//!
//! The network's prediction is then refined with the photo's straight lines (`--refine`,
//! the default; `--no-refine` skips it). Where the lines do not suffice the network's
//! camera stands. The JSON then also holds `refined` (whether the lines moved the camera),
//! `refine_outcome` (`refined`, `too_few_lines`, `weak_evidence`, `no_improvement`,
//! `inconsistent`), `refine_confidence`, `refine_expected_error` (the error to expect at
//! the image corners, a fraction of the width), the evidence `line_curves`, `line_segments`,
//! `line_points`, `line_rms_before_px`, `line_rms_after_px`, `line_wobble_px` (how far the
//! long edges wander about straight, pixels), `determined_parameters`, and
//! `network`: the network's own camera (same keys) with its `distortion_scale`, and, for a
//! model that predicts its uncertainty, `sigma`: one standard deviation of each of
//! `hfov_deg`, `k1`, `k2`, `k3`, `p1`, `p2`, `cx`, `cy` (pixels); with the built-in model,
//! whose lens head reads k1-k3 from the photo's lines, `expected_error` (the error to
//! expect of its distortion at the image corners, a fraction of the width) and
//! `lens_reading`: the `lines` cut,
//! the `straight_lines` among them, the `corner_fraction` they agree on (a fraction of
//! the width, positive for barrel) and the `gain` of that agreement over none (0 when
//! they agree on none, above about 3 when they clearly agree).

use std::process::ExitCode;

use brown_conrady::estimator::Estimator;
use brown_conrady::image::DynamicImage;
use brown_conrady::io::{undistort_image, CameraRecord};
use brown_conrady::maps::OutputCamera;
use brown_conrady::metrics::{error_map, line_profiles};
use brown_conrady::parameters::Parameter;
use brown_conrady::refine::RefineOptions;
use brown_conrady::synth::{CameraRanges, DatasetConfig};
use brown_conrady::{Camera, Distortion, ImageSize};
use serde_json::json;

struct Options {
    image: Option<String>,
    undistorted: Option<String>,
    json: bool,
    model: Option<String>,
    refine: bool,
}

fn parse() -> Result<Options, String> {
    let mut o = Options {
        image: None,
        undistorted: None,
        json: false,
        model: None,
        refine: true,
    };
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--undistorted" => o.undistorted = Some(args.next().ok_or("--undistorted needs a file")?),
            "--model" => o.model = Some(args.next().ok_or("--model needs a file")?),
            "--json" => o.json = true,
            "--refine" => o.refine = true,
            "--no-refine" => o.refine = false,
            flag if flag.starts_with("--") => {
                return Err(format!(
                    "unknown flag {flag}\nusage: calibrate [IMAGE] [--undistorted OUT.png] [--json] [--model MODEL.onnx] [--refine | --no-refine]"
                ))
            }
            _ if o.image.is_none() => o.image = Some(a),
            _ => return Err("only one IMAGE".into()),
        }
    }
    Ok(o)
}

/// The camera file of `camera` (the library's `CameraRecord`), as a JSON value to extend.
fn camera_json(camera: &Camera<f64>, size: ImageSize) -> serde_json::Value {
    let record = CameraRecord::new(*camera, size).to_json();
    serde_json::from_str(&record).expect("a CameraRecord is JSON")
}

/// The network's standard deviations in the camera file's units (degrees, pixels).
fn sigma_json(sigma: &[f64; 8], size: ImageSize) -> serde_json::Value {
    let s = |p: Parameter| sigma[p.index()];
    json!({
        "hfov_deg": s(Parameter::Hfov).to_degrees(),
        "k1": s(Parameter::K1), "k2": s(Parameter::K2), "k3": s(Parameter::K3),
        "p1": s(Parameter::P1), "p2": s(Parameter::P2),
        "cx": s(Parameter::Cx) * f64::from(size.width()),
        "cy": s(Parameter::Cy) * f64::from(size.height()),
    })
}

fn describe(label: &str, camera: &Camera<f64>, size: ImageSize) {
    let k = camera.intrinsics();
    let d = camera.distortion();
    println!("{label}: {}x{} px", size.width(), size.height());
    println!(
        "  H-FOV {:.2} deg, fx = fy = {:.2} px",
        camera.hfov_deg(size.width()),
        k.fx
    );
    println!("  principal point ({:.2}, {:.2}) px", k.cx, k.cy);
    println!(
        "  k1 {:+.5}  k2 {:+.5}  k3 {:+.5}  p1 {:+.5}  p2 {:+.5}",
        d.k1, d.k2, d.k3, d.p1, d.p2
    );
}

fn run(o: &Options) -> Result<(), String> {
    let estimator = match &o.model {
        Some(path) => Estimator::from_path(path),
        None => Estimator::shipped(),
    }
    .map_err(|e| e.to_string())?;
    let (image, truth) = match &o.image {
        Some(path) => (
            brown_conrady::io::open_image(path).map_err(|e| format!("{path}: {e}"))?,
            None,
        ),
        None => {
            let size = ImageSize::new(960, 540).map_err(|e| e.to_string())?;
            // A fixed-lens barrel camera, as webcams and car cameras have (the paper's
            // sampler would give it tangential terms no real lens has).
            let demo = DatasetConfig {
                cameras: CameraRanges {
                    hfov_deg: [45.0, 100.0],
                    zero_distortion_share: 0.0,
                    barrel_share: 1.0,
                    ..CameraRanges::default()
                },
                ..DatasetConfig::new(size, 7)
            };
            let sample = demo.sample(3, &[]).map_err(|e| e.to_string())?;
            (DynamicImage::ImageRgb8(sample.image), Some(sample.camera))
        }
    };
    let (estimate, refinement) = if o.refine {
        let r = estimator
            .estimate_refined_image(&image, &RefineOptions::default())
            .map_err(|e| e.to_string())?;
        (r.network, Some(r.refinement))
    } else {
        let e = estimator
            .estimate_image(&image)
            .map_err(|e| e.to_string())?;
        (e, None)
    };
    let camera = refinement.as_ref().map_or(estimate.camera, |r| r.camera);
    let size = estimate.size;
    if o.json {
        let mut v = camera_json(&camera, size);
        let mut network = camera_json(&estimate.camera, size);
        network["distortion_scale"] = json!(estimate.distortion_scale);
        if let Some(sigma) = estimate.sigma {
            network["sigma"] = sigma_json(&sigma, size);
        }
        if let Some(error) = estimate.expected_error {
            network["expected_error"] = json!(error);
        }
        if let Some(lens) = &estimate.lens {
            network["lens_reading"] = json!({
                "lines": lens.lines,
                "straight_lines": lens.straight_lines,
                "corner_fraction": lens.corner_fraction,
                "gain": lens.gain,
            });
        }
        match &refinement {
            Some(r) => {
                let e = &r.evidence;
                v["refined"] = json!(r.refined());
                v["refine_outcome"] = json!(r.outcome.name());
                v["refine_confidence"] = json!(r.confidence);
                v["refine_expected_error"] = json!(r.expected_error);
                v["line_curves"] = json!(e.curves);
                v["line_segments"] = json!(e.lines);
                v["line_points"] = json!(e.points);
                v["line_rms_before_px"] = json!(e.rms_before_px);
                v["line_rms_after_px"] = json!(e.rms_after_px);
                v["line_wobble_px"] = json!(e.edge_wobble_px);
                v["determined_parameters"] = json!(r.determined_parameters);
            }
            None => v["refined"] = json!(false),
        }
        v["network"] = network;
        v["distortion_scale"] = json!(estimate.distortion_scale);
        println!("{v}");
    } else {
        if o.image.is_none() {
            println!("no IMAGE given: a synthetic street rendered through a known camera");
        }
        describe("network estimate", &estimate.camera, size);
        if let Some(sigma) = estimate.sigma {
            let v = sigma_json(&sigma, size);
            println!(
                "  one standard deviation: H-FOV {:.1}°, k1 {:.3}, k2 {:.3}, p1 {:.4}, p2 {:.4}, cx {:.1} px, cy {:.1} px",
                v["hfov_deg"].as_f64().unwrap_or(f64::NAN),
                sigma[Parameter::K1.index()],
                sigma[Parameter::K2.index()],
                sigma[Parameter::P1.index()],
                sigma[Parameter::P2.index()],
                v["cx"].as_f64().unwrap_or(f64::NAN),
                v["cy"].as_f64().unwrap_or(f64::NAN),
            );
        }
        if estimate.distortion_scale < 1.0 {
            println!(
                "  (the predicted coefficients folded inside the image; scaled by {:.3} to keep it invertible)",
                estimate.distortion_scale
            );
        }
        if let Some(r) = &refinement {
            let e = &r.evidence;
            println!(
                "straight lines: {} curves, {} straight pieces, {} points; residual {:.3} px -> {:.3} px",
                e.curves, e.lines, e.points, e.rms_before_px, e.rms_after_px
            );
            if r.refined() {
                describe("refined with the lines", &r.camera, size);
                let determined = if r.determined_parameters.is_empty() {
                    "none alone (a combination)".to_owned()
                } else {
                    r.determined_parameters.join(", ")
                };
                println!(
                    "  confidence {:.2}, expected corner error {:.4} of the width; parameters the lines determined: {determined}",
                    r.confidence, r.expected_error
                );
            } else {
                println!(
                    "  not refined ({}): the network's estimate stands",
                    r.outcome.name()
                );
            }
        }
        if let Some(truth) = &truth {
            describe("true camera", truth, size);
            let mut errors = vec![0.0; size.pixel_count()];
            let mut report = |label: &str, estimate: &Camera<f64>| {
                error_map(truth, estimate, size, &mut errors)
                    .and_then(|_| line_profiles(&errors, size))
                    .map(|p| {
                        println!(
                            "  line error of the {label} (fraction of the width): top {:.4}, middle {:.4}, bottom {:.4} (max)",
                            p.top.max, p.middle.max, p.bottom.max
                        )
                    })
                    .map_err(|e| e.to_string())
            };
            let none =
                Camera::new(*truth.intrinsics(), Distortion::NONE).map_err(|e| e.to_string())?;
            report("uncorrected image", &none)?;
            report("network estimate", &estimate.camera)?;
            if refinement.as_ref().is_some_and(|r| r.refined()) {
                report("refined estimate", &camera)?;
            }
        }
    }
    if let Some(out) = &o.undistorted {
        let view = OutputCamera::new(*camera.intrinsics());
        undistort_image(&camera, &image, &view)
            .map_err(|e| e.to_string())?
            .save(out)
            .map_err(|e| format!("{out}: {e}"))?;
        if !o.json {
            println!("wrote {out}");
        }
    }
    Ok(())
}

fn main() -> ExitCode {
    match parse().and_then(|o| run(&o)) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("calibrate: {e}");
            ExitCode::FAILURE
        }
    }
}
