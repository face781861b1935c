//! The paper's figures for a model on a generated dataset: the normalized-parameter MSE per
//! robustness transform (Table 1) and the line profiles of the mean error map (Table 2).
//!
//! ```text
//! cargo run --release --features onnx --example evaluate -- --data DIR [--data DIR]...
//!     [--split test|all] [--model MODEL.onnx] [--lens-head HEAD.onnx] [--limit N]
//!     [--refine [--paper-lenses]] [--json]
//! ```
//!
//! `DIR` holds `labels.jsonl` and images as written by the `generate` example. Images of
//! the chosen split (default `test`; `all` for every image) are estimated as they are and
//! after each transform (seeded by the image index). Yardsticks beside the model: for the
//! MSE the constant guess of the training mean, for the line errors and the corner
//! displacement's error (pixels, `corner_error_px` in `--json`) a pinhole guess (the mean
//! H-FOV and principal point, no distortion). The shipped model runs with its lens head, a
//! model from `--model` without one; `--lens-head` puts another head on either. With
//! `--refine`, the untransformed images are also refined with their straight lines, and
//! the refined cameras get a Table 2 of their own, beside how each refinement ended and
//! how many images it made better (by their mean error map).
//! The refinement assumes real lenses (`RefineOptions::real_lens_prior`); `--paper-lenses`
//! tells it that the cameras were drawn from the paper's ranges, as `generate` draws them,
//! with tangential terms no real lens has.

use std::collections::BTreeMap;
use std::process::ExitCode;

use brown_conrady::estimator::Estimator;
use brown_conrady::io::CameraRecord;
use brown_conrady::metrics::{error_map, MeanMap};
use brown_conrady::parameters::{CameraParameters, Parameter, PARAMETER_NAMES};
use brown_conrady::refine::RefineOptions;
use brown_conrady::remap::ImageMut;
use brown_conrady::sampler::SplitMix64;
use brown_conrady::synth::{corner_displacement, Degradation, DegradationKind};
use brown_conrady::{Camera, ImageSize};
use serde_json::{json, Value};

struct Options {
    data: Vec<String>,
    split: String,
    model: Option<String>,
    /// A lens head put on the model (replacing the shipped model's own).
    lens_head: Option<String>,
    limit: usize,
    refine: bool,
    paper_lenses: bool,
    json: bool,
}

fn parse() -> Result<Options, String> {
    let mut o = Options {
        data: Vec::new(),
        split: "test".into(),
        model: None,
        lens_head: None,
        limit: usize::MAX,
        refine: false,
        paper_lenses: false,
        json: false,
    };
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--data" => o.data.push(args.next().ok_or("--data needs a directory")?),
            "--split" => o.split = args.next().ok_or("--split needs a name")?,
            "--model" => o.model = Some(args.next().ok_or("--model needs a file")?),
            "--lens-head" => o.lens_head = Some(args.next().ok_or("--lens-head needs a file")?),
            "--limit" => {
                o.limit = args
                    .next()
                    .and_then(|v| v.parse().ok())
                    .ok_or("--limit needs a number")?
            }
            "--json" => o.json = true,
            "--refine" => o.refine = true,
            "--paper-lenses" => o.paper_lenses = true,
            other => return Err(format!("unknown argument {other}")),
        }
    }
    if o.data.is_empty() {
        return Err("usage: evaluate --data DIR [--data DIR]... [--split test|all] [--model M] [--lens-head H] [--limit N] [--refine [--paper-lenses]] [--json]".into());
    }
    Ok(o)
}

/// The camera of a label line (the library's `CameraRecord`).
fn label_camera(line: &str) -> Result<(Camera<f64>, ImageSize), String> {
    let record = CameraRecord::from_json(line).map_err(|e| format!("label: {e}"))?;
    Ok((record.camera, record.size))
}

/// Mixed into each image index to seed its transforms.
const TRANSFORM_SEED: u64 = 0x7AB1_E001;

const TRANSFORMS: [(&str, Option<DegradationKind>); 5] = [
    ("none", None),
    ("gaussian_blur", Some(DegradationKind::GaussianBlur)),
    ("motion_blur", Some(DegradationKind::MotionBlur)),
    ("gamma", Some(DegradationKind::Gamma)),
    ("dropout", Some(DegradationKind::Dropout)),
];

