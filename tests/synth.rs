//! The synthetic-data generator: straight lines come out straight after undistortion with
//! the label, labels honour their ranges, and images are deterministic.

use brown_conrady::glam::{DVec2, Vec3};
use brown_conrady::image::{DynamicImage, RgbImage};
use brown_conrady::io::undistort_image;
use brown_conrady::maps::OutputCamera;
use brown_conrady::synth::real_lenses::{parse_profiles, LensProfile, LensfunModel};
use brown_conrady::synth::{
    corner_displacement, CameraRanges, City, CityLayout, DatasetConfig, Look, Pose, RenderOptions,
    Scene, Split,
};
use brown_conrady::{Camera, Distortion, ImageSize};

/// A plain dark building against a bright sky, seen level from the road.
fn known_scene() -> Scene {
    let layout = CityLayout {
        block_pitch: 50.0,
        road_half_width: 6.0,
        curb_height: 0.15,
        sidewalk_width: 2.0,
    };
    let city = City::with_buildings(
        layout,
        &[(Vec3::new(3.0, 15.0, 0.0), Vec3::new(40.0, 40.0, 8.0))],
    );
    let look = Look {
        sun: Vec3::new(0.3, -0.5, 0.8).normalize(),
        sun_color: Vec3::splat(1.0),
        ambient: Vec3::splat(0.6),
        horizon: Vec3::splat(0.8),
        zenith: Vec3::splat(0.8),
        fog_distance: 1e6,
        exposure: 1.0,
        texture_seed: 1,
    };
    let pose = Pose {
        position: Vec3::new(0.0, 0.0, 1.5),
        yaw_deg: 0.0,
        pitch_deg: 0.0,
        roll_deg: 0.0,
    };
    Scene { city, pose, look }
}

fn gray(image: &RgbImage, x: u32, y: u32) -> f64 {
    let p = image.get_pixel(x, y).0;
    (f64::from(p[0]) + f64::from(p[1]) + f64::from(p[2])) / 3.0
}

/// Where a run of samples crosses the level half-way between its two ends, by linear
/// interpolation at the first crossing.
fn crossing(samples: &[f64]) -> Option<f64> {
    let (a, b) = (samples[0], samples[samples.len() - 1]);
    let level = 0.5 * (a + b);
    if (a - b).abs() < 60.0 {
        return None;
    }
    samples.windows(2).enumerate().find_map(|(i, w)| {
        let (s0, s1) = (w[0] - level, w[1] - level);
        (s0 == 0.0 || s0.signum() != s1.signum()).then(|| i as f64 + s0 / (s0 - s1))
    })
}

/// Largest distance of the points to their least-squares line `v = a·u + b`.
fn line_fit_residual(points: &[DVec2]) -> f64 {
    let n = points.len() as f64;
    let mean = points.iter().fold(DVec2::ZERO, |s, p| s + *p) / n;
    let (mut suu, mut suv) = (0.0, 0.0);
    for p in points {
        let d = *p - mean;
        suu += d.x * d.x;
        suv += d.x * d.y;
    }
    let slope = suv / suu;
    let normal = DVec2::new(-slope, 1.0).normalize();
    points
        .iter()
        .map(|p| (*p - mean).dot(normal).abs())
        .fold(0.0, f64::max)
}

/// The roof edge (a horizontal scene line) and the near vertical corner of the building,
/// as edge points found along columns and rows.
fn edge_residuals(image: &RgbImage) -> (f64, f64, usize, usize) {
    // Roof edge: down each column from the sky into the wall.
    let roof: Vec<DVec2> = (215..300)
        .filter_map(|u| {
            let column: Vec<f64> = (10..90).map(|v| gray(image, u, v)).collect();
            crossing(&column).map(|v| DVec2::new(f64::from(u), 10.0 + v))
        })
        .collect();
    // The far corner (x = 3 m, y = 40 m; the silhouette's left edge below the slanted top
    // of the side wall): along each row from the sky into the wall; (v, u) so that the
    // fit is well conditioned.
    let corner: Vec<DVec2> = (96..116)
        .filter_map(|v| {
            let row: Vec<f64> = (150..240).map(|u| gray(image, u, v)).collect();
            crossing(&row).map(|u| DVec2::new(f64::from(v), 150.0 + u))
        })
        .collect();
    (
        line_fit_residual(&roof),
        line_fit_residual(&corner),
        roof.len(),
        corner.len(),
    )
}

