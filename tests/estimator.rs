//! The ONNX estimator: tract agrees with PyTorch on the exported models, bad files and
//! bad images are clear errors, and the shipped model beats a constant guess on held-out
//! synthetic images.
#![cfg(feature = "onnx")]

use brown_conrady::estimator::{preprocess, Estimator, SHIPPED_MODEL};
use brown_conrady::metrics::{accumulate, error_map, line_profiles};
use brown_conrady::refine::RefineOptions;
use brown_conrady::synth::real_lenses::parse_profiles;
use brown_conrady::synth::{DatasetConfig, Split};
use brown_conrady::{Camera, Distortion, Error, ImageSize};

fn models_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/models")
}

/// The fixed input of `training/train.py::check_input`.
fn check_input(width: u32, height: u32) -> Vec<f32> {
    (0..height)
        .flat_map(|y| (0..width).map(move |x| ((x * 7 + y * 13) % 256) as f32 / 255.0))
        .collect()
}

/// PyTorch's `key` output (`output`, or `sigma` where the model has one) of a check file.
fn pytorch_output(check_json: &std::path::Path, key: &str) -> Option<Vec<f32>> {
    let text = std::fs::read_to_string(check_json).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    Some(
        v.get(key)?
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap() as f32)
            .collect(),
    )
}

fn assert_agrees_with_pytorch(estimator: &Estimator, check_json: &std::path::Path) {
    let info = estimator.info();
    let input = check_input(info.input_width, info.input_height);
    let (got, got_sigma) = estimator
        .run_network_with_sigma(&input, [0.25, 0.25])
        .unwrap();
    let want = pytorch_output(check_json, "output").unwrap();
    assert_eq!(want.len(), 8);
    for (g, w) in got.iter().zip(&want) {
        assert!((g - w).abs() <= 1e-4, "tract {got:?} vs torch {want:?}");
    }
    let want_sigma = pytorch_output(check_json, "sigma");
    assert_eq!(got_sigma.is_some(), want_sigma.is_some());
    assert_eq!(info.uncertainty, want_sigma.is_some());
    if let (Some(got), Some(want)) = (got_sigma, want_sigma) {
        for (g, w) in got.iter().zip(&want) {
            assert!(
                (g - w).abs() <= 1e-4 * w.abs().max(1.0),
                "sigma {got:?} vs {want:?}"
            );
        }
    }
}

#[test]
fn a_model_with_uncertainty_reports_sigma_in_the_parameters_units() {
    let estimator = Estimator::from_path(models_dir().join("tiny-sigma.onnx")).unwrap();
    let info = estimator.info().clone();
    assert!(info.uncertainty && info.letterbox);
    assert_agrees_with_pytorch(&estimator, &models_dir().join("tiny-sigma.check.json"));
    // A 4:3 photo through the letterbox: the sigma output times the metadata's scale.
    let (w, h) = (64u32, 48u32);
    let photo: Vec<u8> = (0..w * h).map(|i| (i * 37 % 251) as u8).collect();
    let estimate = estimator.estimate_u8(&photo, w, h, w as usize, 1).unwrap();
    let size = ImageSize::new(w, h).unwrap();
    let input = preprocess(&photo, size, w as usize, 1, &info).unwrap();
    let s = info.size_scale;
    let (_, raw) = estimator
        .run_network_with_sigma(&input, [w as f32 / s[0], h as f32 / s[1]])
        .unwrap();
    let sigma = estimate.sigma.unwrap();
    for i in 0..8 {
        let want = f64::from(raw.unwrap()[i]) * info.normalization.scale[i];
        assert!(
            (sigma[i] - want).abs() <= 1e-12 * want.abs().max(1.0),
            "{sigma:?}"
        );
        assert!(sigma[i] > 0.0);
    }
    // The shipped model (without the output) says so.
    assert!(Estimator::shipped().unwrap().info().uncertainty == shipped_check_has_sigma());
}

