//! Plumb-line refinement: lines pull a rough camera to the true one, images without
//! straight lines leave the first estimate as it was, and bad input is an error.

use brown_conrady::image::{DynamicImage, RgbImage};
use brown_conrady::io::distort_image;
use brown_conrady::maps::OutputCamera;
use brown_conrady::metrics::error_map;
use brown_conrady::refine::{refine_image, refine_u8, RefineOptions, RefineOutcome};
use brown_conrady::synth::DatasetConfig;
use brown_conrady::{Camera, Distortion, Error, ImageSize, Intrinsics};

/// Mean of the paper's error map (fraction of the width) of `estimate` against `truth`.
fn mean_error(truth: &Camera<f64>, estimate: &Camera<f64>, size: ImageSize) -> f64 {
    let mut errors = vec![0.0; size.pixel_count()];
    error_map(truth, estimate, size, &mut errors).unwrap().mean
}

/// `camera` with its coefficients replaced.
fn with(camera: &Camera<f64>, distortion: Distortion) -> Camera<f64> {
    camera.with_distortion(distortion).unwrap()
}

#[test]
fn lines_pull_a_rough_guess_to_the_true_camera() {
    // Generated streets through lenses with real distortion, refined from a guess that has
    // the true focal length and principal point but the distortion off by a third.
    let size = ImageSize::new(480, 270).unwrap();
    let config = DatasetConfig::new(size, 41);
    let (mut before, mut after, mut refined_count, mut tried) = (0.0, 0.0, 0, 0);
    for index in 0..40 {
        let sample = config.sample(index, &[]).unwrap();
        let d = *sample.camera.distortion();
        if d.k1.abs() < 0.05 {
            continue;
        }
        let guess = with(
            &sample.camera,
            Distortion {
                k1: d.k1 * 0.67,
                k2: d.k2 * 0.67,
                k3: d.k3 * 0.67,
                ..d
            },
        );
        if !guess.image_in_domain(size) {
            continue;
        }
        let refined = refine_image(
            &guess,
            &DynamicImage::ImageRgb8(sample.image.clone()),
            &RefineOptions::default(),
        )
        .unwrap();
        let (b, a) = (
            mean_error(&sample.camera, &guess, size),
            mean_error(&sample.camera, &refined.camera, size),
        );
        eprintln!(
            "image {index}: {b:.4} -> {a:.4} {:?} conf {:.2} lines {}",
            refined.outcome, refined.confidence, refined.evidence.lines
        );
        before += b;
        after += a;
        tried += 1;
        if refined.refined() {
            // A prior far tighter than any line can argue with keeps the guess.
            let held = refine_image(
                &guess,
                &DynamicImage::ImageRgb8(sample.image.clone()),
                &RefineOptions {
                    parameter_sigma: Some([1e-7, 1e-7, 1e-7, 1e-9, 1e-9, 1e-4, 1e-4]),
                    ..RefineOptions::default()
                },
            )
            .unwrap();
            assert_eq!(held.camera, guess, "image {index}: {:?}", held.outcome);
            refined_count += 1;
            assert!(refined.evidence.rms_after_px < refined.evidence.rms_before_px);
            assert!(refined.confidence > 0.3 && refined.confidence <= 1.0);
            assert!(refined.camera.image_in_domain(size));
        } else {
            assert_eq!(refined.camera, guess);
        }
    }
    assert!(
        tried >= 8,
        "only {tried} distorted streets among the first 40 images"
    );
    // Streets at this size are often too plain to be sure of: those keep the guess.
    assert!(
        4 * refined_count >= tried,
        "{refined_count} of {tried} refined"
    );
    assert!(
        after < 0.85 * before,
        "mean error {before:.4} -> {after:.4} over {tried} images"
    );
}