#[test]
fn rendered_lines_are_straight_once_undistorted_with_the_label() {
    let size = ImageSize::new(320, 240).unwrap();
    let pinhole = Camera::<f64>::from_hfov(90.0, size, 161.3, 118.2).unwrap();
    let camera = pinhole
        .with_distortion(Distortion {
            k1: -0.28,
            k2: 0.06,
            k3: 0.0,
            p1: 0.002,
            p2: -0.001,
        })
        .unwrap();
    assert!(camera.image_in_domain(size));
    let options = RenderOptions {
        supersampling: 4,
        noise_sigma: 0.0,
        max_distance: 1000.0,
    };
    let distorted = known_scene()
        .render(&camera, size, &options, &[], 0)
        .unwrap();
    let undistorted = undistort_image(
        &camera,
        &DynamicImage::ImageRgb8(distorted.clone()),
        &OutputCamera::new(*camera.intrinsics()),
    )
    .unwrap()
    .to_rgb8();

    if std::env::var_os("BC_SAVE").is_some() {
        distorted.save("/tmp/known_d.png").unwrap();
        undistorted.save("/tmp/known_u.png").unwrap();
    }
    let (roof, corner, n_roof, n_corner) = edge_residuals(&undistorted);
    assert!(
        n_roof > 60 && n_corner > 15,
        "edges found: {n_roof}, {n_corner}"
    );
    assert!(
        roof <= 0.5 && corner <= 0.5,
        "residuals {roof} px, {corner} px"
    );

    // The same edges in the distorted image are visibly curved: the check can fail.
    let (roof_d, _, _, _) = edge_residuals(&distorted);
    assert!(roof_d > 1.0, "distorted roof residual {roof_d}");
}

#[test]
fn sampled_cameras_honour_their_ranges() {
    let size = ImageSize::new(480, 270).unwrap();
    let mut config = DatasetConfig::new(size, 11);
    config.cameras = CameraRanges {
        hfov_deg: [40.0, 120.0],
        principal_offset: 0.03,
        max_shift_fraction: 0.08,
        zero_distortion_share: 0.2,
        ..CameraRanges::default()
    };
    let budget = config.cameras.shift_budget(size);
    assert_eq!(budget.max_shift_px, 0.08 * 480.0);
    let mut zero = 0;
    let count = 300;
    for i in 0..count {
        let camera = config.camera_of(i).unwrap();
        let hfov = camera.hfov_deg(size.width());
        assert!((40.0 - 1e-9..=120.0 + 1e-9).contains(&hfov), "{hfov}");
        let k = camera.intrinsics();
        assert!((k.cx - 239.5).abs() <= 0.03 * 480.0 + 1e-9);
        assert!((k.cy - 134.5).abs() <= 0.03 * 270.0 + 1e-9);
        assert_eq!(k.fx, k.fy);
        assert!(camera.image_in_domain(size));
        let shift = (camera.distort_pixel(DVec2::ZERO) - DVec2::ZERO).length();
        assert!(shift <= budget.max_shift_px + 1e-6, "{shift}");
        if *camera.distortion() == Distortion::NONE {
            zero += 1;
        }
    }
    let share = f64::from(zero) / count as f64;
    assert!(
        (0.12..0.28).contains(&share),
        "zero-distortion share {share}"
    );
    // The draw is reproducible.
    assert_eq!(config.camera_of(5).unwrap(), config.camera_of(5).unwrap());
}

/// The repository's lensfun table.
fn real_lenses() -> &'static [LensProfile] {
    parse_profiles(include_str!("../training/lensfun.tsv"))
        .unwrap()
        .leak()
}