/// Whether the shipped model's check file has a `sigma` output.
fn shipped_check_has_sigma() -> bool {
    let check =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/dbc-compact.check.json");
    pytorch_output(&check, "sigma").is_some()
}

#[test]
fn tract_agrees_with_pytorch_on_the_tiny_model() {
    let estimator = Estimator::from_path(models_dir().join("tiny.onnx")).unwrap();
    assert_eq!(
        (estimator.info().input_width, estimator.info().input_height),
        (32, 18)
    );
    assert_eq!(estimator.info().backbone.as_deref(), Some("tiny"));
    assert_agrees_with_pytorch(&estimator, &models_dir().join("tiny.check.json"));
}

#[test]
fn tract_agrees_with_pytorch_on_the_shipped_model() {
    let estimator = Estimator::shipped().unwrap();
    let check =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/dbc-compact.check.json");
    assert_agrees_with_pytorch(&estimator, &check);
}

fn model_error(bytes: &[u8]) -> &'static str {
    match Estimator::from_bytes(bytes) {
        Err(Error::InvalidModel { reason }) => reason,
        other => panic!("expected InvalidModel, got {other:?}"),
    }
}

#[test]
fn broken_model_files_are_clear_errors() {
    let tiny = std::fs::read(models_dir().join("tiny.onnx")).unwrap();
    assert!(model_error(&tiny[..tiny.len() / 2]).contains("truncated"));
    assert!(model_error(b"definitely not a protobuf \xff\xff\xff").contains("ONNX"));
    assert!(model_error(&[]).contains("metadata") || model_error(&[]).contains("ONNX"));
    let read = |name: &str| std::fs::read(models_dir().join(name)).unwrap();
    assert!(model_error(&read("missing-mean.onnx")).contains("target_mean"));
    assert!(model_error(&read("five-outputs.onnx")).contains("[1, 8]"));
    assert!(model_error(&read("wrong-input-size.onnx")).contains("inputs"));
    assert!(matches!(
        Estimator::from_path("/nonexistent/model.onnx"),
        Err(Error::InvalidArgument {
            name: "model_path",
            ..
        })
    ));
}

#[test]
fn bad_images_are_errors() {
    let estimator = Estimator::from_path(models_dir().join("tiny.onnx")).unwrap();
    let pixels = vec![100u8; 64 * 48 * 3];
    assert!(estimator.estimate_u8(&pixels, 64, 48, 64 * 3, 2).is_err());
    assert!(estimator.estimate_u8(&pixels, 64, 48, 10, 3).is_err());
    assert!(estimator.estimate_u8(&pixels, 64, 49, 64 * 3, 3).is_err());
    assert!(estimator.estimate_u8(&pixels, 0, 48, 64 * 3, 3).is_err());
    assert!(estimator.run_network(&[0.0; 5], [0.1, 0.1]).is_err());
    assert!(estimator
        .run_network(&vec![f32::NAN; 32 * 18], [0.1, 0.1])
        .is_err());
    // A valid call works, with every layout giving the same answer for a gray photo.
    let rgb = estimator.estimate_u8(&pixels, 64, 48, 64 * 3, 3).unwrap();
    let gray = estimator
        .estimate_u8(&vec![100u8; 64 * 48], 64, 48, 64, 1)
        .unwrap();
    let rgba = estimator
        .estimate_u8(&vec![100u8; 70 * 48 * 4], 64, 48, 70 * 4, 4)
        .unwrap();
    assert_eq!(rgb, gray);
    assert_eq!(rgb, rgba);
    assert_eq!(rgb.size, ImageSize::new(64, 48).unwrap());
}