/// Smooth value noise: clouds, without edges.
fn clouds(w: u32, h: u32) -> RgbImage {
    let lattice = |i: i64, j: i64| (((i * 73_856_093) ^ (j * 19_349_663)) & 0xff) as f64;
    RgbImage::from_fn(w, h, |x, y| {
        let (u, v) = (f64::from(x) / 23.0, f64::from(y) / 23.0);
        let (i, j) = (u.floor() as i64, v.floor() as i64);
        let (a, b) = (u - u.floor(), v - v.floor());
        let (a, b) = (a * a * (3.0 - 2.0 * a), b * b * (3.0 - 2.0 * b));
        let top = lattice(i, j) * (1.0 - a) + lattice(i + 1, j) * a;
        let bottom = lattice(i, j + 1) * (1.0 - a) + lattice(i + 1, j + 1) * a;
        let g = (top * (1.0 - b) + bottom * b) as u8;
        brown_conrady::image::Rgb([g, g / 2 + 60, 255 - g])
    })
}

/// Discs of many sizes: strong edges, all curved.
fn discs(w: u32, h: u32) -> RgbImage {
    let mut image = RgbImage::from_pixel(w, h, brown_conrady::image::Rgb([40, 90, 40]));
    let mut state = 12345u64;
    let mut next = || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1);
        (state >> 33) as f64 / f64::from(1u32 << 31)
    };
    for _ in 0..60 {
        let (cx, cy, r) = (
            next() * f64::from(w),
            next() * f64::from(h),
            5.0 + next() * 60.0,
        );
        let shade = (60.0 + next() * 190.0) as u8;
        for y in 0..h {
            for x in 0..w {
                let (dx, dy) = (f64::from(x) - cx, f64::from(y) - cy);
                if dx * dx + dy * dy < r * r {
                    image.put_pixel(x, y, brown_conrady::image::Rgb([shade, shade, 200]));
                }
            }
        }
    }
    image
}

#[test]
fn images_without_straight_lines_keep_the_first_estimate() {
    let cat = brown_conrady::image::open(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/chelsea.png"),
    )
    .unwrap()
    .to_rgb8();
    for (name, scene) in [
        ("clouds", clouds(480, 300)),
        ("discs", discs(480, 300)),
        ("cat photo", cat),
    ] {
        let (w, h) = scene.dimensions();
        let size = ImageSize::new(w, h).unwrap();
        let pinhole = Camera::from_hfov(
            70.0,
            size,
            f64::from(w) / 2.0 - 3.0,
            f64::from(h) / 2.0 + 2.0,
        )
        .unwrap();
        let truth = with(
            &pinhole,
            Distortion {
                k1: -0.2,
                k2: 0.05,
                ..Distortion::NONE
            },
        );
        // The scene seen through the lens, then a first estimate that is a little off.
        // A wider source view, so that the image's own border (a straight line) stays
        // outside the photo.
        let k = *truth.intrinsics();
        let view = OutputCamera::new(Intrinsics {
            fx: 0.7 * k.fx,
            fy: 0.7 * k.fy,
            ..k
        });
        let (photo, _) = distort_image(&truth, &DynamicImage::ImageRgb8(scene), &view).unwrap();
        let first = with(
            &pinhole,
            Distortion {
                k1: -0.15,
                k2: 0.02,
                ..Distortion::NONE
            },
        );
        let refined = refine_image(&first, &photo, &RefineOptions::default()).unwrap();
        let (before, after) = (
            mean_error(&truth, &first, size),
            mean_error(&truth, &refined.camera, size),
        );
        assert!(
            refined.outcome != RefineOutcome::Refined && refined.camera == first,
            "{name}: {refined:?}, error {before:.4} -> {after:.4}"
        );
        assert!(refined.determined_parameters.is_empty());
    }
}

#[test]
fn tiny_and_gray_images_are_handled() {
    for (w, h) in [(1, 1), (2, 3), (7, 5), (1, 300), (300, 2)] {
        let size = ImageSize::new(w, h).unwrap();
        let camera = Camera::from_hfov(60.0, size, f64::from(w) / 2.0, f64::from(h) / 2.0).unwrap();
        let pixels: Vec<u8> = (0..w * h).map(|i| (i * 37 % 256) as u8).collect();
        let r = refine_u8(
            &camera,
            &pixels,
            w,
            h,
            w as usize,
            1,
            &RefineOptions::default(),
        )
        .unwrap();
        assert_eq!(r.outcome, RefineOutcome::TooFewLines, "{w}x{h}");
        assert_eq!(r.camera, camera);
    }
}

