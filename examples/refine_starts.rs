//! The plumb-line refinement on images that look like real photographs, from three starts:
//! no distortion (true focal length, principal point at the centre), the true camera, and
//! the shipped network's estimate.
//!
//! ```text
//! cargo run --release --features onnx --example refine_starts -- [--count N] [--seed S]
//!     [--set boards|photos|photos-hd|rectified|streets]... [--model MODEL.onnx]
//!     [--dump DIR] [--json] [--network-sigma] [--prior-sigma S] [--min-confidence C]
//!     [--photo NAME[,NAME]...] [--corner MIN,MAX] [--pincushion]
//! ```
//!
//! `--photo NAME` views only one photograph (`brick` or `rocket` for `photos`; `bridge`,
//! `siding`, `room`, `pier` or `deck` for `photos-hd`; `motorcycle-left` or
//! `motorcycle-right` for `rectified`) and runs only the set that holds it, so that one
//! photograph's own faults can be told from the method's; a comma-separated list
//! (`--photo bridge,siding,room,pier`) views those photographs of one set, drawn as the
//! set draws its own. `--json` names each image's photograph (`photo`).
//!
//! `--corner MIN,MAX` draws the lenses' corner displacements from `[MIN, MAX)` (fractions
//! of the width) instead of 1-5 %: `--corner 0.05,0.07` for webcam-like lenses, say.
//! `--pincushion` turns the signs of the lenses' radial terms, for pincushion lenses (a
//! long zoom's, say) of about the same corner displacement; views whose lens then folds
//! inside the image are skipped.
//!
//! `--prior-sigma S` sets the refinement's prior (`RefineOptions::prior_sigma`, a fraction
//! of the width; default 0.03) for every start, `--min-confidence C` the confidence below
//! which a refinement keeps its start (`RefineOptions::min_confidence`, default 0.15).
//! `--network-sigma` refines the network's estimate with the network's own standard
//! deviations as the prior (`RefineOptions::parameter_sigma`) instead of the default one.
//! `--model` starts from another network than the shipped one. `--dump DIR` writes each
//! image (`SET-I.png`) with its true camera beside it (`SET-I.json`, the camera file of the
//! `error_map` example; the folder is created if need be); `--json` reports each image's
//! outcome, confidence, expected and actual error (and the first estimate's actual
//! error; for the network's start, with the lens head, its own expected error,
//! `first_expected_error`), line
//! residuals before and after, how far its edges wander (`edge_wobble_px`), lines used,
//! and true and returned distortion, principal point and focal length (pixels). Each set
//! also reports the best fixed guess: of 20 cameras the same for every image (H-FOV
//! 50°-90° in steps of 10°, centred principal point, a barrel lens moving the corner by
//! 1-4 % of the width, and with `--corner` beyond
//! 4 % also by a quarter, a half and three quarters into its range), the one whose mean
//! error map scores best, as the baseline a network must beat, and how
//! far the network reads each image: the range and spread of its corner displacements and
//! H-FOVs over the set, and their correlation with the truth (a network that gives every
//! image the same camera has a spread near zero and no correlation).
//!
//! Each set draws barrel lenses as real ones are (corner displacement 1-5 % of the width,
//! H-FOV 45-100°, k2 and k3 in calibrated proportions, tangential terms below 2e-3):
//! - `boards`: 640×480 planar chessboards covering 30-80 % of the width at random poses,
//!   in front of a textured wall;
//! - `photos`: 1280×720 re-imaged photographs with straight structure
//!   (`tests/data/brick.png`, `tests/data/rocket.jpg`), randomly cropped, scaled and turned;
//! - `photos-hd`: the same from five photographs of 1920 px across with long straight edges
//!   (`tests/data/bridge.jpg`, `siding.jpg`, `room.jpg`, `pier.jpg`, `deck.jpg`: a bridge's
//!   cables, wooden siding, a room, a pier, a deck; the pier and the siding straightened
//!   first, their own lenses taken out: `tests/data/README.md`), so that the views shrink
//!   them;
//! - `rectified`: the same at 1280×720 from two photographs whose lines are known to be
//!   straight: the left and right views of a motorcycle in a garage (shelves, boxes, a
//!   bench), 741×500, rectified by the calibrated stereo rig that took them, so that no
//!   lens of their own is left (`tests/data/motorcycle-left.png`, `motorcycle-right.png`;
//!   `tests/data/README.md`);
//! - `streets`: 1280×720 renders of the procedural city.
//!
//! Every image gets vignetting, sensor noise, a 1-3 px dark frame and JPEG compression
//! (quality 70-90). For each set and start it prints the paper's metric (the worst of the
//! top, middle and bottom line maxima of the mean error map, as a fraction of the width)
//! before and after refinement, how the refinements ended, and the median relative error of
//! the focal length before and after (and where the lines' vanishing points gave it).

