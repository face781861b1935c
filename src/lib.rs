//! # brown-conrady
//!
//! Reference math for the Brown-Conrady lens model with five coefficients (radial `k1, k2,
//! k3`, tangential `p1, p2`) in OpenCV's convention, as used by the paper
//! "Deep-BrownConrady: Prediction of Camera Calibration and Distortion Parameters Using Deep
//! Learning and Synthetic Data" (Chaudhry et al.):
//!
//! - the forward model and its analytic Jacobian ([`Distortion::distort`],
//!   [`Camera::distort_pixel`]);
//! - the inverse by damped Newton, reporting how it ended ([`Camera::undistort_pixel`]);
//! - the valid (invertible) domain ([`Distortion::fold_radius`],
//!   [`Distortion::valid_radius`], [`Camera::is_valid_normalized`],
//!   [`Camera::image_in_domain`]);
//! - the paper's adaptive coefficient ranges and sampler
//!   ([`Camera::coefficient_interval`], [`Camera::sample_distortion`]).
//!
//! Everything is written once for `f32` and `f64` ([`Real`]): `Camera<f64>` is the
//! reference, `Camera<f32>` the firmware twin.
//!
//! ## Features
//!
//! | feature | default | what it brings |
//! |---------|---------|----------------|
//! | `std`   | yes     | float functions from `std`; the `image` crate integration ([`undistort_image`], [`distort_image`]); synthetic data ([`synth`]); plumb-line refinement ([`refine`]); on x86-64, the point batches and maps run a copy compiled for AVX2 when the CPU has it (detected at run time; the same results to the bit) |
//! | `libm`  | no      | float functions from `libm`, for `#![no_std]` builds |
//! | `onnx`  | no      | single-image calibration with the shipped network, run by tract (`estimator`; implies `std`) |
//!
//! With `--no-default-features --features libm` the crate is `#![no_std]` and allocates
//! nothing: batch functions write into caller-provided slices.
//!
//! ## Example
//!
//! ```
//! use brown_conrady::{Camera, Criteria, Distortion, ImageSize};
//! use glam::DVec2;
//!
//! # fn main() -> Result<(), brown_conrady::Error> {
//! let size = ImageSize::new(1920, 1080)?;
//! let pinhole = Camera::<f64>::from_hfov(90.0, size, 959.5, 539.5)?;
//! let camera = pinhole.with_distortion(Distortion { k1: -0.2, k2: 0.05, ..Distortion::NONE })?;
//!
//! let ideal = DVec2::new(100.0, 80.0);
//! let distorted = camera.distort_pixel(ideal);
//! let back = camera.undistort_pixel(distorted, &Criteria::default())?;
//! assert!(back.converged && (back.point - ideal).length() < 1e-9);
//! # Ok(())
//! # }
//! ```
//!
//! The same in `f32`, as firmware would run it (this compiles under `no_std`):
//!
//! ```
//! use brown_conrady::{Camera, Criteria, Distortion, Intrinsics};
//! use glam::Vec2;
//!
//! fn undistort_in_place(points: &mut [Vec2]) -> Result<(), brown_conrady::Error> {
//!     let intrinsics = Intrinsics { fx: 800.0f32, fy: 800.0, cx: 640.0, cy: 360.0 };
//!     let camera = Camera::new(intrinsics, Distortion { k1: -0.1, ..Distortion::NONE })?;
//!     camera.undistort_pixels_in_place(points, &Criteria::default()).status()
//! }
//! # let mut points = [Vec2::new(10.0, 20.0)];
//! # undistort_in_place(&mut points).unwrap();
//! ```

#![cfg_attr(not(feature = "std"), no_std)]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

mod batch;
mod camera;
mod dispatch;
mod domain;
mod error;
#[cfg(feature = "onnx")]
pub mod estimator;
#[cfg(feature = "refine")]
mod gray;
#[cfg(feature = "image")]
mod image_io;
mod inverse;
mod maps;
mod mesh;
mod metrics;
mod model;
mod numeric;
mod optimal;
mod parameters;
mod ranges;
mod real;
#[cfg(feature = "std")]
mod record;
#[cfg(feature = "refine")]
pub mod refine;
mod remap;
mod sampler;
#[cfg(feature = "synth")]
pub mod synth;
#[cfg(feature = "synth")]
mod transforms;

pub use camera::{Camera, Distortion, ImageSize, Intrinsics};
pub use domain::SCALE_INTO_DOMAIN_TOLERANCE;
pub use error::Error;
/// The `image` crate, re-exported (feature `image`).
#[cfg(feature = "image")]
pub use image;
#[cfg(feature = "image")]
pub use image_io::{decode_image, distort_image, open_image, remap_buffer, undistort_image};
pub use inverse::{BatchReport, Criteria, Undistortion};
pub use maps::{OutputCamera, FIXED_BITS};
#[cfg(feature = "std")]
pub use mesh::remap_mesh_parallel;
#[allow(deprecated)]
pub use mesh::MeshError;
pub use mesh::{
    remap_mesh, Mesh, MeshAccuracy, MeshFormat, MeshGrid, DW100_STEP_LOG2, MAX_STEP_LOG2,
};
#[cfg(feature = "std")]
pub use metrics::MeanMap;
pub use metrics::{
    accumulate, error_map, line_profiles, ErrorMapSummary, LineProfiles, RowRange,
    INVALID_PIXEL_ERROR,
};
pub use optimal::{NewIntrinsics, Roi};
pub use parameters::{
    CameraParameters, Parameter, ParameterNormalization, MIN_PARAMETER_SCALE, PARAMETER_COUNT,
    PARAMETER_NAMES,
};
pub use ranges::{BisectionCriteria, Coefficient, Interval, ShiftBudget};
pub use real::Real;
#[cfg(feature = "std")]
pub use record::CameraRecord;
pub use remap::{
    image_samples, map_entries, remap, remap_fixed, remap_from, Border, ImageMut, ImageRef,
    Interpolation, Sample, SourceMap,
};
#[cfg(feature = "std")]
pub use remap::{remap_fixed_parallel, remap_from_parallel, remap_parallel};
pub use sampler::{SplitMix64, MAX_SAMPLING_ATTEMPTS};
#[cfg(feature = "synth")]
#[allow(deprecated)]
pub use transforms::{Degradation, DegradationKind, Transform, TransformKind};

/// glam, re-exported so that callers use the same point types.
pub use glam;