#[test]
fn bad_input_is_an_error() {
    let size = ImageSize::new(64, 48).unwrap();
    let camera = Camera::from_hfov(60.0, size, 31.5, 23.5).unwrap();
    let pixels = vec![128u8; 64 * 48 * 3];
    let options = RefineOptions::default();
    let refine = |pixels: &[u8], w, h, stride, channels, options: &RefineOptions| {
        refine_u8(&camera, pixels, w, h, stride, channels, options)
    };
    assert!(refine(&pixels, 64, 48, 64 * 3, 3, &options).is_ok());
    assert!(matches!(
        refine(&pixels, 0, 48, 64 * 3, 3, &options),
        Err(Error::InvalidArgument { .. })
    ));
    assert!(refine(&pixels[..100], 64, 48, 64 * 3, 3, &options).is_err());
    assert!(refine(&pixels, 64, 48, 64, 3, &options).is_err());
    assert!(refine(&pixels, 64, 48, 64 * 3, 2, &options).is_err());
    for bad in [
        RefineOptions {
            edge_sigma: f64::NAN,
            ..options
        },
        RefineOptions {
            edge_threshold: -1.0,
            ..options
        },
        RefineOptions {
            min_lines: 0,
            ..options
        },
        RefineOptions {
            min_line_length: f64::INFINITY,
            ..options
        },
        RefineOptions {
            prior_sigma: 0.0,
            ..options
        },
        RefineOptions {
            min_confidence: 2.0,
            ..options
        },
        RefineOptions {
            max_iterations: 0,
            ..options
        },
        RefineOptions {
            parameter_sigma: Some([0.1, 0.1, 0.1, 1e-3, f64::NAN, 10.0, 10.0]),
            ..options
        },
        RefineOptions {
            parameter_sigma: Some([0.1, 0.1, 0.0, 1e-3, 1e-3, 10.0, 10.0]),
            ..options
        },
    ] {
        assert!(
            matches!(
                refine(&pixels, 64, 48, 64 * 3, 3, &bad),
                Err(Error::InvalidArgument { .. })
            ),
            "{bad:?}"
        );
    }
    // A first estimate in whose domain the image does not lie.
    let folding = with(
        &camera,
        Distortion {
            k1: -3.0,
            ..Distortion::NONE
        },
    );
    assert!(!folding.image_in_domain(size));
    assert!(matches!(
        refine_u8(&folding, &pixels, 64, 48, 64 * 3, 3, &options),
        Err(Error::InvalidArgument {
            name: "initial",
            ..
        })
    ));
}

/// Four 640×480 chessboards at random poses through barrel lenses (corner displacement
/// 1.5-4.5 % of the width), with vignetting, noise, a 1-3 px dark frame and JPEG
/// compression, with their true cameras.
fn chessboard_photos() -> Vec<(DynamicImage, Camera<f64>)> {
    chessboard_photos_of(0..4)
}

/// [`chessboard_photos`] of other seeds.
fn chessboard_photos_of(seeds: core::ops::Range<u64>) -> Vec<(DynamicImage, Camera<f64>)> {
    chessboards_through(seeds, |i| 0.015 + 0.01 * i)
}

/// The share of the width board `seed` covers in [`chessboard_photos`], for `i = seed % 4`.
fn usual_coverage(i: f64) -> f64 {
    0.45 + 0.1 * i
}

/// Chessboard photos as [`chessboard_photos`] says, with board `seed`'s lens moving the
/// corner by `corner(seed % 4)` of the width.
fn chessboards_through(
    seeds: core::ops::Range<u64>,
    corner: impl Fn(f64) -> f64,
) -> Vec<(DynamicImage, Camera<f64>)> {
    chessboards_through_lenses(seeds, corner, |lens| lens, usual_coverage)
}

