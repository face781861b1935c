//! The training inputs of the shipped model's lens head: for each image of a generated
//! dataset, the shipped network's prediction and what the image's lines say about the lens
//! (`Estimator::read_lens_image`, as the estimator reads them).
//!
//! ```text
//! cargo run --release --features onnx --example lens_features -- --data DIR [--jobs J]
//! ```
//!
//! `DIR` holds `labels.jsonl` and images as written by the `generate` example; this writes
//! `DIR/lens.jsonl`, one line per label line, in its order: `file`, `base` (the network's
//! eight parameters, de-normalized, as `Estimate::parameters`), `base_sigma` (their standard
//! deviations), `features` (`LensReading::features`), and the reading's `lines`,
//! `straight_lines`, `corner_fraction` and `gain`. `training/train_head.py` reads it.

use std::io::Write;
use std::process::ExitCode;

use brown_conrady::estimator::{Estimator, SHIPPED_MODEL};
use serde_json::{json, Value};

fn run() -> Result<(), String> {
    let mut data = None;
    let mut jobs = 2usize;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--data" => data = Some(args.next().ok_or("--data needs a directory")?),
            "--jobs" => {
                jobs = args
                    .next()
                    .and_then(|v| v.parse().ok())
                    .filter(|&j| j > 0)
                    .ok_or("--jobs needs a positive number")?;
            }
            other => return Err(format!("unknown argument {other}")),
        }
    }
    let data = data.ok_or("usage: lens_features --data DIR [--jobs J]")?;
    let labels = std::fs::read_to_string(format!("{data}/labels.jsonl"))
        .map_err(|e| format!("{data}/labels.jsonl: {e}"))?;
    let files: Vec<String> = labels
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let v: Value = serde_json::from_str(l).map_err(|e| e.to_string())?;
            v["file"]
                .as_str()
                .map(str::to_owned)
                .ok_or_else(|| "a label without file".to_string())
        })
        .collect::<Result<_, _>>()?;
    // The network alone: the lens head is what these lines train.
    let base = Estimator::from_bytes(SHIPPED_MODEL).map_err(|e| e.to_string())?;
    let mut lines = vec![String::new(); files.len()];
    std::thread::scope(|scope| -> Result<(), String> {
        let chunk = files.len().div_ceil(jobs).max(1);
        let handles: Vec<_> = files
            .chunks(chunk)
            .zip(lines.chunks_mut(chunk))
            .map(|(names, out)| {
                let base = &base;
                let data = &data;
                scope.spawn(move || -> Result<(), String> {
                    for (name, line) in names.iter().zip(out) {
                        let image = brown_conrady::open_image(format!("{data}/{name}"))
                            .map_err(|e| format!("{name}: {e}"))?;
                        let estimate = base.estimate_image(&image).map_err(|e| e.to_string())?;
                        let reading =
                            Estimator::read_lens_image(&image).map_err(|e| e.to_string())?;
                        *line = json!({
                            "file": name,
                            "base": estimate.parameters.0,
                            "base_sigma": estimate.sigma,
                            "features": reading.features(),
                            "lines": reading.lines,
                            "straight_lines": reading.straight_lines,
                            "corner_fraction": reading.corner_fraction,
                            "gain": reading.gain,
                        })
                        .to_string();
                    }
                    Ok(())
                })
            })
            .collect();
        for handle in handles {
            handle.join().map_err(|_| "a worker panicked")??;
        }
        Ok(())
    })?;
    let mut out = std::fs::File::create(format!("{data}/lens.jsonl")).map_err(|e| e.to_string())?;
    for line in lines {
        writeln!(out, "{line}").map_err(|e| e.to_string())?;
    }
    Ok(())
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("lens_features: {e}");
            ExitCode::FAILURE
        }
    }
}
