//! The camera priors side by side: the paper's sampler (each coefficient uniform in its
//! adaptive interval) against real lenses (the lensfun profiles of
//! `brown_conrady::synth::real_lenses`), as percentiles per parameter, and how closely the
//! Brown-Conrady fit reproduces the lensfun profiles.
//!
//! ```text
//! cargo run --release --example camera_prior -- [--count N] [--width W] [--height H] [--seed S]
//!     [--hfov MIN,MAX] [--real-lens-share F]
//! ```
//!
//! Prints Markdown tables (the one in `models/README.md`).

use std::process::ExitCode;

use brown_conrady::synth::real_lenses::{parse_profiles, LensProfile};
use brown_conrady::synth::{corner_displacement, DatasetConfig};
use brown_conrady::ImageSize;

const PERCENTILES: [f64; 7] = [1.0, 10.0, 25.0, 50.0, 75.0, 90.0, 99.0];

fn percentile(sorted: &[f64], p: f64) -> f64 {
    let at = (p / 100.0 * (sorted.len() - 1) as f64).round() as usize;
    sorted[at]
}

/// The repository's lensfun table (CC BY-SA 3.0), for the program's life.
fn real_lenses() -> Result<&'static [LensProfile], String> {
    let table = include_str!("../training/lensfun.tsv");
    Ok(parse_profiles(table).map_err(|e| e.to_string())?.leak())
}

fn run() -> Result<(), String> {
    let mut args = std::env::args().skip(1);
    let (mut count, mut width, mut height, mut seed) = (4000u64, 1280u32, 720u32, 1u64);
    let (mut hfov, mut share) = ([30.0, 150.0], 1.0);
    while let Some(flag) = args.next() {
        let value = args.next().ok_or(format!("{flag} needs a value"))?;
        let bad = |_: std::num::ParseIntError| format!("{flag}: cannot read `{value}`");
        let bad_f = |_: std::num::ParseFloatError| format!("{flag}: cannot read `{value}`");
        match flag.as_str() {
            "--count" => count = value.parse().map_err(bad)?,
            "--width" => width = value.parse().map_err(bad)?,
            "--height" => height = value.parse().map_err(bad)?,
            "--seed" => seed = value.parse().map_err(bad)?,
            "--real-lens-share" => share = value.parse().map_err(bad_f)?,
            "--hfov" => {
                let (lo, hi) = value
                    .split_once(',')
                    .ok_or(format!("{flag} needs MIN,MAX"))?;
                hfov = [lo.parse().map_err(bad_f)?, hi.parse().map_err(bad_f)?];
            }
            _ => return Err(format!("unknown argument {flag}")),
        }
    }
    let size = ImageSize::new(width, height).map_err(|e| e.to_string())?;
    let mut paper = DatasetConfig::new(size, seed);
    paper.cameras.hfov_deg = hfov;
    let mut real = paper;
    real.cameras.real_lens_share = share;
    real.cameras.real_lenses = real_lenses()?;
    let names = [
        "H-FOV (°)",
        "k1",
        "k2",
        "k3",
        "p1",
        "p2",
        "corner shift (% of width)",
    ];
    println!(
        "{count} cameras each at {width}×{height}, seed {seed}, H-FOV {}°-{}°; \"real lenses\": \
         {} of the distorted cameras from lensfun profiles, {} of all without distortion\n",
        hfov[0], hfov[1], share, real.cameras.zero_distortion_share
    );
    print!("| parameter | prior |");
    for p in PERCENTILES {
        print!(" p{p} |");
    }
    println!("\n|---|---|{}", "---:|".repeat(PERCENTILES.len()));
    let mut columns: Vec<[Vec<f64>; 7]> = Vec::new();
    for config in [&paper, &real] {
        let mut values: [Vec<f64>; 7] = Default::default();
        for i in 0..count {
            let camera = config.camera_of(i).map_err(|e| e.to_string())?;
            let d = camera.distortion();
            let corner = corner_displacement(&camera, size).unwrap_or(f64::NAN);
            let corner_percent = corner * 100.0 / f64::from(width);
            let row = [camera.hfov_deg(width), d.k1, d.k2, d.k3, d.p1, d.p2];
            for (column, v) in values
                .iter_mut()
                .zip(row.into_iter().chain([corner_percent]))
            {
                column.push(v);
            }
        }
        for column in &mut values {
            column.retain(|v| v.is_finite());
            column.sort_by(f64::total_cmp);
        }
        columns.push(values);
    }
    for (i, name) in names.iter().enumerate() {
        for (prior, values) in ["paper", "mixture"].iter().zip(&columns) {
            print!("| {name} | {prior} |");
            for p in PERCENTILES {
                print!(" {:.3e} |", percentile(&values[i], p));
            }
            println!();
        }
    }
    let profiles = real.cameras.real_lenses;
    let mut errors: Vec<f64> = profiles
        .iter()
        .filter_map(|p| p.radial_fit().ok().map(|f| f.max_error))
        .collect();
    errors.sort_by(f64::total_cmp);
    println!(
        "\nBrown-Conrady fit of {} lensfun profiles ({} fitted): largest radius error over the \
         calibration frame, half-diagonals: median {:.2e}, 99th percentile {:.2e}, worst {:.2e}",
        profiles.len(),
        errors.len(),
        percentile(&errors, 50.0),
        percentile(&errors, 99.0),
        errors.last().copied().unwrap_or(f64::NAN)
    );
    Ok(())
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("camera_prior: {e}");
            ExitCode::FAILURE
        }
    }
}