/// [`chessboards_through`], each barrel lens passed through `turn` first (to make it a
/// pincushion one, say), board `seed` across `coverage(seed % 4)` of the width.
fn chessboards_through_lenses(
    seeds: core::ops::Range<u64>,
    corner: impl Fn(f64) -> f64,
    turn: impl Fn(Camera<f64>) -> Camera<f64>,
    coverage: impl Fn(f64) -> f64,
) -> Vec<(DynamicImage, Camera<f64>)> {
    use brown_conrady::synth::{barrel_lens, PhotoArtifacts, View};
    let size = ImageSize::new(640, 480).unwrap();
    let wall = brown_conrady::image::open(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/chelsea.png"),
    )
    .unwrap()
    .to_rgb8();
    seeds
        .map(|seed| {
            let i = (seed % 4) as f64;
            let pinhole = Camera::from_hfov(55.0 + 10.0 * i, size, 321.0, 238.5).unwrap();
            let truth = turn(barrel_lens(&pinhole, size, corner(i), seed).unwrap());
            let board = View::chessboard(truth, size, coverage(i), wall.clone(), seed)
                .unwrap()
                .render()
                .unwrap();
            let photo = PhotoArtifacts::random(seed).apply(&board, seed).unwrap();
            (DynamicImage::ImageRgb8(photo), truth)
        })
        .collect()
}

/// The worst of the top, middle and bottom line maxima of the mean error map of the
/// refinements of `photos` from `first` (the paper's metric, a fraction of the width).
fn worst_line_after(
    photos: &[(DynamicImage, Camera<f64>)],
    first: impl Fn(&Camera<f64>) -> Camera<f64>,
) -> (f64, f64) {
    let size = ImageSize::new(640, 480).unwrap();
    let mut before = vec![0.0; size.pixel_count()];
    let mut after = vec![0.0; size.pixel_count()];
    let mut errors = vec![0.0; size.pixel_count()];
    for (photo, truth) in photos {
        let start = first(truth);
        let r = refine_image(&start, photo, &RefineOptions::default()).unwrap();
        error_map(truth, &start, size, &mut errors).unwrap();
        brown_conrady::metrics::accumulate(&mut before, &errors).unwrap();
        error_map(truth, &r.camera, size, &mut errors).unwrap();
        brown_conrady::metrics::accumulate(&mut after, &errors).unwrap();
    }
    let worst = |sum: &[f64]| {
        let mean: Vec<f64> = sum.iter().map(|s| s / photos.len() as f64).collect();
        let p = brown_conrady::metrics::line_profiles(&mean, size).unwrap();
        p.top.max.max(p.middle.max).max(p.bottom.max)
    };
    (worst(&before), worst(&after))
}

#[test]
fn chessboard_photos_with_a_dark_frame_keep_the_true_camera() {
    // The frame and the board's broken rows must not pull the true camera away (before the
    // frame was excluded and the rows joined, |k1| shrank by a third to two thirds on such
    // photos).
    let (_, worst) = worst_line_after(&chessboard_photos(), |truth| *truth);
    assert!(worst <= 3e-3, "worst line error {worst:.4} of the mean map");
}

/// A first estimate as the network gives on chessboard photos: focal length a fifth short,
/// principal point 12 px off, pincushion where the lens is barrel, and tangential terms
/// ten times a real lens's.
fn network_like(truth: &Camera<f64>) -> Camera<f64> {
    let k = truth.intrinsics();
    Camera::new(
        brown_conrady::Intrinsics {
            fx: 0.8 * k.fx,
            fy: 0.8 * k.fy,
            cx: k.cx + 12.0,
            cy: k.cy - 6.0,
        },
        brown_conrady::Distortion {
            k1: 0.05,
            k2: -0.01,
            k3: 0.0,
            p1: 0.03,
            p2: -0.02,
        },
    )
    .unwrap()
}

#[test]
fn tilted_boards_give_the_focal_length() {
    // Where the vanishing points of the board's rows and columns give the focal length, it
    // is within the 6 % that the estimate's own checks allow (the two halves of each line
    // family, the principal point moved by its uncertainty), far closer than the first
    // estimate's fifth; elsewhere the first estimate's stays. Two of these 16 boards are
    // tilted enough.
    let mut given = 0;
    for (photo, truth) in chessboard_photos_of(0..16) {
        let r = refine_image(&network_like(&truth), &photo, &RefineOptions::default()).unwrap();
        let error = r.camera.intrinsics().fx / truth.intrinsics().fx - 1.0;
        if r.determined_parameters.contains(&"fx") {
            given += 1;
            assert!(error.abs() < 0.06, "focal length {error:+.4} off");
        } else {
            assert!(
                (error + 0.2).abs() < 1e-9,
                "focal length moved without the lines"
            );
        }
    }
    assert!(given >= 1, "no board gave the focal length");
}