/// What `--refine` tallies.
#[derive(Default)]
struct RefineTally {
    maps: BTreeMap<(u32, u32), MeanMap>,
    outcomes: BTreeMap<&'static str, usize>,
    better: usize,
    worse: usize,
    seconds: f64,
}

fn run(o: &Options) -> Result<(), String> {
    let mut estimator = match &o.model {
        Some(p) => Estimator::from_path(p),
        None => Estimator::shipped(),
    }
    .map_err(|e| e.to_string())?;
    if let Some(head) = &o.lens_head {
        let bytes = std::fs::read(head).map_err(|e| format!("{head}: {e}"))?;
        estimator = estimator
            .with_lens_head(&bytes)
            .map_err(|e| format!("{head}: {e}"))?;
    }
    let norm = estimator.info().normalization;
    let mean_guess = CameraParameters(norm.mean);
    let mut mse = [0.0f64; TRANSFORMS.len()];
    let mut baseline = 0.0;
    let mut scaled = 0usize;
    let mut count = 0usize;
    let mut maps: BTreeMap<(u32, u32), MeanMap> = BTreeMap::new();
    let mut pinhole_maps: BTreeMap<(u32, u32), MeanMap> = BTreeMap::new();
    let mut tally = RefineTally::default();
    // Per parameter: |error| / sigma of each untransformed estimate, for models with sigma.
    let mut z: Vec<[f64; 8]> = Vec::new();
    let mut sigmas: Vec<[f64; 8]> = Vec::new();
    let mut abs_errors: Vec<[f64; 8]> = Vec::new();
    // Per untransformed image: how far the estimate's corner displacement is from the
    // truth's, pixels (and the truth's own, which the pinhole guess misses by).
    let mut corner_errors: Vec<f64> = Vec::new();
    let mut true_corners: Vec<f64> = Vec::new();
    // The mean camera without distortion.
    let mut pinhole_guess = CameraParameters(norm.mean);
    for p in [
        Parameter::K1,
        Parameter::K2,
        Parameter::K3,
        Parameter::P1,
        Parameter::P2,
    ] {
        pinhole_guess[p] = 0.0;
    }
    let start = std::time::Instant::now();
    for dir in &o.data {
        let labels = std::fs::read_to_string(format!("{dir}/labels.jsonl"))
            .map_err(|e| format!("{dir}/labels.jsonl: {e}"))?;
        for line in labels.lines() {
            if count >= o.limit {
                break;
            }
            let v: Value = serde_json::from_str(line).map_err(|e| e.to_string())?;
            if o.split != "all" && v["split"].as_str() != Some(o.split.as_str()) {
                continue;
            }
            let (truth, size) = label_camera(line)?;
            let file = format!("{dir}/{}", v["file"].as_str().ok_or("label has no `file`")?);
            let image = brown_conrady::image::open(&file)
                .map_err(|e| format!("{file}: {e}"))?
                .to_rgb8();
            let truth_p = CameraParameters::from_camera(&truth, size);
            let index = v["index"].as_u64().unwrap_or(count as u64);
            for (slot, (_, kind)) in mse.iter_mut().zip(TRANSFORMS) {
                let mut pixels = image.clone();
                if let Some(kind) = kind {
                    let mut rng = SplitMix64::new(index ^ TRANSFORM_SEED);
                    let t = Degradation::random(kind, &mut rng);
                    let (w, h) = pixels.dimensions();
                    let mut view = ImageMut {
                        data: &mut pixels,
                        width: w,
                        height: h,
                        stride: w as usize * 3,
                        channels: 3,
                    };
                    t.apply(&mut view, &mut rng).map_err(|e| e.to_string())?;
                }
                let (raw, stride) = (pixels.as_raw(), size.width() as usize * 3);
                let estimate = if o.refine && kind.is_none() {
                    let clock = std::time::Instant::now();
                    let r = estimator
                        .estimate_refined_u8(
                            raw,
                            size.width(),
                            size.height(),
                            stride,
                            3,
                            &RefineOptions {
                                real_lens_prior: !o.paper_lenses,
                                ..RefineOptions::default()
                            },
                        )
                        .map_err(|e| format!("{file}: {e}"))?;
                    tally.seconds += clock.elapsed().as_secs_f64();
                    *tally
                        .outcomes
                        .entry(r.refinement.outcome.name())
                        .or_default() += 1;
                    let network = add_error_map(&mut maps, &truth, &r.network.camera, size)?;
                    let refined = add_error_map(&mut tally.maps, &truth, r.camera(), size)?;
                    tally.better += usize::from(refined < network);
                    tally.worse += usize::from(refined > network);
                    r.network
                } else {
                    estimator
                        .estimate_u8(raw, size.width(), size.height(), stride, 3)
                        .map_err(|e| format!("{file}: {e}"))?
                };
                *slot += norm
                    .mse(&truth_p, &estimate.parameters)
                    .map_err(|e| e.to_string())?;
                if kind.is_none() {
                    if let Some(sigma) = estimate.sigma {
                        let error: [f64; 8] = core::array::from_fn(|i| {
                            (estimate.parameters.0[i] - truth_p.0[i]).abs()
                        });
                        z.push(core::array::from_fn(|i| error[i] / sigma[i]));
                        sigmas.push(sigma);
                        abs_errors.push(error);
                    }
                    let corner = |c: &Camera<f64>| corner_displacement(c, size);
                    if let (Some(t), Some(e)) = (corner(&truth), corner(&estimate.camera)) {
                        corner_errors.push((e - t).abs());
                        true_corners.push(t);
                    }
                    scaled += usize::from(estimate.distortion_scale < 1.0);
                    if !o.refine {
                        add_error_map(&mut maps, &truth, &estimate.camera, size)?;
                    }
                    let guess = pinhole_guess.to_camera(size).map_err(|e| e.to_string())?;
                    add_error_map(&mut pinhole_maps, &truth, &guess, size)?;
                }
            }
            baseline += norm.mse(&truth_p, &mean_guess).map_err(|e| e.to_string())?;
            count += 1;
        }
    }
    if count == 0 {
        return Err(format!("no `{}` images found", o.split));
    }
    let n = count as f64;
    let table1: serde_json::Map<String, Value> = TRANSFORMS
        .iter()
        .zip(mse)
        .map(|((name, _), m)| ((*name).to_owned(), json!(m / n)))
        .collect();
    let table2 = line_table(&maps)?;
    let pinhole_table2 = line_table(&pinhole_maps)?;
    let mut report = json!({
        "split": o.split, "images": count, "seconds": start.elapsed().as_secs_f64(),
        "normalized_mse": table1, "mean_guess_mse": baseline / n, "line_errors": table2,
        "scaled_into_domain_fraction": scaled as f64 / n,
        "pinhole_guess_line_errors": pinhole_table2,
    });
    if !z.is_empty() {
        report["sigma_calibration"] = sigma_calibration(&z, &sigmas, &abs_errors);
    }
    if !corner_errors.is_empty() {
        report["corner_error_px"] = median_and_mean(&corner_errors);
        report["pinhole_guess_corner_error_px"] = median_and_mean(&true_corners);
    }
    let refined_table2 = line_table(&tally.maps)?;
    if o.refine {
        report["refined_line_errors"] = json!(refined_table2);
        report["refine_outcomes"] = json!(tally.outcomes);
        report["refine_better_images"] = json!(tally.better);
        report["refine_worse_images"] = json!(tally.worse);
        report["estimate_refined_mean_seconds"] = json!(tally.seconds / n);
    }
    if o.json {
        println!("{report}");
    } else {
        println!(
            "{count} `{}` images ({:.1} s)",
            o.split,
            start.elapsed().as_secs_f64()
        );
        println!(
            "normalized-parameter MSE (Table 1); constant training-mean guess: {:.4}",
            baseline / n
        );
        for ((name, _), m) in TRANSFORMS.iter().zip(mse) {
            println!("  {name:<14} {:.4}", m / n);
        }
        println!(
            "estimates scaled into the valid domain: {:.1} %",
            100.0 * scaled as f64 / n
        );
        if let (Some(c), Some(p)) = (
            report.get("corner_error_px"),
            report.get("pinhole_guess_corner_error_px"),
        ) {
            println!(
                "corner displacement error, pixels: median {:.2}, mean {:.2} (pinhole guess: median {:.2}, mean {:.2})",
                c["median"].as_f64().unwrap_or(f64::NAN),
                c["mean"].as_f64().unwrap_or(f64::NAN),
                p["median"].as_f64().unwrap_or(f64::NAN),
                p["mean"].as_f64().unwrap_or(f64::NAN),
            );
        }
        println!("line errors of the mean error map, fraction of the width (Table 2):");
        let mut tables = vec![("model", &table2), ("pinhole guess", &pinhole_table2)];
        if o.refine {
            tables.insert(1, ("refined", &refined_table2));
        }
        for (who, table) in tables {
            for t in table {
                println!(
                    "  {who:<13} {}x{} ({} images): top {} middle {} bottom {}",
                    t["width"], t["height"], t["images"], t["top"], t["middle"], t["bottom"]
                );
            }
        }
    }
    if let (false, Some(c)) = (o.json, report.get("sigma_calibration")) {
        println!(
            "predicted sigma against actual error (Gaussian: 68 % within 1 sigma, 95 % within 2):"
        );
        for name in PARAMETER_NAMES {
            let p = &c[name];
            println!(
                "  {name:<15} within 1 sigma {:.1} %, within 2 sigma {:.1} %; median sigma {:.3e}, median |error| {:.3e}",
                100.0 * p["within_1_sigma"].as_f64().unwrap_or(f64::NAN),
                100.0 * p["within_2_sigma"].as_f64().unwrap_or(f64::NAN),
                p["median_sigma"].as_f64().unwrap_or(f64::NAN),
                p["median_abs_error"].as_f64().unwrap_or(f64::NAN),
            );
        }
    }
    if o.refine && !o.json {
        println!(
            "refinement: {:?}; better on {} images, worse on {} (mean error map); {:.1} ms per estimate with refinement",
            tally.outcomes,
            tally.better,
            tally.worse,
            1e3 * tally.seconds / n
        );
    }
    Ok(())
}

