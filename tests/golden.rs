//! The forward model against OpenCV's `projectPoints` (data: tests/golden/make_golden.py).

mod support;

use brown_conrady::glam::DVec2;

#[test]
fn forward_model_matches_opencv_to_1e_12_relative() {
    let data = include_str!("golden/forward.csv");
    let mut rows = 0;
    let mut worst = 0.0f64;
    for line in data.lines().skip(1) {
        let v: Vec<f64> = line
            .split(',')
            .map(|s| s.parse().expect("number"))
            .collect();
        assert_eq!(v.len(), 13, "row: {line}");
        let camera =
            support::camera::<f64>([v[0], v[1], v[2], v[3]], [v[4], v[5], v[6], v[7], v[8]]);
        let ours = camera.to_pixel(camera.distort_normalized(DVec2::new(v[9], v[10])));
        let opencv = DVec2::new(v[11], v[12]);
        let relative = (ours - opencv).length() / opencv.length();
        worst = worst.max(relative);
        assert!(
            relative <= 1e-12,
            "row {line}: ours {ours}, OpenCV {opencv}, relative {relative:e}"
        );
        rows += 1;
    }
    assert!(rows >= 600, "golden file holds {rows} rows");
    eprintln!("{rows} golden points, worst relative difference {worst:e}");
}