#[test]
fn a_first_estimate_that_bends_the_other_way_does_not_hold_the_lines_back() {
    // The lines must win over a network-like first estimate.
    let (before, after) = worst_line_after(&chessboard_photos(), network_like);
    assert!(
        after <= 5e-3 && after < 0.2 * before,
        "worst line error of the mean map {before:.4} -> {after:.4}"
    );
}

#[test]
fn pincushion_lenses_are_straightened_from_no_distortion_and_from_a_barrel_guess() {
    // Every choice of the refinement was made on barrel lenses; a long zoom's pincushion
    // (the corner moved inwards by 1.5-3 % of the width) must be read as well, from no
    // distortion and from a first estimate that bends the other way (a network's barrel).
    let pincushion = |lens: Camera<f64>| {
        let d = *lens.distortion();
        with(
            &lens,
            Distortion {
                k1: -d.k1,
                k2: -d.k2,
                k3: -d.k3,
                ..d
            },
        )
    };
    let photos =
        chessboards_through_lenses(12..16, |i| 0.015 + 0.005 * i, pincushion, usual_coverage);
    let zero = |truth: &Camera<f64>| with(truth, Distortion::NONE);
    let barrel = |truth: &Camera<f64>| {
        with(
            truth,
            Distortion {
                k1: -0.1,
                k2: 0.02,
                ..Distortion::NONE
            },
        )
    };
    for (name, first) in [
        (
            "no distortion",
            &zero as &dyn Fn(&Camera<f64>) -> Camera<f64>,
        ),
        ("a barrel guess", &barrel),
    ] {
        // 0.0191 -> 0.0015 from no distortion, 0.0749 -> 0.0029 from the barrel guess.
        let (before, after) = worst_line_after(&photos, first);
        assert!(
            after <= 5e-3 && after < 0.3 * before,
            "from {name}: worst line error of the mean map {before:.4} -> {after:.4}"
        );
    }
}

#[test]
fn strong_barrel_lenses_are_straightened_from_no_distortion() {
    // Webcam-like lenses (the corner moved by 5-6.5 % of the width) and a first estimate
    // with no distortion (the true focal length, the principal point at the centre): the
    // camera the lines vote for must not lose to the solution held near no distortion by
    // a prior centred there.
    let photos = chessboards_through(4..12, |i| 0.05 + 0.005 * i);
    let (before, after) = worst_line_after(&photos, |truth| {
        let k = truth.intrinsics();
        Camera::new(
            brown_conrady::Intrinsics {
                cx: 319.5,
                cy: 239.5,
                ..*k
            },
            Distortion::NONE,
        )
        .unwrap()
    });
    // 0.0449 -> 0.0026 here; 0.0055 when the solutions were judged under the prior
    // centred on the first estimate alone.
    assert!(
        after <= 4e-3,
        "worst line error of the mean map {before:.4} -> {after:.4}"
    );
}

/// The paper's figure for one image: the worst of the top, middle and bottom line maxima
/// of the error map of `estimate` against `truth`, a fraction of the width.
fn worst_line_of(truth: &Camera<f64>, estimate: &Camera<f64>, size: ImageSize) -> f64 {
    let mut errors = vec![0.0; size.pixel_count()];
    error_map(truth, estimate, size, &mut errors).unwrap();
    let p = brown_conrady::metrics::line_profiles(&errors, size).unwrap();
    p.top.max.max(p.middle.max).max(p.bottom.max)
}

/// A photograph of `tests/data` re-imaged through a barrel lens on a 1280×720 pinhole of
/// `hfov` degrees centred at `(cx, cy)` that moves the corners by `corner` of the width,
/// with camera artifacts: the image and its true camera.
fn reimaged(
    photo: &RgbImage,
    (hfov, cx, cy): (f64, f64, f64),
    corner: f64,
    view_seed: u64,
    seed: u64,
) -> (DynamicImage, Camera<f64>) {
    use brown_conrady::synth::{barrel_lens, PhotoArtifacts, View};
    let size = ImageSize::new(1280, 720).unwrap();
    let pinhole = Camera::from_hfov(hfov, size, cx, cy).unwrap();
    let truth = barrel_lens(&pinhole, size, corner, seed).unwrap();
    let view = View::photo(truth, size, photo.clone(), view_seed)
        .unwrap()
        .render()
        .unwrap();
    let image = PhotoArtifacts::random(seed).apply(&view, seed).unwrap();
    (DynamicImage::ImageRgb8(image), truth)
}

