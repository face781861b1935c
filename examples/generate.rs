//! Writes a synthetic calibration dataset: city scenes rendered through random
//! Brown-Conrady cameras, with their labels.
//!
//! ```text
//! cargo run --release --example generate -- --out DIR --count N --width W --height H --seed S
//!     [--shard i/n] [--jobs J] [--texture PHOTO]... [--hfov MIN,MAX] [--principal-offset F]
//!     [--max-shift F] [--zero-share F] [--real-lens-share F] [--tangential-sigma S]
//!     [--real-lens-gain G] [--barrel-share F] [--barrel-corner MIN,MAX] [--photo PHOTO]...
//!     [--photo-share F] [--board-share F] [--artifact-share F]
//!     [--supersampling N] [--noise SIGMA] [--quiet]
//! ```
//!
//! `--photo-share F` re-images one of the `--photo` files (a random crop, scale and turn)
//! through the camera instead of rendering a street for that share of the images;
//! `--board-share F` shows a planar chessboard at a random pose in front of one of them
//! instead, for that share; `--artifact-share F` gives that share a camera pipeline's
//! vignetting, noise, thin dark frame and JPEG.
//!
//! `--real-lens-share F` draws that share of the distorted cameras from real lenses (the
//! lensfun profiles of `brown_conrady::synth::real_lenses`, tangential terms of standard
//! deviation `--tangential-sigma`, default 5e-4) instead of the paper's adaptive ranges;
//! `--real-lens-gain G` multiplies their radial terms (default 1), for a training
//! curriculum that starts on stronger distortion of the same shapes. `--barrel-share F`
//! draws that share of the distorted cameras (before the real-lens share takes its part of
//! the rest) as fixed-lens barrel cameras (`brown_conrady::synth::barrel_lens`: webcams,
//! car and machine-vision cameras), their corner displacement uniform in `--barrel-corner`
//! (fractions of the width, default 0.01,0.05).
//!
//! Writes `DIR/images/<index>.png` and `DIR/labels.jsonl`, one JSON object per image in
//! index order: `index`, `file` (relative to DIR), `width`, `height`, `hfov_deg`, `fx`,
//! `fy`, `cx`, `cy`, `k1`, `k2`, `k3`, `p1`, `p2`, `split` (`train`/`val`/`test`, 70/15/15).
//! Image `i` depends only on the flags and `i`: `--shard i/n` writes the `i`-th of `n`
//! contiguous parts, and the shards' `labels.jsonl` concatenated in shard order equal the
//! unsharded file.

use std::io::{IsTerminal, Write};
use std::process::ExitCode;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use brown_conrady::image::RgbImage;
use brown_conrady::io::CameraRecord;
use brown_conrady::synth::real_lenses::{parse_profiles, LensProfile};
use brown_conrady::synth::{shard_range, DatasetConfig, Sample};
use brown_conrady::ImageSize;
use serde_json::json;

struct Options {
    out: String,
    count: u64,
    config: DatasetConfig,
    shard: (u64, u64),
    jobs: usize,
    textures: Vec<String>,
    photos: Vec<String>,
    quiet: bool,
}

const USAGE: &str = "usage: generate --out DIR --count N --width W --height H --seed S \
[--shard i/n] [--jobs J] [--texture PHOTO]... [--hfov MIN,MAX] [--principal-offset F] \
[--max-shift F] [--zero-share F] [--real-lens-share F] [--tangential-sigma S] \
[--real-lens-gain G] [--barrel-share F] [--barrel-corner MIN,MAX] [--photo PHOTO]... \
[--photo-share F] [--board-share F] [--artifact-share F] [--supersampling N] [--noise SIGMA] [--quiet]";

/// The repository's lensfun table (CC BY-SA 3.0), for the program's life.
fn real_lenses() -> Result<&'static [LensProfile], String> {
    let table = include_str!("../training/lensfun.tsv");
    Ok(parse_profiles(table).map_err(|e| e.to_string())?.leak())
}