#[test]
fn every_lensfun_profile_converts_to_brown_conrady_closely() {
    let profiles = real_lenses();
    assert_eq!(profiles.len(), 5264);
    let lenses: std::collections::HashSet<_> = profiles.iter().map(|p| p.lens).collect();
    assert_eq!(lenses.len(), 1044);
    let mut ptlens = Vec::new();
    for p in profiles {
        assert!(
            p.crop_factor > 0.3 && p.crop_factor < 10.0 && p.focal_mm > 1.0,
            "{p:?}"
        );
        let fit = p.radial_fit().unwrap();
        assert!((fit.focal_scale - 1.0).abs() < 0.3, "{p:?} {fit:?}");
        match p.model {
            // Odd powers of the radius: Brown-Conrady cannot follow them exactly.
            LensfunModel::PtLens { .. } => ptlens.push(fit.max_error),
            // Even powers only: the same polynomial in other units.
            _ => assert!(fit.max_error < 1e-9, "{p:?} {fit:?}"),
        }
    }
    ptlens.sort_by(f64::total_cmp);
    let at = |q: f64| ptlens[(q * (ptlens.len() - 1) as f64) as usize];
    // In half-diagonals: 1e-3 is about 1 px of a 1920 × 1080 frame.
    assert!(at(0.5) < 5e-4, "median {}", at(0.5));
    assert!(at(0.99) < 5e-3, "99th percentile {}", at(0.99));
    assert!(at(1.0) < 2e-2, "worst {}", at(1.0));
}

#[test]
fn real_lens_cameras_look_like_real_lenses() {
    let size = ImageSize::new(1280, 720).unwrap();
    let mut config = DatasetConfig::new(size, 21);
    let paper = config;
    config.cameras.zero_distortion_share = 0.0;
    config.cameras.real_lens_share = 1.0;
    config.cameras.real_lenses = real_lenses();
    let sigma = config.cameras.tangential_sigma;
    let corner_shares = |config: &DatasetConfig| {
        let mut shares: Vec<f64> = (0..300)
            .map(|i| {
                let camera = config.camera_of(i).unwrap();
                assert!(camera.image_in_domain(size));
                let hfov = camera.hfov_deg(size.width());
                assert!((30.0 - 1e-9..=150.0 + 1e-9).contains(&hfov), "{hfov}");
                corner_displacement(&camera, size).unwrap() / 1280.0
            })
            .collect();
        shares.sort_by(f64::total_cmp);
        shares[shares.len() / 2]
    };
    for i in 0..300 {
        let d = *config.camera_of(i).unwrap().distortion();
        assert!(
            d.p1.abs() < 6.0 * sigma && d.p2.abs() < 6.0 * sigma,
            "{d:?}"
        );
    }
    // Real lenses move the corner by about 1.5 % of the width, the paper's sampler by 9 %.
    let (real, drawn) = (corner_shares(&config), corner_shares(&paper));
    assert!(
        (0.005..0.03).contains(&real),
        "real lenses: median corner shift {real}"
    );
    assert!(drawn > 0.05, "paper's sampler: median corner shift {drawn}");
    assert_eq!(config.camera_of(7).unwrap(), config.camera_of(7).unwrap());
    // A gain on the radial terms (a curriculum's strong first stage) moves the corners
    // further, and keeps every camera valid.
    let mut strong = config;
    strong.cameras.real_lens_gain = 3.0;
    let gained = corner_shares(&strong);
    assert!(
        gained > 2.0 * real,
        "gain 3: median corner shift {gained} against {real}"
    );
    strong.cameras.real_lens_gain = 0.0;
    assert!(strong.camera_of(0).is_err(), "a gain must be positive");
    config.cameras.real_lens_share = 1.5;
    assert!(config.camera_of(0).is_err());
    config.cameras.real_lens_share = 0.5;
    config.cameras.real_lenses = &[];
    assert!(config.camera_of(0).is_err(), "a share needs profiles");
}