/// `{"median", "mean"}` of some values.
fn median_and_mean(values: &[f64]) -> Value {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    json!({"median": sorted[sorted.len() / 2],
           "mean": sorted.iter().sum::<f64>() / sorted.len() as f64})
}

/// Per parameter: the shares of estimates within one and two predicted sigmas of the
/// truth, the median sigma and the median absolute error.
fn sigma_calibration(z: &[[f64; 8]], sigmas: &[[f64; 8]], errors: &[[f64; 8]]) -> Value {
    let median = |rows: &[[f64; 8]], i: usize| {
        let mut v: Vec<f64> = rows.iter().map(|r| r[i]).collect();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let share = |i: usize, k: f64| z.iter().filter(|r| r[i] <= k).count() as f64 / z.len() as f64;
    PARAMETER_NAMES
        .iter()
        .enumerate()
        .map(|(i, name)| {
            (
                (*name).to_owned(),
                json!({"within_1_sigma": share(i, 1.0), "within_2_sigma": share(i, 2.0),
                       "median_sigma": median(sigmas, i), "median_abs_error": median(errors, i)}),
            )
        })
        .collect::<serde_json::Map<String, Value>>()
        .into()
}

/// Adds the error map of `estimate` against `truth` to the mean map of its size; returns
/// the map's mean.
fn add_error_map(
    maps: &mut BTreeMap<(u32, u32), MeanMap>,
    truth: &Camera<f64>,
    estimate: &Camera<f64>,
    size: ImageSize,
) -> Result<f64, String> {
    let mut errors = vec![0.0; size.pixel_count()];
    let summary = error_map(truth, estimate, size, &mut errors).map_err(|e| e.to_string())?;
    let entry = match maps.entry((size.width(), size.height())) {
        std::collections::btree_map::Entry::Occupied(e) => e.into_mut(),
        std::collections::btree_map::Entry::Vacant(e) => e.insert(MeanMap::new(size)),
    };
    entry.add(&errors).map_err(|e| e.to_string())?;
    Ok(summary.mean)
}

/// Table 2: the line profiles of each size's mean map, `[min, max]` per row.
fn line_table(maps: &BTreeMap<(u32, u32), MeanMap>) -> Result<Vec<Value>, String> {
    let mut table = Vec::new();
    for ((w, h), m) in maps {
        let p = m.line_profiles().map_err(|e| e.to_string())?;
        table.push(json!({
            "width": w, "height": h, "images": m.count(),
            "top": [p.top.min, p.top.max], "middle": [p.middle.min, p.middle.max],
            "bottom": [p.bottom.min, p.bottom.max],
        }));
    }
    Ok(table)
}

fn main() -> ExitCode {
    match parse().and_then(|o| run(&o)) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("evaluate: {e}");
            ExitCode::FAILURE
        }
    }
}