/// Six 1280×720 views of `photo` (view `i` through the pinhole and corner displacement
/// `lens(i)` gives, rendered with seed `view_seed + i`), each refined from no distortion
/// (its true camera's focal length, the principal point at the centre): the refinement,
/// and the paper's figure for the view before and after it.
fn six_views_from_no_distortion(
    photo: &RgbImage,
    view_seed: u64,
    lens: impl Fn(f64) -> ((f64, f64, f64), f64),
) -> Vec<(brown_conrady::refine::Refinement, f64, f64)> {
    let size = ImageSize::new(1280, 720).unwrap();
    (0..6u64)
        .map(|seed| {
            let (pinhole, corner) = lens(seed as f64);
            let (view, truth) = reimaged(photo, pinhole, corner, view_seed + seed, seed);
            let zero = Camera::new(
                Intrinsics {
                    cx: 639.5,
                    cy: 359.5,
                    ..*truth.intrinsics()
                },
                Distortion::NONE,
            )
            .unwrap();
            let refined = refine_image(&zero, &view, &RefineOptions::default()).unwrap();
            let (start, end) = (
                worst_line_of(&truth, &zero, size),
                worst_line_of(&truth, &refined.camera, size),
            );
            eprintln!(
                "view {seed}: {:?} conf {:.2} lines {} expected {:.4} {start:.4} -> {end:.4}",
                refined.outcome, refined.confidence, refined.evidence.lines, refined.expected_error
            );
            (refined, start, end)
        })
        .collect()
}

/// The median figures of views (an even number of them) before and after refinement.
fn median_errors(views: &[(brown_conrady::refine::Refinement, f64, f64)]) -> (f64, f64) {
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        0.5 * (v[v.len() / 2 - 1] + v[v.len() / 2])
    };
    (
        median(views.iter().map(|v| v.1).collect()),
        median(views.iter().map(|v| v.2).collect()),
    )
}

/// The largest ratio of actual to expected error over the refined views (0 when none is).
fn worst_refined_ratio(views: &[(brown_conrady::refine::Refinement, f64, f64)]) -> f64 {
    views
        .iter()
        .filter(|(refined, _, _)| refined.refined())
        .map(|(refined, _, end)| end / refined.expected_error)
        .fold(0.0, f64::max)
}

/// A photograph of `tests/data`.
fn test_photo(name: &str) -> RgbImage {
    brown_conrady::image::open(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data")
            .join(name),
    )
    .unwrap()
    .to_rgb8()
}

#[test]
fn bent_joints_of_a_real_wall_do_not_make_a_confident_camera() {
    // A real photograph of a brick wall, re-imaged through barrel lenses: its mortar
    // joints wander and bow by a pixel or two in the scene, so the lines cannot tell the
    // lens as well as a chessboard's would. Refined from the true camera, whatever moves
    // is error, and it must stay within twice the error the refinement expects (the
    // measure of models/README.md; before the lines' own bending was weighed, one of these
    // views came out at four times; with it, the 5 % domain margin and the wider joining,
    // eleven keep the truth and one is refined to 1.7 times, and without the weighing six
    // are refined, to 4.5 times at worst).
    let size = ImageSize::new(1280, 720).unwrap();
    let wall = test_photo("brick.png");
    let mut worst: f64 = 0.0;
    for seed in 0..12u64 {
        let i = (seed % 3) as f64;
        let pinhole = (50.0 + 15.0 * i, 645.0, 355.5);
        let (photo, truth) = reimaged(&wall, pinhole, 0.015 + 0.01 * i, 9000 + seed, seed);
        let refined = refine_image(&truth, &photo, &RefineOptions::default()).unwrap();
        let error = worst_line_of(&truth, &refined.camera, size);
        eprintln!(
            "view {seed}: {:?} conf {:.2} expected {:.4} actual {error:.4} lines {}",
            refined.outcome, refined.confidence, refined.expected_error, refined.evidence.lines
        );
        worst = worst.max(error / refined.expected_error);
    }
    assert!(
        worst <= 2.0,
        "an error of {worst:.2} times the expected one"
    );
}