#[test]
fn barrel_cameras_move_the_corner_as_asked_and_share_the_draws() {
    let size = ImageSize::new(1280, 720).unwrap();
    let mut config = DatasetConfig::new(size, 33);
    config.cameras.zero_distortion_share = 0.0;
    config.cameras.real_lens_share = 1.0;
    config.cameras.real_lenses = real_lenses();
    config.cameras.barrel_share = 1.0;
    config.cameras.barrel_corner = [0.02, 0.03];
    for i in 0..60 {
        let camera = config.camera_of(i).unwrap();
        assert!(camera.image_in_domain(size));
        let corner = corner_displacement(&camera, size).unwrap() / 1280.0;
        // The lens's bisection stops just below the displacement asked for.
        assert!((0.0199..0.03).contains(&corner), "{i}: {corner}");
        assert!(camera.distortion().k1 < 0.0, "barrel");
    }
    // Half barrel cameras, half real lenses (whose median is 1.5 % of the width).
    config.cameras.barrel_share = 0.5;
    config.cameras.barrel_corner = [0.06, 0.07];
    let strong = (0..200)
        .filter(|&i| {
            corner_displacement(&config.camera_of(i).unwrap(), size).unwrap() > 0.059 * 1280.0
        })
        .count();
    assert!(
        (70..130).contains(&strong),
        "{strong} of 200 barrel cameras"
    );
    config.cameras.barrel_share = 1.5;
    assert!(config.camera_of(0).is_err());
    config.cameras.barrel_share = 0.5;
    config.cameras.barrel_corner = [0.03, 0.02];
    assert!(config.camera_of(0).is_err(), "an empty corner range");
}

/// A 120×90 test photo: red and green ramps, blue 200 everywhere.
fn ramp_photo() -> RgbImage {
    RgbImage::from_fn(120, 90, |x, y| {
        brown_conrady::image::Rgb([(x * 2) as u8, (y * 2) as u8, 200])
    })
}

#[test]
fn photo_views_and_artifacts_are_drawn_as_configured() {
    let size = ImageSize::new(96, 54).unwrap();
    let photo = ramp_photo();
    let mut config = DatasetConfig::new(size, 5);
    let street = config.sample(3, &[]).unwrap();
    config.photo_share = 1.0;
    config.artifact_share = 1.0;
    assert!(config.sample(3, &[]).is_err(), "a photo share needs photos");
    let photos = [photo];
    let framed = config.sample_with_photos(3, &[], &photos).unwrap();
    assert_eq!(
        framed.camera, street.camera,
        "the camera does not depend on the scene"
    );
    assert!(framed.image != street.image);
    // A 1-3 px frame of level 0-20 (noise and JPEG aside) at every corner.
    for (x, y) in [(0, 0), (95, 0), (0, 53), (95, 53)] {
        let p = framed.image.get_pixel(x, y).0;
        assert!(p.iter().all(|&v| v < 60), "{p:?} at ({x}, {y})");
    }
    let again = config.sample_with_photos(3, &[], &photos).unwrap();
    assert!(again.image == framed.image, "deterministic");
    // Without artifacts the centre shows the photo: its blue is 200 everywhere.
    config.artifact_share = 0.0;
    let plain = config.sample_with_photos(3, &[], &photos).unwrap();
    let centre = plain.image.get_pixel(48, 27).0;
    assert!(centre[2].abs_diff(200) <= 6, "{centre:?}");
    config.artifact_share = 1.5;
    assert!(config.sample_with_photos(3, &[], &photos).is_err());
}