use std::collections::BTreeMap;
use std::process::ExitCode;

use brown_conrady::estimator::Estimator;
use brown_conrady::image::RgbImage;
use brown_conrady::io::CameraRecord;
use brown_conrady::metrics::{error_map, line_profiles, MeanMap};
use brown_conrady::refine::{refine_u8, RefineOptions, Refinement};
use brown_conrady::sampler::SplitMix64;
use brown_conrady::synth::{
    barrel_lens, corner_displacement, PhotoArtifacts, RenderOptions, Scene, View,
};
use brown_conrady::{Camera, ImageSize};
use serde_json::json;

const STARTS: [&str; 3] = ["zero", "truth", "network"];

struct Options {
    count: u64,
    seed: u64,
    sets: Vec<String>,
    dump: Option<String>,
    model: Option<String>,
    json: bool,
    network_sigma: bool,
    /// The photographs to view (indices into [`PHOTOS`]); empty for the set's own.
    photo: Vec<usize>,
    /// The range of the lenses' corner displacements, fractions of the width.
    corner: (f64, f64),
    /// Pincushion lenses instead of barrel ones (the radial terms' signs turned).
    pincushion: bool,
    /// The refinement's prior standard deviation (`RefineOptions::prior_sigma`).
    prior_sigma: f64,
    /// The refinement's `RefineOptions::min_confidence`.
    min_confidence: f64,
}

/// The photographs of `tests/data` the sets view: `photos` the first two, `boards` the
/// third as the wall behind the board, `photos-hd` the next five, `rectified` the last two.
const PHOTOS: [(&str, &str); 10] = [
    ("brick", "brick.png"),
    ("rocket", "rocket.jpg"),
    ("chelsea", "chelsea.png"),
    ("bridge", "bridge.jpg"),
    ("siding", "siding.jpg"),
    ("room", "room.jpg"),
    ("pier", "pier.jpg"),
    ("deck", "deck.jpg"),
    ("motorcycle-left", "motorcycle-left.png"),
    ("motorcycle-right", "motorcycle-right.png"),
];

/// The sets, in the order they run.
const SETS: [&str; 5] = ["boards", "photos", "photos-hd", "rectified", "streets"];

/// The photographs (indices into [`PHOTOS`]) a set views; none for the others.
fn set_photos(set: &str) -> &'static [usize] {
    match set {
        "photos" => &[0, 1],
        "photos-hd" => &[3, 4, 5, 6, 7],
        "rectified" => &[8, 9],
        _ => &[],
    }
}

