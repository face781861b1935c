//! The example programs run and keep their command-line contracts (`cargo test` builds them
//! next to the test binaries).

use std::path::PathBuf;
use std::process::Command;

/// Runs `command`, fails the test with its stderr unless it succeeds, and returns its output.
fn succeeds(command: &mut Command) -> std::process::Output {
    let out = command.output().expect("runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn example(name: &str) -> PathBuf {
    let exe = std::env::current_exe().expect("test executable");
    let dir = exe
        .parent()
        .and_then(|deps| deps.parent())
        .expect("target/<profile>");
    let path = dir.join("examples").join(name);
    assert!(
        path.exists(),
        "{} is missing: cargo test builds the examples",
        path.display()
    );
    path
}

#[test]
fn quickstart_prints_the_camera_ranges_and_round_trips() {
    let out = succeeds(Command::new(example("quickstart")).args(["--hfov", "70", "--seed", "3"]));
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("fold radius") && text.contains("K1: [") && text.contains("residual"),
        "{text}"
    );
    let bad = Command::new(example("quickstart"))
        .args(["--hfov", "200"])
        .output()
        .expect("runs");
    assert!(!bad.status.success() && String::from_utf8_lossy(&bad.stderr).contains("hfov_deg"));
}

#[test]
fn error_map_prints_the_json_keys_and_writes_a_png() {
    let dir = std::env::temp_dir().join(format!("bc-error-map-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let truth = dir.join("t.json");
    let estimate = dir.join("e.json");
    std::fs::write(&truth, r#"{"width": 96, "height": 64, "fx": 80, "fy": 80, "cx": 47.5, "cy": 31.5, "k1": -0.2, "k2": 0.03, "k3": 0, "p1": 0.001, "p2": 0}"#).unwrap();
    std::fs::write(
        &estimate,
        r#"{"width": 96, "height": 64, "fx": 82, "fy": 82, "cx": 48, "cy": 31, "k1": -0.15}"#,
    )
    .unwrap();
    let png = dir.join("map.png");
    let out = succeeds(
        Command::new(example("error_map"))
            .arg("--truth")
            .arg(&truth)
            .arg("--estimate")
            .arg(&estimate)
            .arg("--json")
            .arg("--png")
            .arg(&png),
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    for key in ["top", "middle", "bottom"] {
        let r = v[key].as_array().expect(key);
        assert!(
            r.len() == 2 && r[0].as_f64().unwrap() <= r[1].as_f64().unwrap(),
            "{key}: {r:?}"
        );
    }
    assert_eq!(v["invalid_fraction"].as_f64(), Some(0.0));
    let img = brown_conrady::image::open(&png).expect("a PNG");
    assert_eq!((img.width(), img.height()), (96, 64 + 200));
    // A camera against itself has no error.
    let same = Command::new(example("error_map"))
        .arg("--truth")
        .arg(&truth)
        .arg("--estimate")
        .arg(&truth)
        .arg("--json")
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&same.stdout).unwrap();
    assert!(v["top"][1].as_f64().unwrap() <= 1e-9);
    // A broken file is a clear error.
    std::fs::write(&estimate, r#"{"width": 96, "height": 64, "fx": 0}"#).unwrap();
    let bad = Command::new(example("error_map"))
        .arg("--truth")
        .arg(&truth)
        .arg("--estimate")
        .arg(&estimate)
        .output()
        .unwrap();
    assert!(!bad.status.success(), "should fail");
    assert!(
        String::from_utf8_lossy(&bad.stderr).contains("e.json"),
        "{}",
        String::from_utf8_lossy(&bad.stderr)
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn generate_writes_labels_and_shards_reproduce_the_whole() {
    let root = std::env::temp_dir().join(format!("bc-generate-{}", std::process::id()));
    let run = |out: &std::path::Path, extra: &[&str]| {
        succeeds(
            Command::new(example("generate"))
                .arg("--out")
                .arg(out)
                .args([
                    "--count", "7", "--width", "64", "--height", "48", "--seed", "9",
                ])
                .args(extra),
        );
        std::fs::read_to_string(out.join("labels.jsonl")).unwrap()
    };
    let whole = run(&root.join("whole"), &["--jobs", "2"]);
    let lines: Vec<&str> = whole.lines().collect();
    assert_eq!(lines.len(), 7);
    for (i, line) in lines.iter().enumerate() {
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        for key in [
            "file", "width", "height", "hfov_deg", "fx", "fy", "cx", "cy", "k1", "k2", "k3", "p1",
            "p2", "split",
        ] {
            assert!(v.get(key).is_some(), "{key} missing in {line}");
        }
        assert_eq!(v["index"], i);
        assert!(["train", "val", "test"].contains(&v["split"].as_str().unwrap()));
        let f = v["fx"].as_f64().unwrap();
        let hfov = v["hfov_deg"].as_f64().unwrap();
        assert!((2.0 * (32.0 / f).atan().to_degrees() - hfov).abs() < 1e-9);
        let png = brown_conrady::image::open(root.join("whole").join(v["file"].as_str().unwrap()))
            .unwrap();
        assert_eq!((png.width(), png.height()), (64, 48));
    }
    let shard0 = run(&root.join("s0"), &["--shard", "0/2", "--jobs", "1"]);
    let shard1 = run(&root.join("s1"), &["--shard", "1/2"]);
    assert_eq!(format!("{shard0}{shard1}"), whole);
    for line in shard0
        .lines()
        .map(|l| ("s0", l))
        .chain(shard1.lines().map(|l| ("s1", l)))
    {
        let v: serde_json::Value = serde_json::from_str(line.1).unwrap();
        let file = v["file"].as_str().unwrap();
        assert_eq!(
            std::fs::read(root.join(line.0).join(file)).unwrap(),
            std::fs::read(root.join("whole").join(file)).unwrap(),
            "{file} differs between the shard and the whole"
        );
    }
    let bad = Command::new(example("generate"))
        .args([
            "--out", "/tmp/x", "--count", "1", "--width", "0", "--height", "4", "--seed", "1",
        ])
        .output()
        .expect("runs");
    assert!(!bad.status.success() && String::from_utf8_lossy(&bad.stderr).contains("width"));
    std::fs::remove_dir_all(&root).ok();
}

#[cfg(feature = "onnx")]
#[test]
fn calibrate_prints_the_camera_file_and_writes_the_undistorted_photo() {
    let dir = std::env::temp_dir().join(format!("bc-calibrate-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let photo = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/chelsea.png");
    let out_png = dir.join("undistorted.png");
    let out = succeeds(
        Command::new(example("calibrate"))
            .arg(&photo)
            .arg("--json")
            .arg("--undistorted")
            .arg(&out_png),
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in [
        "width", "height", "hfov_deg", "fx", "fy", "cx", "cy", "k1", "k2", "k3", "p1", "p2",
    ] {
        assert!(v[key].is_number(), "{key} missing in {v}");
    }
    // Refinement (on by default) reports its evidence, beside the network's own camera.
    assert!(v["refined"].is_boolean(), "{v}");
    assert!(v["refine_outcome"].is_string() && v["refine_confidence"].is_number());
    for key in [
        "line_curves",
        "line_segments",
        "line_points",
        "line_rms_before_px",
        "line_rms_after_px",
    ] {
        assert!(v[key].is_number(), "{key} missing in {v}");
    }
    assert!(v["determined_parameters"].is_array());
    assert!(v["network"]["k1"].is_number() && v["network"]["distortion_scale"].is_number());
    if v["refined"] == false {
        assert_eq!(v["k1"], v["network"]["k1"]);
    }
    let plain = succeeds(
        Command::new(example("calibrate"))
            .arg(&photo)
            .args(["--json", "--no-refine"]),
    );
    let plain: serde_json::Value = serde_json::from_slice(&plain.stdout).unwrap();
    assert_eq!(plain["refined"], false);
    assert!(plain["line_points"].is_null());
    assert_eq!(plain["k1"], v["network"]["k1"]);
    let input = brown_conrady::image::open(&photo).unwrap();
    assert_eq!(v["width"], input.width());
    let written = brown_conrady::image::open(&out_png).unwrap();
    assert_eq!(
        (written.width(), written.height()),
        (input.width(), input.height())
    );
    // The JSON is a camera file of the error_map example.
    let camera_file = dir.join("estimate.json");
    std::fs::write(&camera_file, out.stdout).unwrap();
    succeeds(
        Command::new(example("error_map"))
            .arg("--truth")
            .arg(&camera_file)
            .arg("--estimate")
            .arg(&camera_file)
            .arg("--json"),
    );

    // Without an image: a synthetic street, compared with its true camera.
    let demo = Command::new(example("calibrate")).output().expect("runs");
    let text = String::from_utf8_lossy(&demo.stdout);
    assert!(
        demo.status.success() && text.contains("true camera"),
        "{text}"
    );

    let bad = Command::new(example("calibrate"))
        .arg(&photo)
        .args(["--model", "/nonexistent.onnx"])
        .output()
        .expect("runs");
    assert!(!bad.status.success() && String::from_utf8_lossy(&bad.stderr).contains("model_path"));

    // A JPEG cut short is an error, not a camera of its gray remainder.
    let jpeg = std::fs::read(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/rocket.jpg"),
    )
    .unwrap();
    let cut = dir.join("cut.jpg");
    std::fs::write(&cut, &jpeg[..5000]).unwrap();
    let truncated = Command::new(example("calibrate"))
        .arg(&cut)
        .arg("--json")
        .output()
        .expect("runs");
    assert!(
        !truncated.status.success()
            && truncated.stdout.is_empty()
            && String::from_utf8_lossy(&truncated.stderr).contains("cut short"),
        "{}",
        String::from_utf8_lossy(&truncated.stderr)
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[cfg(feature = "onnx")]
#[test]
fn evaluate_reports_both_tables_with_and_without_refinement() {
    let dir = std::env::temp_dir().join(format!("bc-evaluate-{}", std::process::id()));
    succeeds(
        Command::new(example("generate"))
            .arg("--out")
            .arg(&dir)
            .args([
                "--count", "40", "--width", "160", "--height", "90", "--seed", "5",
            ])
            .arg("--quiet"),
    );
    let out = succeeds(
        Command::new(example("evaluate"))
            .arg("--data")
            .arg(&dir)
            .args(["--refine", "--json"]),
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    let images = v["images"].as_u64().unwrap();
    assert!(images > 0, "{v}");
    for transform in ["none", "gaussian_blur", "motion_blur", "gamma", "dropout"] {
        assert!(
            v["normalized_mse"][transform].is_number(),
            "{transform} in {v}"
        );
    }
    for table in [
        "line_errors",
        "refined_line_errors",
        "pinhole_guess_line_errors",
    ] {
        let row = &v[table][0];
        assert_eq!(row["images"], images, "{table} in {v}");
        assert!(row["top"][1].as_f64().unwrap() >= row["top"][0].as_f64().unwrap());
    }
    let outcomes: u64 = v["refine_outcomes"]
        .as_object()
        .unwrap()
        .values()
        .map(|n| n.as_u64().unwrap())
        .sum();
    assert_eq!(outcomes, images);
    for key in ["corner_error_px", "pinhole_guess_corner_error_px"] {
        let c = &v[key];
        assert!(c["median"].as_f64().unwrap() >= 0.0, "{key} in {v}");
        assert!(c["mean"].as_f64().unwrap() >= 0.0, "{key} in {v}");
    }
    // The pinhole guess misses each corner by the lens's own displacement, and the
    // paper's sampler draws no camera without distortion.
    assert!(v["pinhole_guess_corner_error_px"]["mean"].as_f64().unwrap() > 0.0);
    // Every image, whatever its split.
    let out = succeeds(
        Command::new(example("evaluate"))
            .arg("--data")
            .arg(&dir)
            .args(["--split", "all", "--json"]),
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    assert_eq!(v["images"], 40, "{v}");
    // A lens head that is not one is an error, not an evaluation without it.
    let bad = Command::new(example("evaluate"))
        .arg("--data")
        .arg(&dir)
        .arg("--lens-head")
        .arg(dir.join("labels.jsonl"))
        .output()
        .expect("runs");
    assert!(!bad.status.success() && bad.stdout.is_empty());
    std::fs::remove_dir_all(&dir).ok();
}

#[cfg(feature = "onnx")]
#[test]
fn refine_starts_reports_the_three_starts_and_what_the_network_reads() {
    let out = succeeds(
        Command::new(example("refine_starts"))
            .args(["--count", "4", "--seed", "5", "--set", "boards", "--json"]),
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    let boards = &v["boards"];
    for start in ["zero", "truth", "network"] {
        assert!(boards[start]["after"].is_number(), "{start} in {v}");
    }
    assert!(boards["best_fixed_guess"]["worst_line_error"].is_number());
    let fov = &boards["network_reading"]["hfov_deg"];
    let number = |v: &serde_json::Value, key: &str| v[key].as_f64().expect(key);
    assert!(number(fov, "min") <= number(fov, "max") && number(fov, "sd") >= 0.0);
    assert!(number(fov, "correlation").abs() <= 1.0 + 1e-9, "{fov}");
    // The truth's range is that of the images' true cameras.
    let true_fovs: Vec<f64> = boards["truth"]["images"]
        .as_array()
        .unwrap()
        .iter()
        .map(|image| number(image, "true_hfov_deg"))
        .collect();
    let lowest = true_fovs.iter().copied().fold(f64::INFINITY, f64::min);
    assert_eq!(true_fovs.len(), 4);
    assert!((number(fov, "true_min") - lowest).abs() < 1e-9, "{fov}");
    let corner = &boards["network_reading"]["corner_fraction"];
    assert!(number(corner, "true_min") >= 0.01 && number(corner, "true_max") <= 0.05);
}

#[cfg(feature = "onnx")]
#[test]
fn refine_starts_draws_the_lenses_asked_for() {
    let out = succeeds(Command::new(example("refine_starts")).args([
        "--count",
        "3",
        "--seed",
        "5",
        "--set",
        "boards",
        "--corner",
        "0.05,0.07",
        "--json",
    ]));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    let corner = &v["boards"]["network_reading"]["corner_fraction"];
    let number = |key: &str| corner[key].as_f64().expect(key);
    assert!(
        number("true_min") >= 0.05 - 1e-4 && number("true_max") <= 0.07 + 1e-4,
        "{corner}"
    );
}

#[cfg(feature = "onnx")]
#[test]
fn refine_starts_views_one_photograph_when_asked() {
    let out = succeeds(
        Command::new(example("refine_starts"))
            .args(["--count", "2", "--photo", "rocket", "--json"]),
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    let sets: Vec<&String> = v.as_object().unwrap().keys().collect();
    assert_eq!(sets, ["photos"], "only the set that holds the rocket");
    for image in v["photos"]["zero"]["images"].as_array().unwrap() {
        assert_eq!(image["photo"], "rocket", "{image}");
    }
    for args in [
        ["--photo", "rocket", "--set", "photos-hd"],
        ["--photo", "chelsea", "--set", "photos"],
        ["--corner", "0.07,0.05", "--set", "boards"],
        ["--corner", "0.05", "--set", "boards"],
    ] {
        let out = Command::new(example("refine_starts"))
            .args(args)
            .output()
            .expect("runs");
        assert!(!out.status.success(), "{args:?} should be refused");
    }
}