#[test]
fn chessboard_views_are_drawn_as_configured() {
    let size = ImageSize::new(160, 120).unwrap();
    let wall = ramp_photo();
    let mut config = DatasetConfig::new(size, 9);
    config.blur_share = 0.0;
    let street = config.sample(2, &[]).unwrap();
    config.board_share = 1.0;
    assert!(config.sample(2, &[]).is_err(), "a board share needs photos");
    let walls = [wall];
    let board = config.sample_with_photos(2, &[], &walls).unwrap();
    assert_eq!(
        board.camera, street.camera,
        "the camera does not depend on the scene"
    );
    let again = config.sample_with_photos(2, &[], &walls).unwrap();
    assert!(again.image == board.image, "deterministic");
    // The board's squares are black and white, grey (R = G = B); the wall never is
    // (its blue is 200, its red and green below 240 and different from each other
    // almost everywhere), and streets have no such large patches of both.
    let grey = |lo: u8, hi: u8| {
        board
            .image
            .pixels()
            .filter(|p| {
                let [r, g, b] = p.0;
                r.abs_diff(g) < 8 && g.abs_diff(b) < 8 && (lo..=hi).contains(&r)
            })
            .count()
    };
    let (dark, light) = (grey(0, 60), grey(190, 255));
    let pixels = size.pixel_count();
    assert!(
        dark > pixels / 50 && light > pixels / 50,
        "dark {dark}, light {light} of {pixels}"
    );
    // A photo share does not take the boards' images.
    config.photo_share = 1.0;
    let still = config.sample_with_photos(2, &[], &walls).unwrap();
    assert!(still.image == board.image);
    config.board_share = -0.1;
    assert!(config.sample_with_photos(2, &[], &walls).is_err());
}

#[test]
fn splits_are_seventy_fifteen_fifteen() {
    let config = DatasetConfig::new(ImageSize::new(64, 48).unwrap(), 3);
    let mut counts = [0u32; 3];
    for i in 0..4000 {
        counts[match config.split_of(i) {
            Split::Train => 0,
            Split::Val => 1,
            Split::Test => 2,
        }] += 1;
    }
    let share = |n: u32| f64::from(n) / 4000.0;
    assert!((share(counts[0]) - 0.70).abs() < 0.03, "{counts:?}");
    assert!((share(counts[1]) - 0.15).abs() < 0.03, "{counts:?}");
    assert!((share(counts[2]) - 0.15).abs() < 0.03, "{counts:?}");
}

#[test]
fn images_are_a_function_of_seed_and_index() {
    let config = DatasetConfig::new(ImageSize::new(80, 60).unwrap(), 21);
    let a = config.sample(4, &[]).unwrap();
    let b = config.sample(4, &[]).unwrap();
    assert_eq!(a.image, b.image);
    assert_eq!(a.camera, b.camera);
    let other_index = config.sample(5, &[]).unwrap();
    assert_ne!(a.image, other_index.image);
    let other_seed = DatasetConfig { seed: 22, ..config }.sample(4, &[]).unwrap();
    assert_ne!(a.image, other_seed.image);
}

#[test]
fn photo_textures_change_the_facades() {
    let config = DatasetConfig::new(ImageSize::new(120, 80).unwrap(), 5);
    let photo = RgbImage::from_fn(32, 32, |x, y| {
        brown_conrady::image::Rgb([(x * 8) as u8, (y * 8) as u8, 128])
    });
    let differs = (0..6).any(|i| {
        config.sample(i, &[]).unwrap().image
            != config
                .sample(i, std::slice::from_ref(&photo))
                .unwrap()
                .image
    });
    assert!(differs);
}

#[test]
fn bad_render_options_are_errors() {
    let size = ImageSize::new(32, 24).unwrap();
    let camera = Camera::<f64>::from_hfov(60.0, size, 15.5, 11.5).unwrap();
    let scene = Scene::from_seed(1);
    for options in [
        RenderOptions {
            supersampling: 0,
            ..RenderOptions::default()
        },
        RenderOptions {
            noise_sigma: f32::NAN,
            ..RenderOptions::default()
        },
        RenderOptions {
            noise_sigma: -1.0,
            ..RenderOptions::default()
        },
        RenderOptions {
            max_distance: 0.0,
            ..RenderOptions::default()
        },
    ] {
        assert!(
            scene.render(&camera, size, &options, &[], 0).is_err(),
            "{options:?}"
        );
    }
    // A camera that folds inside the image cannot be rendered silently.
    let folding = camera
        .with_distortion(Distortion {
            k1: -2.0,
            ..Distortion::NONE
        })
        .unwrap();
    assert!(!folding.image_in_domain(size));
    assert!(scene
        .render(&folding, size, &RenderOptions::default(), &[], 0)
        .is_err());
    let mut config = DatasetConfig::new(size, 1);
    config.cameras.hfov_deg = [100.0, 10.0];
    assert!(config.sample(0, &[]).is_err());
}