fn parse() -> Result<Options, String> {
    fn number<T: std::str::FromStr>(flag: &str, value: Option<String>) -> Result<T, String> {
        let v = value.ok_or_else(|| format!("{flag} needs a value"))?;
        v.parse().map_err(|_| format!("{flag}: cannot read `{v}`"))
    }
    let mut args = std::env::args().skip(1);
    let (mut out, mut count, mut width, mut height, mut seed) = (None, None, None, None, None);
    let mut options = Options {
        out: String::new(),
        count: 0,
        config: DatasetConfig::new(ImageSize::new(1, 1).map_err(|e| e.to_string())?, 0),
        shard: (0, 1),
        jobs: std::thread::available_parallelism().map_or(1, |n| n.get()),
        textures: Vec::new(),
        photos: Vec::new(),
        quiet: false,
    };
    let c = &mut options.config;
    while let Some(flag) = args.next() {
        let f = flag.as_str();
        match f {
            "--out" => out = Some(args.next().ok_or("--out needs a directory")?),
            "--count" => count = Some(number::<u64>(f, args.next())?),
            "--width" => width = Some(number::<u32>(f, args.next())?),
            "--height" => height = Some(number::<u32>(f, args.next())?),
            "--seed" => seed = Some(number::<u64>(f, args.next())?),
            "--shard" => {
                let v = args.next().ok_or("--shard needs i/n")?;
                let (i, n) = v.split_once('/').ok_or("--shard needs i/n")?;
                options.shard = (number(f, Some(i.into()))?, number(f, Some(n.into()))?);
            }
            "--jobs" => options.jobs = number::<usize>(f, args.next())?.max(1),
            "--texture" => options
                .textures
                .push(args.next().ok_or("--texture needs a file")?),
            "--hfov" => {
                let v = args.next().ok_or("--hfov needs MIN,MAX")?;
                let (lo, hi) = v.split_once(',').ok_or("--hfov needs MIN,MAX")?;
                c.cameras.hfov_deg = [number(f, Some(lo.into()))?, number(f, Some(hi.into()))?];
            }
            "--principal-offset" => c.cameras.principal_offset = number(f, args.next())?,
            "--max-shift" => c.cameras.max_shift_fraction = number(f, args.next())?,
            "--zero-share" => c.cameras.zero_distortion_share = number(f, args.next())?,
            "--real-lens-share" => c.cameras.real_lens_share = number(f, args.next())?,
            "--tangential-sigma" => c.cameras.tangential_sigma = number(f, args.next())?,
            "--real-lens-gain" => c.cameras.real_lens_gain = number(f, args.next())?,
            "--barrel-share" => c.cameras.barrel_share = number(f, args.next())?,
            "--barrel-corner" => {
                let v = args.next().ok_or("--barrel-corner needs MIN,MAX")?;
                let (lo, hi) = v.split_once(',').ok_or("--barrel-corner needs MIN,MAX")?;
                c.cameras.barrel_corner =
                    [number(f, Some(lo.into()))?, number(f, Some(hi.into()))?];
            }
            "--photo" => options
                .photos
                .push(args.next().ok_or("--photo needs a file")?),
            "--photo-share" => c.photo_share = number(f, args.next())?,
            "--board-share" => c.board_share = number(f, args.next())?,
            "--artifact-share" => c.artifact_share = number(f, args.next())?,
            "--supersampling" => c.render.supersampling = number(f, args.next())?,
            "--noise" => c.render.noise_sigma = number(f, args.next())?,
            "--quiet" => options.quiet = true,
            other => return Err(format!("unknown argument {other}\n{USAGE}")),
        }
    }
    let missing = |name: &str| format!("{name} is required\n{USAGE}");
    options.out = out.ok_or_else(|| missing("--out"))?;
    options.count = count.ok_or_else(|| missing("--count"))?;
    c.size = ImageSize::new(
        width.ok_or_else(|| missing("--width"))?,
        height.ok_or_else(|| missing("--height"))?,
    )
    .map_err(|e| e.to_string())?;
    c.seed = seed.ok_or_else(|| missing("--seed"))?;
    if c.cameras.real_lens_share > 0.0 {
        c.cameras.real_lenses = real_lenses()?;
    }
    c.cameras.validate().map_err(|e| e.to_string())?;
    Ok(options)
}

/// The label line of one sample.
fn label(sample: &Sample, file: &str) -> Result<String, String> {
    let (w, h) = sample.image.dimensions();
    let size = ImageSize::new(w, h).map_err(|e| e.to_string())?;
    // The camera's keys as the library writes them (`CameraRecord`), and the label's own.
    let mut v: serde_json::Value =
        serde_json::from_str(&CameraRecord::new(sample.camera, size).to_json())
            .map_err(|e| e.to_string())?;
    v["index"] = json!(sample.index);
    v["file"] = json!(file);
    v["split"] = json!(sample.split.as_str());
    Ok(v.to_string())
}

