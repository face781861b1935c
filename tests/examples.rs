//! The example programs run and keep their command-line contracts (`cargo test` builds them
//! next to the test binaries).

use std::path::PathBuf;
use std::process::Command;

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
    let out = Command::new(example("quickstart"))
        .args(["--hfov", "70", "--seed", "3"])
        .output()
        .expect("runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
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
    let out = Command::new(example("error_map"))
        .arg("--truth")
        .arg(&truth)
        .arg("--estimate")
        .arg(&estimate)
        .arg("--json")
        .arg("--png")
        .arg(&png)
        .output()
        .expect("runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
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
}