fn parse() -> Result<Options, String> {
    let mut o = Options {
        count: 12,
        seed: 1,
        sets: Vec::new(),
        dump: None,
        model: None,
        json: false,
        network_sigma: false,
        photo: Vec::new(),
        corner: (0.01, 0.05),
        pincushion: false,
        prior_sigma: RefineOptions::default().prior_sigma,
        min_confidence: RefineOptions::default().min_confidence,
    };
    let mut args = std::env::args().skip(1);
    // A number in (0, 1], or in [0, 1] with `zero`.
    let fraction = |v: Option<String>, flag: &str, zero: bool| {
        v.and_then(|v| v.parse::<f64>().ok())
            .filter(|&v| (v > 0.0 || (zero && v == 0.0)) && v <= 1.0)
            .ok_or(format!(
                "{flag} needs a number in {}0, 1]",
                if zero { "[" } else { "(" }
            ))
    };
    let number = |v: Option<String>, flag: &str| {
        v.and_then(|v| v.parse().ok())
            .ok_or(format!("{flag} needs a number"))
    };
    while let Some(a) = args.next() {
        match a.as_str() {
            "--count" => o.count = number(args.next(), "--count")?,
            "--seed" => o.seed = number(args.next(), "--seed")?,
            "--set" => {
                let set = args.next().ok_or("--set needs a name")?;
                if !SETS.contains(&set.as_str()) {
                    return Err(format!(
                        "unknown set {set}: boards, photos, photos-hd, rectified or streets"
                    ));
                }
                o.sets.push(set);
            }
            "--dump" => o.dump = Some(args.next().ok_or("--dump needs a directory")?),
            "--json" => o.json = true,
            "--network-sigma" => o.network_sigma = true,
            "--prior-sigma" => {
                o.prior_sigma = fraction(args.next(), "--prior-sigma", false)?;
            }
            "--min-confidence" => {
                o.min_confidence = fraction(args.next(), "--min-confidence", true)?;
            }
            "--model" => o.model = Some(args.next().ok_or("--model needs a file")?),
            "--photo" => {
                let names = args.next().ok_or("--photo needs a name")?;
                for name in names.split(',') {
                    let index = PHOTOS
                        .iter()
                        .position(|(n, _)| *n == name && *n != "chelsea")
                        .ok_or(format!(
                            "unknown photo {name}: brick, rocket, bridge, siding, room, pier, deck, \
                             motorcycle-left or motorcycle-right"
                        ))?;
                    o.photo.push(index);
                }
            }
            "--corner" => {
                let range = args.next().ok_or("--corner needs MIN,MAX")?;
                let bounds: Vec<f64> = range
                    .split(',')
                    .map(|v| v.trim().parse::<f64>())
                    .collect::<Result<_, _>>()
                    .map_err(|_| format!("--corner {range}: two numbers, MIN,MAX"))?;
                match bounds[..] {
                    [lo, hi] if 0.0 < lo && lo < hi && hi <= 0.2 => o.corner = (lo, hi),
                    _ => {
                        return Err(format!(
                            "--corner {range}: MIN,MAX with 0 < MIN < MAX <= 0.2 (of the width)"
                        ))
                    }
                }
            }
            "--pincushion" => o.pincushion = true,
            other => return Err(format!("unknown argument {other}")),
        }
    }
    let holder = |index: usize| {
        SETS.into_iter()
            .find(|set| set_photos(set).contains(&index))
            .unwrap_or("photos")
    };
    if let Some(&first) = o.photo.first() {
        for &index in &o.photo {
            if o.sets.iter().any(|set| set != holder(index)) || holder(index) != holder(first) {
                return Err(format!(
                    "--photo {}: only in --set {}, with photographs of that set",
                    PHOTOS[index].0,
                    holder(index)
                ));
            }
        }
        o.sets = vec![holder(first).to_string()];
    }
    if o.sets.is_empty() {
        o.sets = SETS.map(String::from).to_vec();
    }
    Ok(o)
}

fn data(name: &str) -> Result<RgbImage, String> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name);
    Ok(brown_conrady::image::open(&path)
        .map_err(|e| format!("{}: {e}", path.display()))?
        .to_rgb8())
}