#[test]
fn preprocessing_is_luma_and_area_average() {
    let estimator = Estimator::from_path(models_dir().join("tiny.onnx")).unwrap();
    let info = estimator.info();
    let size = ImageSize::new(64, 36).unwrap();
    // Two-by-two blocks of a checkerboard average to mid-gray at half size: 127.5, which
    // PIL's 8-bit passes round to 128.
    let pixels: Vec<u8> = (0..36)
        .flat_map(|y| (0..64).map(move |x| if (x + y) % 2 == 0 { 255 } else { 0 }))
        .collect();
    let out = preprocess(&pixels, size, 64, 1, info).unwrap();
    assert_eq!(out.len(), 32 * 18);
    assert!(
        out.iter().all(|v| (v * 255.0 - 128.0).abs() < 1e-4),
        "{:?}",
        &out[..4]
    );
    // Pure red is PIL's luma 76.
    let red: Vec<u8> = (0..64 * 36).flat_map(|_| [255, 0, 0]).collect();
    let out = preprocess(&red, size, 64 * 3, 3, info).unwrap();
    assert!(out.iter().all(|v| (v * 255.0 - 76.0).abs() < 1e-3));
}

#[test]
fn preprocessing_matches_pil_at_a_fractional_scale() {
    // What training/train.py feeds the network, from PIL (tests/data/pil_box_32x18.json):
    // a 100 × 45 RGB image to 32 × 18, a scale of 3.125 × 2.5.
    let text = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/pil_box_32x18.json"),
    )
    .unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let want: Vec<f64> = v["levels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| l.as_f64().unwrap())
        .collect();
    let (w, h) = (100u32, 45u32);
    let rgb: Vec<u8> = (0..h)
        .flat_map(|y| {
            (0..w).flat_map(move |x| {
                let checker = (x / 5 + y / 3) % 2 == 1;
                [
                    ((x * 7 + y * 13) % 256) as u8,
                    ((x * x + 3 * y) % 256) as u8,
                    if checker { 255 } else { 0 },
                ]
            })
        })
        .collect();
    let estimator = Estimator::from_path(models_dir().join("tiny.onnx")).unwrap();
    let got = preprocess(
        &rgb,
        ImageSize::new(w, h).unwrap(),
        w as usize * 3,
        3,
        estimator.info(),
    )
    .unwrap();
    assert_eq!(got.len(), want.len());
    // PIL rounds in fixed point: a tie may land one level the other way.
    let off: Vec<f64> = got
        .iter()
        .zip(&want)
        .map(|(g, w)| (f64::from(*g) * 255.0 - w).abs())
        .collect();
    assert!(off.iter().all(|d| *d <= 1.0 + 1e-3), "{off:?}");
    assert!(off.iter().filter(|d| **d > 1e-3).count() <= 6, "{off:?}");
}

#[test]
fn one_estimator_serves_many_threads() {
    fn assert_send_sync<T: Send + Sync>() {}
    assert_send_sync::<Estimator>();
    let estimator = Estimator::from_bytes(SHIPPED_MODEL).unwrap();
    let pixels: Vec<u8> = (0..96 * 54 * 3).map(|i| (i * 31 % 251) as u8).collect();
    let alone = estimator.estimate_u8(&pixels, 96, 54, 96 * 3, 3).unwrap();
    std::thread::scope(|s| {
        let handles: Vec<_> = (0..3)
            .map(|_| s.spawn(|| estimator.estimate_u8(&pixels, 96, 54, 96 * 3, 3).unwrap()))
            .collect();
        for h in handles {
            assert_eq!(h.join().unwrap(), alone);
        }
    });
}