/// A one-line progress bar on a terminal, redrawn at most ten times a second.
struct Progress {
    total: u64,
    start: Instant,
    last: Mutex<Instant>,
    enabled: bool,
}

impl Progress {
    fn tick(&self, done: u64) {
        if !self.enabled {
            return;
        }
        let mut last = self.last.lock().unwrap_or_else(|e| e.into_inner());
        if last.elapsed() < Duration::from_millis(100) && done < self.total {
            return;
        }
        *last = Instant::now();
        let elapsed = self.start.elapsed().as_secs_f64();
        let rate = done as f64 / elapsed.max(1e-9);
        let eta = (self.total - done) as f64 / rate.max(1e-9);
        let filled = (30 * done / self.total.max(1)) as usize;
        eprint!(
            "\r[{}{}] {done}/{} {rate:.1} img/s, {eta:.0} s left ",
            "#".repeat(filled),
            ".".repeat(30 - filled),
            self.total
        );
        if done == self.total {
            eprintln!();
        }
    }
}

fn open_all(paths: &[String]) -> Result<Vec<RgbImage>, String> {
    paths
        .iter()
        .map(|path| {
            brown_conrady::image::open(path)
                .map(|i| i.to_rgb8())
                .map_err(|e| format!("{path}: {e}"))
        })
        .collect()
}

fn run(options: &Options) -> Result<(), String> {
    let textures = open_all(&options.textures)?;
    let photos = open_all(&options.photos)?;
    let (shard, shards) = options.shard;
    let range = shard_range(options.count, shard, shards).map_err(|e| e.to_string())?;
    let images = std::path::Path::new(&options.out).join("images");
    std::fs::create_dir_all(&images).map_err(|e| format!("{}: {e}", images.display()))?;
    let total = range.end - range.start;
    let labels: Mutex<Vec<Option<String>>> = Mutex::new(vec![None; total as usize]);
    let next = AtomicU64::new(range.start);
    let done = AtomicU64::new(0);
    let failure: Mutex<Option<String>> = Mutex::new(None);
    let progress = Progress {
        total,
        start: Instant::now(),
        last: Mutex::new(Instant::now()),
        enabled: !options.quiet && std::io::stderr().is_terminal(),
    };
    std::thread::scope(|scope| {
        for _ in 0..options.jobs.min(total.max(1) as usize) {
            scope.spawn(|| loop {
                let index = next.fetch_add(1, Ordering::Relaxed);
                if index >= range.end || failure.lock().map_or(true, |f| f.is_some()) {
                    return;
                }
                let file = format!("images/{index:08}.png");
                let path = std::path::Path::new(&options.out).join(&file);
                let written = options
                    .config
                    .sample_with_photos(index, &textures, &photos)
                    .map_err(|e| format!("image {index}: {e}"))
                    .and_then(|s| {
                        s.image
                            .save(&path)
                            .map_err(|e| format!("{}: {e}", path.display()))?;
                        label(&s, &file)
                    });
                match written {
                    Ok(line) => {
                        if let Ok(mut l) = labels.lock() {
                            l[(index - range.start) as usize] = Some(line);
                        }
                        progress.tick(done.fetch_add(1, Ordering::Relaxed) + 1);
                    }
                    Err(e) => {
                        if let Ok(mut f) = failure.lock() {
                            f.get_or_insert(e);
                        }
                    }
                }
            });
        }
    });
    if let Some(e) = failure.into_inner().unwrap_or_else(|e| e.into_inner()) {
        return Err(e);
    }
    let labels_path = std::path::Path::new(&options.out).join("labels.jsonl");
    let mut file = std::io::BufWriter::new(
        std::fs::File::create(&labels_path)
            .map_err(|e| format!("{}: {e}", labels_path.display()))?,
    );
    for line in labels
        .into_inner()
        .unwrap_or_else(|e| e.into_inner())
        .into_iter()
        .flatten()
    {
        writeln!(file, "{line}").map_err(|e| e.to_string())?;
    }
    file.flush().map_err(|e| e.to_string())?;
    let seconds = progress.start.elapsed().as_secs_f64();
    if !options.quiet {
        eprintln!(
            "wrote {total} images ({}x{}) and {} in {seconds:.2} s: {:.1} images/s on {} threads",
            options.config.size.width(),
            options.config.size.height(),
            labels_path.display(),
            total as f64 / seconds.max(1e-9),
            options.jobs
        );
    }
    Ok(())
}

fn main() -> ExitCode {
    match parse().and_then(|o| run(&o)) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("generate: {e}");
            ExitCode::FAILURE
        }
    }
}