#[test]
fn strong_barrel_lenses_are_reached_from_no_distortion() {
    // A real photograph of a bridge's cables, re-imaged through strong barrel lenses
    // (the corners moved by 4-5 % of the width) whose valid domain ends not far beyond the
    // image. Refined from no distortion (the true focal length, a centred principal
    // point), the lines must take a good part of the way to the lens. Once the refined
    // camera had to keep the first estimate's whole margin of valid domain (a quarter of
    // the width for a camera without distortion), which no such lens has: the median error
    // went from 0.038 to 0.036 then; to 0.024 with the 5 % margin, 0.021 with pieces joined
    // at 1.5 times the cutting tolerance (one of the six views stays).
    let views = six_views_from_no_distortion(&test_photo("bridge.jpg"), 7000, |seed| {
        ((55.0 + 6.0 * seed, 649.5, 357.5), 0.04 + 0.002 * seed)
    });
    let (before, after) = median_errors(&views);
    assert!(
        after <= 0.8 * before,
        "median worst line error {before:.4} -> {after:.4}"
    );
}

#[test]
fn the_gaps_between_planks_are_lines() {
    // A real photograph of a wooden pier (its own lens taken out, `tests/data/README.md`),
    // re-imaged through barrel lenses. Its longest straight lines are the dark gaps between
    // the planks, 2-4 px wide: thin ridges, which used to be dropped whole with the hair and
    // whiskers they look like. Kept when long and nearly straight, they take a view from no
    // distortion most of the way to the lens, and the refined views say how far they are
    // (2026-12-17: the median went from 0.0246 to 0.0133, five of six views refined, each
    // within 1.3 times its expected error; with the thin ridges dropped, to 0.0224, one
    // view refined).
    let views = six_views_from_no_distortion(&test_photo("pier.jpg"), 6000, |seed| {
        ((50.0 + 6.0 * seed, 642.5, 356.5), 0.02 + 0.003 * seed)
    });
    let worst_ratio = worst_refined_ratio(&views);
    let (before, after) = median_errors(&views);
    assert!(
        after <= 0.7 * before,
        "median worst line error {before:.4} -> {after:.4}"
    );
    assert!(
        worst_ratio <= 2.0,
        "a refined view at {worst_ratio:.2} times its expected error"
    );
}

#[test]
fn mortar_joints_that_wander_are_lines() {
    // A real photograph of a brick wall, enlarged two to three times by views through
    // barrel lenses: its mortar joints wander about straight by one to four pixels over
    // their length, so cut into pieces within the half-pixel tolerance that suits clean
    // edges, no joint stayed whole and every view ended `weak_evidence` or
    // `no_improvement` from no distortion, as the brick views of `refine_starts --set
    // photos` did from every start. Cut with tolerances widened by how much the joints
    // wander (`LineEvidence::edge_wobble_px`), the views must get most of the way to the
    // lens and say how far they are (2026-12-20: the median went from 0.0266 to 0.0053,
    // all six views refined, each within 0.65 times its expected error; five of six with
    // the stricter improvement rule of before, 0.97; with the tolerances of clean edges it
    // stayed at 0.0266, no view refined).
    let views = six_views_from_no_distortion(&test_photo("brick.png"), 9100, |seed| {
        ((50.0 + 6.0 * seed, 641.5, 358.5), 0.02 + 0.004 * seed)
    });
    let refined = views.iter().filter(|(r, _, _)| r.refined()).count();
    let worst_ratio = worst_refined_ratio(&views);
    let (before, after) = median_errors(&views);
    assert!(
        after <= 0.5 * before,
        "median worst line error {before:.4} -> {after:.4}"
    );
    assert!(refined >= 4, "{refined} of 6 views refined");
    assert!(
        worst_ratio <= 2.0,
        "a refined view at {worst_ratio:.2} times its expected error"
    );
    for (r, _, _) in &views {
        assert!(r.evidence.edge_wobble_px > 0.06, "{:?}", r.evidence);
    }
}