#[test]
fn the_shipped_model_beats_no_correction_on_held_out_real_lens_streets() {
    // Test-split streets of a seed the model never saw, through cameras of its recipe
    // (training/reproduce.sh: real lenses for all distorted cameras, H-FOV 40-120°),
    // at a training size. The paper's Table 2 figure: the worst row maximum of the mean
    // error map, against leaving the image as it is (no distortion).
    let estimator = Estimator::shipped().unwrap();
    let size = ImageSize::new(320, 180).unwrap();
    let mut config = DatasetConfig::new(size, 99);
    config.cameras.real_lens_share = 1.0;
    config.cameras.hfov_deg = [40.0, 120.0];
    config.cameras.real_lenses = parse_profiles(include_str!("../training/lensfun.tsv"))
        .unwrap()
        .leak();
    let test: Vec<u64> = (0..400)
        .filter(|&i| config.split_of(i) == Split::Test)
        .take(40)
        .collect();
    let mut model_sum = vec![0.0; size.pixel_count()];
    let mut none_sum = vec![0.0; size.pixel_count()];
    let mut errors = vec![0.0; size.pixel_count()];
    for &i in &test {
        let sample = config.sample(i, &[]).unwrap();
        let estimate = estimator
            .estimate_u8(sample.image.as_raw(), 320, 180, 320 * 3, 3)
            .unwrap();
        error_map(&sample.camera, &estimate.camera, size, &mut errors).unwrap();
        accumulate(&mut model_sum, &errors).unwrap();
        let none = Camera::new(*estimate.camera.intrinsics(), Distortion::NONE).unwrap();
        error_map(&sample.camera, &none, size, &mut errors).unwrap();
        accumulate(&mut none_sum, &errors).unwrap();
    }
    let worst = |sum: &[f64]| {
        let mean: Vec<f64> = sum.iter().map(|v| v / test.len() as f64).collect();
        let p = line_profiles(&mean, size).unwrap();
        p.top.max.max(p.middle.max).max(p.bottom.max)
    };
    let (model, none) = (worst(&model_sum), worst(&none_sum));
    assert!(
        model < 0.9 * none,
        "model {model:.4} vs no correction {none:.4}"
    );
}

#[test]
fn refinement_lowers_the_line_error_of_the_network_on_generated_streets() {
    // The paper's Table 2 metric (the rows of the mean error map) over test-split streets
    // of an unseen seed, network alone against network plus plumb-line refinement. The
    // cameras are the paper's sampler's, with tangential terms no real lens has.
    let estimator = Estimator::shipped().unwrap();
    let size = ImageSize::new(640, 360).unwrap();
    let config = DatasetConfig::new(size, 99);
    let test: Vec<u64> = (0..400)
        .filter(|&i| config.split_of(i) == Split::Test)
        .take(24)
        .collect();
    let mut network_sum = vec![0.0; size.pixel_count()];
    let mut refined_sum = vec![0.0; size.pixel_count()];
    let mut errors = vec![0.0; size.pixel_count()];
    let mut refined = 0;
    for &i in &test {
        let sample = config.sample(i, &[]).unwrap();
        let r = estimator
            .estimate_refined_u8(
                sample.image.as_raw(),
                640,
                360,
                640 * 3,
                3,
                &RefineOptions {
                    real_lens_prior: false,
                    ..RefineOptions::default()
                },
            )
            .unwrap();
        refined += usize::from(r.refinement.refined());
        error_map(&sample.camera, &r.network.camera, size, &mut errors).unwrap();
        accumulate(&mut network_sum, &errors).unwrap();
        error_map(&sample.camera, r.camera(), size, &mut errors).unwrap();
        accumulate(&mut refined_sum, &errors).unwrap();
    }
    // The largest of the three rows' maxima, and the mean of the whole mean map.
    let table2 = |sum: &[f64]| {
        let mean: Vec<f64> = sum.iter().map(|s| s / test.len() as f64).collect();
        let p = line_profiles(&mean, size).unwrap();
        let overall = mean.iter().sum::<f64>() / mean.len() as f64;
        (p.top.max.max(p.middle.max).max(p.bottom.max), overall)
    };
    let (network, with_lines) = (table2(&network_sum), table2(&refined_sum));
    assert!(refined > 0, "no image refined");
    assert!(
        with_lines.0 < network.0 && with_lines.1 < network.1,
        "worst row, mean: network {network:?}, refined {with_lines:?}"
    );
}