/// An image, its true camera and the name of the photograph it views.
type Case = (RgbImage, Camera<f64>, &'static str);

/// One image of a set, with its true camera and the name of the photograph it views (or
/// of the wall behind the board); `None` when the drawn lens cannot hold the image in its
/// valid domain (the case is skipped and counted). `only`, where not empty, holds the
/// photographs to draw from instead of the set's own; the lens moves the corner by a
/// fraction of the width drawn from `corner`.
fn case(
    set: &str,
    seed: u64,
    photos: &[RgbImage],
    only: &[usize],
    (corner, pincushion): ((f64, f64), bool),
) -> Result<Option<Case>, String> {
    let mut rng = SplitMix64::new(seed);
    let mut uniform = |lo: f64, hi: f64| lo + (hi - lo) * rng.next_f64();
    let size = if set == "boards" {
        ImageSize::new(640, 480)
    } else {
        ImageSize::new(1280, 720)
    }
    .map_err(|e| e.to_string())?;
    let (w, h) = (f64::from(size.width()), f64::from(size.height()));
    let hfov = uniform(45.0, 100.0);
    let (cx, cy) = (
        0.5 * (w - 1.0) + uniform(-0.02, 0.02) * w,
        0.5 * (h - 1.0) + uniform(-0.02, 0.02) * h,
    );
    let corner = uniform(corner.0, corner.1);
    let (coverage, pick) = (uniform(0.3, 0.8), uniform(0.0, 1.0));
    let pinhole = Camera::from_hfov(hfov, size, cx, cy).map_err(|e| e.to_string())?;
    let camera = match barrel_lens(&pinhole, size, corner, seed) {
        Ok(camera) => camera,
        Err(brown_conrady::Error::OutOfDomain) => return Ok(None),
        Err(e) => return Err(e.to_string()),
    };
    let camera = if pincushion {
        let d = camera.distortion();
        let turned = camera.with_distortion(brown_conrady::Distortion {
            k1: -d.k1,
            k2: -d.k2,
            k3: -d.k3,
            ..*d
        });
        match turned {
            Ok(camera) if camera.image_in_domain(size) => camera,
            // A pincushion lens that folds inside the image.
            Ok(_) | Err(brown_conrady::Error::OutOfDomain) => return Ok(None),
            Err(e) => return Err(e.to_string()),
        }
    } else {
        camera
    };
    let (image, name) = match set {
        "boards" => (
            View::chessboard(camera, size, coverage, photos[2].clone(), seed)
                .and_then(|v| v.render()),
            PHOTOS[2].0,
        ),
        "photos" | "photos-hd" | "rectified" => {
            let from = if only.is_empty() {
                set_photos(set)
            } else {
                only
            };
            let photo = from[(pick * from.len() as f64) as usize % from.len()];
            (
                View::photo(camera, size, photos[photo].clone(), seed).and_then(|v| v.render()),
                PHOTOS[photo].0,
            )
        }
        _ => (
            Scene::from_seed(seed).render(&camera, size, &RenderOptions::default(), &[], seed),
            "city",
        ),
    };
    // The street renderer works in f32, whose valid domain can be a little smaller.
    let image = match image {
        Ok(image) => image,
        Err(brown_conrady::Error::OutOfDomain) => return Ok(None),
        Err(e) => return Err(format!("rendering {set} image {seed}: {e}")),
    };
    let image = PhotoArtifacts::random(seed ^ 0x5eed)
        .apply(&image, seed)
        .map_err(|e| e.to_string())?;
    Ok(Some((image, camera, name)))
}

/// A fixed guess: H-FOV, corner displacement (fraction of the width), the camera, and the
/// mean of its error maps.
type Guess = (f64, f64, Camera<f64>, MeanMap);

/// The fixed guesses for images of `size`, their sums zeroed: corner displacements of 1-4 %
/// of the width, and a quarter, half and three quarters into `corner` (the lenses' range)
/// where that lies beyond 4 %.
fn fixed_guesses(size: ImageSize, corner: (f64, f64)) -> Result<Vec<Guess>, String> {
    let (w, h) = (f64::from(size.width()), f64::from(size.height()));
    let mut corners = vec![0.01, 0.02, 0.03, 0.04];
    corners.extend(
        [0.25, 0.5, 0.75]
            .map(|t| corner.0 + t * (corner.1 - corner.0))
            .into_iter()
            .filter(|&c| c > 0.04),
    );
    let mut guesses = Vec::new();
    for hfov in [50.0, 60.0, 70.0, 80.0, 90.0] {
        let pinhole = Camera::from_hfov(hfov, size, 0.5 * (w - 1.0), 0.5 * (h - 1.0))
            .map_err(|e| e.to_string())?;
        for &corner in &corners {
            let camera = match barrel_lens(&pinhole, size, corner, 0) {
                Ok(camera) => camera,
                // A lens this strong cannot hold the image at this field of view.
                Err(brown_conrady::Error::OutOfDomain) => continue,
                Err(e) => return Err(e.to_string()),
            };
            let mean = MeanMap::new(size);
            guesses.push((hfov, corner, camera, mean));
        }
    }
    Ok(guesses)
}

/// The paper's figure for one error map of an image of `size`.
fn worst_line(errors: &[f64], size: ImageSize) -> Result<f64, String> {
    Ok(line_profiles(errors, size)
        .map_err(|e| e.to_string())?
        .worst())
}

/// The paper's figure for a mean map (NaN when nothing was added).
fn mean_worst_line(mean: Option<&MeanMap>) -> Result<f64, String> {
    match mean {
        Some(m) => Ok(m.line_profiles().map_err(|e| e.to_string())?.worst()),
        None => Ok(f64::NAN),
    }
}

/// What the network says of one quantity over a set, against the truth.
struct Reading {
    /// The network's smallest and largest value, and their standard deviation.
    min: f64,
    max: f64,
    sd: f64,
    /// The truth's smallest and largest value.
    true_min: f64,
    true_max: f64,
    /// Pearson's correlation of the network's values with the truth's.
    correlation: f64,
}

impl Reading {
    /// From `(truth, network)` per image.
    fn of(pairs: &[(f64, f64)]) -> Reading {
        let n = pairs.len() as f64;
        let (mt, mn) = (
            pairs.iter().map(|p| p.0).sum::<f64>() / n,
            pairs.iter().map(|p| p.1).sum::<f64>() / n,
        );
        let (mut stt, mut snn, mut stn) = (0.0, 0.0, 0.0);
        for (t, e) in pairs {
            stt += (t - mt).powi(2);
            snn += (e - mn).powi(2);
            stn += (t - mt) * (e - mn);
        }
        let range = |f: fn(&(f64, f64)) -> f64| {
            pairs
                .iter()
                .map(f)
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                    (lo.min(v), hi.max(v))
                })
        };
        let ((min, max), (true_min, true_max)) = (range(|p| p.1), range(|p| p.0));
        Reading {
            min,
            max,
            sd: (snn / n).sqrt(),
            true_min,
            true_max,
            correlation: stn / (stt * snn).sqrt(),
        }
    }

    fn to_json(&self) -> serde_json::Value {
        json!({"min": self.min, "max": self.max, "sd": self.sd,
               "true_min": self.true_min, "true_max": self.true_max,
               "correlation": self.correlation})
    }
}

