//! The robustness transforms of the paper's Table 1.

use brown_conrady::remap::ImageMut;
use brown_conrady::sampler::SplitMix64;
use brown_conrady::synth::{Degradation, DegradationKind};

const W: u32 = 64;
const H: u32 = 48;

/// Left half dark, right half bright; a bright band in the top rows.
fn edges() -> Vec<u8> {
    (0..H)
        .flat_map(|v| (0..W).map(move |u| if v < 8 || u >= W / 2 { 200 } else { 40 }))
        .collect()
}

fn apply(t: Degradation, data: &mut [u8], seed: u64) {
    let mut img = ImageMut {
        data,
        width: W,
        height: H,
        stride: W as usize,
        channels: 1,
    };
    t.apply(&mut img, &mut SplitMix64::new(seed)).unwrap();
}

#[test]
fn blurs_spread_edges_along_their_direction_only() {
    let original = edges();
    let mut blurred = original.clone();
    apply(Degradation::GaussianBlur { sigma: 1.5 }, &mut blurred, 0);
    let at = |img: &[u8], u: u32, v: u32| img[(v * W + u) as usize];
    // Across the vertical edge the step becomes a ramp; far from edges nothing changes.
    assert!(at(&blurred, 31, 30) > 40 && at(&blurred, 31, 30) < 200 && at(&blurred, 32, 30) < 200);
    assert_eq!(at(&blurred, 5, 30), 40);
    assert_eq!(at(&blurred, 60, 30), 200);
    // A horizontal motion blur smears the vertical edge but keeps the horizontal one sharp.
    let mut moved = original.clone();
    apply(
        Degradation::MotionBlur {
            length: 9.0,
            angle_deg: 0.0,
        },
        &mut moved,
        0,
    );
    assert!(at(&moved, 30, 30) > 40 && at(&moved, 33, 30) < 200);
    assert_eq!((at(&moved, 10, 7), at(&moved, 10, 8)), (200, 40));
    // Zero blur is the identity.
    let mut same = original.clone();
    apply(Degradation::GaussianBlur { sigma: 0.0 }, &mut same, 0);
    assert_eq!(same, original);
}

#[test]
fn gamma_is_monotone_and_one_is_the_identity() {
    let ramp: Vec<u8> = (0..W * H).map(|i| (i % 256) as u8).collect();
    let mut one = ramp.clone();
    apply(Degradation::Gamma { gamma: 1.0 }, &mut one, 0);
    assert_eq!(one, ramp);
    let mut dark = ramp.clone();
    apply(Degradation::Gamma { gamma: 2.0 }, &mut dark, 0);
    assert!(dark.iter().zip(&ramp).all(|(d, r)| d <= r));
    assert_eq!((dark[255], dark[128]), (255, 64));
}

#[test]
fn dropout_blackens_the_requested_fraction_deterministically() {
    let white = vec![255u8; (W * H) as usize];
    let (mut a, mut b) = (white.clone(), white.clone());
    apply(Degradation::Dropout { fraction: 0.1 }, &mut a, 7);
    apply(Degradation::Dropout { fraction: 0.1 }, &mut b, 7);
    assert_eq!(a, b, "same seed, same pixels");
    let dropped = a.iter().filter(|&&v| v == 0).count() as f64 / a.len() as f64;
    assert!((dropped - 0.1).abs() < 0.03, "{dropped}");
    let mut c = white.clone();
    apply(Degradation::Dropout { fraction: 0.1 }, &mut c, 8);
    assert_ne!(a, c);
}

#[test]
fn random_parameters_are_seeded_and_in_range_and_bad_ones_refused() {
    for kind in [
        DegradationKind::GaussianBlur,
        DegradationKind::MotionBlur,
        DegradationKind::Gamma,
        DegradationKind::Dropout,
    ] {
        let a = Degradation::random(kind, &mut SplitMix64::new(1));
        assert_eq!(a, Degradation::random(kind, &mut SplitMix64::new(1)));
        match a {
            Degradation::GaussianBlur { sigma } => assert!((0.5..=2.0).contains(&sigma)),
            Degradation::MotionBlur { length, .. } => assert!((3.0..=15.0).contains(&length)),
            Degradation::Gamma { gamma } => assert!((0.5..=2.0).contains(&gamma)),
            Degradation::Dropout { fraction } => assert!((0.01..=0.1).contains(&fraction)),
        }
    }
    let mut data = edges();
    let mut img = ImageMut {
        data: &mut data,
        width: W,
        height: H,
        stride: W as usize,
        channels: 1,
    };
    let rng = &mut SplitMix64::new(0);
    assert!(Degradation::GaussianBlur { sigma: f32::NAN }
        .apply(&mut img, rng)
        .is_err());
    assert!(Degradation::Gamma { gamma: -1.0 }
        .apply(&mut img, rng)
        .is_err());
    assert!(Degradation::Dropout { fraction: 1.5 }
        .apply(&mut img, rng)
        .is_err());
    let mut short = ImageMut {
        data: &mut [0u8; 10],
        width: W,
        height: H,
        stride: W as usize,
        channels: 1,
    };
    assert!(Degradation::Gamma { gamma: 1.0 }
        .apply(&mut short, rng)
        .is_err());
}