#[test]
fn tract_agrees_with_pytorch_on_the_shipped_lens_head() {
    // The fixed input of training/train_head.py::check_input.
    let estimator = Estimator::shipped().unwrap();
    assert!(estimator.has_lens_head());
    let params = core::array::from_fn(|i| 0.1 * i as f32 - 0.3);
    let sigma = core::array::from_fn(|i| 0.5 + 0.1 * i as f32);
    let lens = core::array::from_fn(|i| ((i * 7) % 11) as f32 / 10.0 - 0.5);
    let got = estimator
        .run_lens_head(params, sigma, [2.0 / 3.0; 2], lens)
        .unwrap()
        .unwrap();
    let check =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/dbc-lens-head.check.json");
    for (got, key) in [
        (&got.params[..], "output"),
        (&got.sigma[..], "sigma"),
        (&got.profile_sigma[..], "profile_sigma"),
    ] {
        let want = pytorch_output(&check, key).unwrap();
        assert_eq!(want.len(), got.len());
        for (g, w) in got.iter().zip(&want) {
            assert!(
                (g - w).abs() <= 1e-4 * w.abs().max(1.0),
                "{key}: tract {got:?} vs torch {want:?}"
            );
        }
    }
    // Without a head there is nothing to run; a value that is not finite is an error.
    let plain = Estimator::from_bytes(SHIPPED_MODEL).unwrap();
    assert!(!plain.has_lens_head());
    assert_eq!(plain.run_lens_head(params, sigma, [0.5; 2], lens), Ok(None));
    let mut bad = lens;
    bad[3] = f32::NAN;
    assert!(matches!(
        estimator.run_lens_head(params, sigma, [0.5; 2], bad),
        Err(Error::InvalidArgument { .. })
    ));
}

#[test]
fn a_lens_head_fits_only_the_model_it_was_made_for() {
    let head = brown_conrady::estimator::SHIPPED_HEAD;
    for model in ["tiny-sigma.onnx", "tiny.onnx"] {
        let other = Estimator::from_path(models_dir().join(model)).unwrap();
        assert!(
            matches!(other.with_lens_head(head), Err(Error::InvalidModel { .. })),
            "{model}"
        );
    }
    let base = || Estimator::from_bytes(SHIPPED_MODEL).unwrap();
    assert!(matches!(
        base().with_lens_head(&head[..head.len() / 2]),
        Err(Error::InvalidModel { .. })
    ));
    assert!(matches!(
        base().with_lens_head(b"not onnx"),
        Err(Error::InvalidModel { .. })
    ));
}

#[test]
fn the_lens_head_reads_the_lens_the_network_misses() {
    // Test-split streets of a seed neither the network nor the head saw, through real
    // lenses, at a photo's size: the corner displacement of each estimate against the
    // truth's, with the head and without it.
    let with_head = Estimator::shipped().unwrap();
    let without = Estimator::from_bytes(SHIPPED_MODEL).unwrap();
    let size = ImageSize::new(640, 480).unwrap();
    let mut config = DatasetConfig::new(size, 98);
    config.cameras.real_lens_share = 1.0;
    config.cameras.hfov_deg = [40.0, 120.0];
    config.cameras.real_lenses = parse_profiles(include_str!("../training/lensfun.tsv"))
        .unwrap()
        .leak();
    let corner = |camera: &Camera<f64>| {
        brown_conrady::synth::corner_displacement(camera, size).unwrap() / 640.0
    };
    let (mut head_error, mut network_error, mut count) = (0.0, 0.0, 0);
    for i in (0..400)
        .filter(|&i| config.split_of(i) == Split::Test)
        .take(24)
    {
        let sample = config.sample(i, &[]).unwrap();
        let pixels = sample.image.as_raw();
        let head = with_head.estimate_u8(pixels, 640, 480, 640 * 3, 3).unwrap();
        let network = without.estimate_u8(pixels, 640, 480, 640 * 3, 3).unwrap();
        assert!(head.lens.is_some() && network.lens.is_none());
        assert!(head.expected_error.is_some_and(|e| e > 0.0) && network.expected_error.is_none());
        let truth = corner(&sample.camera);
        head_error += (corner(&head.camera) - truth).abs();
        network_error += (corner(&network.camera) - truth).abs();
        count += 1;
    }
    let (head, network) = (head_error / count as f64, network_error / count as f64);
    assert!(
        head < 0.7 * network,
        "mean corner error: with the head {head:.4}, network alone {network:.4}"
    );
}
