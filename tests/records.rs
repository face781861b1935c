//! One camera record format for Rust and the Python training: a label line that the
//! library writes (`io::CameraRecord`, as `examples/generate.rs` writes them) reads back to
//! the same camera in Rust and to the same network targets in `training/labels.py`.

use std::process::Command;

use brown_conrady::io::CameraRecord;
use brown_conrady::parameters::{CameraParameters, PARAMETER_COUNT};
use brown_conrady::sampler::SplitMix64;
use brown_conrady::{Camera, Distortion, ImageSize};

/// Cameras of several sizes and lenses, some with zero coefficients.
fn cameras() -> Vec<CameraRecord> {
    let mut rng = SplitMix64::new(17);
    let mut uniform = |lo: f64, hi: f64| lo + (hi - lo) * rng.next_f64();
    let mut out = Vec::new();
    for (i, (w, h)) in [(640, 480), (1280, 720), (1920, 1080), (97, 31)]
        .into_iter()
        .enumerate()
    {
        let size = ImageSize::new(w, h).unwrap();
        let (cx, cy) = (
            f64::from(w) * uniform(0.4, 0.6),
            f64::from(h) * uniform(0.4, 0.6),
        );
        let pinhole = Camera::from_hfov(uniform(40.0, 110.0), size, cx, cy).unwrap();
        let d = if i == 0 {
            Distortion::NONE
        } else {
            Distortion {
                k1: uniform(-0.3, 0.1),
                k2: uniform(-0.05, 0.05),
                k3: uniform(-0.01, 0.01),
                p1: uniform(-2e-3, 2e-3),
                p2: uniform(-2e-3, 2e-3),
            }
        };
        out.push(CameraRecord::new(pinhole.with_distortion(d).unwrap(), size));
    }
    out
}

#[test]
fn label_lines_read_back_to_the_same_camera_in_rust_and_the_same_targets_in_python() {
    let records = cameras();
    // Label lines as the generator writes them: the record with index, file and split.
    let lines: Vec<String> = records
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let json = r.to_json();
            let body = json.trim_end().strip_suffix('}').expect("a JSON object");
            format!(
                "{body}, \"index\": {i}, \"file\": \"images/{i:06}.png\", \"split\": \"train\"}}"
            )
        })
        .collect();
    for (line, record) in lines.iter().zip(&records) {
        assert_eq!(&CameraRecord::from_json(line).unwrap(), record, "{line}");
    }

    let dir = std::env::temp_dir().join(format!("bc-records-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("labels.jsonl");
    std::fs::write(&path, lines.join("\n") + "\n").unwrap();
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/training/labels.py");
    let output = match Command::new("python3").arg(script).arg(&path).output() {
        Ok(output) => output,
        Err(e) => {
            assert!(
                std::env::var_os("CI").is_none(),
                "python3 is required in CI: {e}"
            );
            eprintln!("python3 not found ({e}): skipped");
            return;
        }
    };
    std::fs::remove_dir_all(&dir).ok();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let printed = String::from_utf8(output.stdout).unwrap();
    let rows: Vec<&str> = printed.lines().collect();
    assert_eq!(rows.len(), records.len());
    for (row, record) in rows.iter().zip(&records) {
        let python: Vec<f64> = serde_json::from_str(row).unwrap();
        let rust = CameraParameters::from_camera(&record.camera, record.size);
        assert_eq!(python.len(), PARAMETER_COUNT);
        for (i, (p, r)) in python.iter().zip(rust.0).enumerate() {
            assert!(
                (p - r).abs() <= 1e-12 * r.abs().max(1e-3),
                "target {i}: Python {p}, Rust {r} ({row})"
            );
        }
    }
}