#[test]
fn small_chessboards_are_refined_and_say_how_far_they_are() {
    // Boards across a third of a 640×480 frame through strong barrel lenses (the corners
    // moved by 6-7.5 % of the width), refined from no distortion (the true focal length, a
    // centred principal point). Their lines are short and near the middle, where the lens
    // bends little, so they pin it down only loosely (confidence 0.15-0.3 on some): that
    // must still take the views most of the way, each saying how far it may be off.
    let photos = chessboards_through_lenses(0..8, |i| 0.06 + 0.005 * i, |lens| lens, |_| 0.3);
    let size = ImageSize::new(640, 480).unwrap();
    let (mut before, mut after) = (0.0, 0.0);
    for (photo, truth) in &photos {
        let k = truth.intrinsics();
        let start = Camera::new(
            brown_conrady::Intrinsics {
                cx: 319.5,
                cy: 239.5,
                ..*k
            },
            Distortion::NONE,
        )
        .unwrap();
        let r = refine_image(&start, photo, &RefineOptions::default()).unwrap();
        let (first, last) = (
            worst_line_of(truth, &start, size),
            worst_line_of(truth, &r.camera, size),
        );
        if r.refined() {
            assert!(
                last <= 2.0 * r.expected_error,
                "refined with confidence {:.2} to {last:.4}, expected {:.4}",
                r.confidence,
                r.expected_error
            );
        }
        before += first;
        after += last;
    }
    // 0.430 -> 0.145 of the summed worst line errors here (two views refined at
    // confidence 0.24 and 0.25, from 0.056 and 0.055 to 0.011 and 0.006); 0.239 with
    // the minimum confidence at 0.3, where they kept no distortion.
    assert!(
        after <= 0.45 * before,
        "summed worst line errors {before:.4} -> {after:.4}"
    );
}

#[test]
fn real_photographs_without_a_lens_of_their_own_keep_the_true_camera() {
    // The two views of a rectified stereo pair (a motorcycle in a garage: shelves, boxes,
    // a bench; `tests/data/README.md`), whose rig was calibrated and whose lens was taken
    // out by the rectification, so that the known lens is the only one a view shows: the
    // cleanest real-photograph test of the refinement we have. Its lines are short and
    // broken by clutter, and some are not straight in the scene (a loaded shelf sags).
    // Refined from the true camera, the views must stay within the 3e-3 (the
    // paper's figure of their mean error map), and any view the lines move must say how
    // far it may be: within twice its expected error.
    let size = ImageSize::new(1280, 720).unwrap();
    let photos = [
        test_photo("motorcycle-left.png"),
        test_photo("motorcycle-right.png"),
    ];
    let mut mean = brown_conrady::metrics::MeanMap::new(size);
    let mut errors = vec![0.0; size.pixel_count()];
    let mut worst_ratio: f64 = 0.0;
    for seed in 0..8u64 {
        let i = (seed % 4) as f64;
        let pinhole = (50.0 + 12.0 * i, 643.5, 356.5);
        let photo = &photos[(seed % 2) as usize];
        let (view, truth) = reimaged(photo, pinhole, 0.015 + 0.01 * i, 9300 + seed, seed);
        let refined = refine_image(&truth, &view, &RefineOptions::default()).unwrap();
        error_map(&truth, &refined.camera, size, &mut errors).unwrap();
        mean.add(&errors).unwrap();
        let error = brown_conrady::metrics::line_profiles(&errors, size)
            .unwrap()
            .worst();
        eprintln!(
            "view {seed}: {:?} conf {:.2} expected {:.4} actual {error:.4} lines {}",
            refined.outcome, refined.confidence, refined.expected_error, refined.evidence.lines
        );
        if refined.refined() {
            worst_ratio = worst_ratio.max(error / refined.expected_error);
        }
    }
    let worst = mean.line_profiles().unwrap().worst();
    assert!(worst <= 3e-3, "worst line error {worst:.4} of the mean map");
    assert!(
        worst_ratio <= 2.0,
        "a refined view at {worst_ratio:.2} times its expected error"
    );
}