#[derive(Default)]
struct Tally {
    /// The mean maps of the first estimates and of the returned cameras.
    before: Option<MeanMap>,
    after: Option<MeanMap>,
    outcomes: BTreeMap<&'static str, usize>,
    /// Per image: the outcome, the confidence, the expected error, the actual worst line
    /// error of the returned camera's error map, and the true and returned distortions.
    images: Vec<serde_json::Value>,
    /// Per image: the relative focal length error of the first estimate and of the returned
    /// camera, and whether the lines gave the focal length.
    focal: Vec<(f64, f64, bool)>,
}

fn run(o: &Options) -> Result<serde_json::Value, String> {
    let estimator = match &o.model {
        Some(path) => Estimator::from_path(path),
        None => Estimator::shipped(),
    }
    .map_err(|e| e.to_string())?;
    let photos = PHOTOS
        .iter()
        .map(|(_, file)| data(file))
        .collect::<Result<Vec<_>, _>>()?;
    let mut report = serde_json::Map::new();
    for set in &o.sets {
        let mut tallies: BTreeMap<&str, Tally> = BTreeMap::new();
        let mut size = None;
        let (mut n, mut skipped) = (0, 0);
        let mut guesses: Vec<Guess> = Vec::new();
        // Per image, (truth, network) of the corner displacement (fraction of the width)
        // and of the H-FOV (degrees).
        let (mut corners, mut fovs) = (Vec::new(), Vec::new());
        for i in 0..o.count {
            let seed = o.seed.wrapping_mul(1000).wrapping_add(i);
            let Some((image, truth, photo)) =
                case(set, seed, &photos, &o.photo, (o.corner, o.pincushion))?
            else {
                skipped += 1;
                continue;
            };
            if let Some(dir) = &o.dump {
                std::fs::create_dir_all(dir).map_err(|e| format!("{dir}: {e}"))?;
                let path = std::path::Path::new(dir).join(format!("{set}-{i}.png"));
                image
                    .save(&path)
                    .map_err(|e| format!("{}: {e}", path.display()))?;
                // The true camera beside it, as a camera file (the library's CameraRecord).
                let size =
                    ImageSize::new(image.width(), image.height()).map_err(|e| e.to_string())?;
                let file = CameraRecord::new(truth, size).to_json();
                let path = path.with_extension("json");
                std::fs::write(&path, file).map_err(|e| format!("{}: {e}", path.display()))?;
            }
            let s = ImageSize::new(image.width(), image.height()).map_err(|e| e.to_string())?;
            let (w, h) = (s.width(), s.height());
            size = Some(s);
            let k = truth.intrinsics();
            let zero = Camera::from_hfov(
                truth.hfov_deg(w),
                s,
                0.5 * (f64::from(w) - 1.0),
                0.5 * (f64::from(h) - 1.0),
            )
            .map_err(|e| e.to_string())?;
            let zero = Camera::new(
                brown_conrady::Intrinsics {
                    fy: k.fy,
                    ..*zero.intrinsics()
                },
                brown_conrady::Distortion::NONE,
            )
            .map_err(|e| e.to_string())?;
            let estimate = estimator
                .estimate_u8(image.as_raw(), w, h, w as usize * 3, 3)
                .map_err(|e| e.to_string())?;
            let network = estimate.camera;
            let corner =
                |c: &Camera<f64>| corner_displacement(c, s).map_or(f64::NAN, |d| d / f64::from(w));
            corners.push((corner(&truth), corner(&network)));
            fovs.push((truth.hfov_deg(w), network.hfov_deg(w)));
            // The network's own uncertainty as the prior of the refinement from it.
            let network_sigma = estimate.sigma.filter(|_| o.network_sigma).map(|v| {
                [
                    v[1],
                    v[2],
                    v[3],
                    v[4],
                    v[5],
                    v[6] * f64::from(w),
                    v[7] * f64::from(h),
                ]
            });
            let mut errors = vec![0.0; s.pixel_count()];
            if guesses.is_empty() {
                guesses = fixed_guesses(s, o.corner)?;
            }
            for (_, _, guess, mean) in &mut guesses {
                error_map(&truth, guess, s, &mut errors).map_err(|e| e.to_string())?;
                mean.add(&errors).map_err(|e| e.to_string())?;
            }
            for (start, first) in STARTS.iter().zip([zero, truth, network]) {
                let tally = tallies.entry(start).or_default();
                let r: Refinement = if first.image_in_domain(s) {
                    refine_u8(
                        &first,
                        image.as_raw(),
                        w,
                        h,
                        w as usize * 3,
                        3,
                        &RefineOptions {
                            parameter_sigma: network_sigma.filter(|_| *start == "network"),
                            prior_sigma: o.prior_sigma,
                            min_confidence: o.min_confidence,
                            ..RefineOptions::default()
                        },
                    )
                    .map_err(|e| format!("refining {set} image {i} from {start}: {e}"))?
                } else {
                    continue;
                };
                error_map(&truth, &first, s, &mut errors).map_err(|e| e.to_string())?;
                let new_map = || MeanMap::new(s);
                if tally.before.is_none() {
                    tally.before = Some(new_map());
                }
                if let Some(before) = &mut tally.before {
                    before.add(&errors).map_err(|e| e.to_string())?;
                }
                let first_error = worst_line(&errors, s)?;
                error_map(&truth, &r.camera, s, &mut errors).map_err(|e| e.to_string())?;
                if tally.after.is_none() {
                    tally.after = Some(new_map());
                }
                if let Some(after) = &mut tally.after {
                    after.add(&errors).map_err(|e| e.to_string())?;
                }
                let actual = worst_line(&errors, s)?;
                let focal_error = |c: &Camera<f64>| (c.intrinsics().fx / k.fx - 1.0).abs();
                tally.focal.push((
                    focal_error(&first),
                    focal_error(&r.camera),
                    r.determined_parameters.contains(&"fx"),
                ));
                *tally.outcomes.entry(r.outcome.name()).or_default() += 1;
                let coefficients = |c: &Camera<f64>| {
                    let d = c.distortion();
                    [d.k1, d.k2, d.k3, d.p1, d.p2]
                };
                tally.images.push(json!({
                    "outcome": r.outcome.name(), "confidence": r.confidence,
                    "expected_error": r.expected_error, "worst_line_error": actual,
                    "first_worst_line_error": first_error,
                    "first_expected_error": if *start == "network" {
                        json!(estimate.expected_error)
                    } else {
                        json!(null)
                    },
                    "rms_before_px": r.evidence.rms_before_px,
                    "rms_after_px": r.evidence.rms_after_px,
                    "edge_wobble_px": r.evidence.edge_wobble_px,
                    "lines": r.evidence.lines,
                    "true_distortion": coefficients(&truth),
                    "true_hfov_deg": truth.hfov_deg(w),
                    "photo": photo,
                    "distortion": coefficients(&r.camera),
                    "true_principal_px": [k.cx, k.cy],
                    "principal_px": [r.camera.intrinsics().cx, r.camera.intrinsics().cy],
                    "fx_px": r.camera.intrinsics().fx, "true_fx_px": k.fx}));
            }
            n += 1;
        }
        if size.is_none() {
            continue;
        }
        let mut set_report = serde_json::Map::new();
        let (hfov, corner, best) = guesses
            .iter()
            .map(|(hfov, corner, _, mean)| Ok((*hfov, *corner, mean_worst_line(Some(mean))?)))
            .collect::<Result<Vec<_>, String>>()?
            .into_iter()
            .min_by(|a, b| a.2.total_cmp(&b.2))
            .unwrap_or((f64::NAN, f64::NAN, f64::NAN));
        if !o.json {
            println!(
                "{set:8} best fixed guess (H-FOV {hfov}°, corner {:.0} % of the width): worst line error {best:.4}",
                corner * 100.0
            );
        }
        let (reads_corner, reads_fov) = (Reading::of(&corners), Reading::of(&fovs));
        if !o.json {
            let pc = |v: f64| 100.0 * v;
            println!(
                "{set:8} the network reads: corner {:.2}-{:.2} % of the width (sd {:.2}; truth {:.2}-{:.2}), correlation with the truth {:.2}; H-FOV {:.0}-{:.0}° (truth {:.0}-{:.0}°), correlation {:.2}",
                pc(reads_corner.min), pc(reads_corner.max), pc(reads_corner.sd),
                pc(reads_corner.true_min), pc(reads_corner.true_max), reads_corner.correlation,
                reads_fov.min, reads_fov.max, reads_fov.true_min, reads_fov.true_max,
                reads_fov.correlation,
            );
        }
        set_report.insert(
            "network_reading".into(),
            json!({"corner_fraction": reads_corner.to_json(), "hfov_deg": reads_fov.to_json()}),
        );
        set_report.insert(
            "best_fixed_guess".into(),
            json!({"hfov_deg": hfov, "corner_fraction": corner, "worst_line_error": best}),
        );
        for (start, t) in &tallies {
            let (before, after) = (
                mean_worst_line(t.before.as_ref())?,
                mean_worst_line(t.after.as_ref())?,
            );
            let median = |mut v: Vec<f64>| {
                v.sort_by(f64::total_cmp);
                v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
            };
            let focal_before = median(t.focal.iter().map(|f| f.0).collect());
            let focal_after = median(t.focal.iter().map(|f| f.1).collect());
            let from_lines: Vec<f64> = t.focal.iter().filter(|f| f.2).map(|f| f.1).collect();
            let focal_count = from_lines.len();
            let focal_from_lines = median(from_lines);
            if !o.json {
                println!(
                    "{set:8} start {start:8}: worst line error {before:.4} -> {after:.4}   {:?} ({n} images, {skipped} lenses skipped); median focal error {focal_before:.3} -> {focal_after:.3}, from the lines on {focal_count} (median error there {focal_from_lines:.3})",
                    t.outcomes
                );
            }
            set_report.insert(
                (*start).into(),
                json!({"before": before, "after": after, "outcomes": t.outcomes,
                       "median_focal_error_before": focal_before,
                       "median_focal_error_after": focal_after,
                       "focal_from_lines": focal_count,
                       "count": n, "skipped": skipped,
                       "images": t.images}),
            );
        }
        report.insert(set.clone(), serde_json::Value::Object(set_report));
    }
    Ok(serde_json::Value::Object(report))
}

fn main() -> ExitCode {
    let options = match parse() {
        Ok(o) => o,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(2);
        }
    };
    match run(&options) {
        Ok(report) => {
            if options.json {
                println!("{report}");
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("{e}");
            ExitCode::FAILURE
        }
    }
}
