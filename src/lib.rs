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
//! ## Layers
//!
//! Each public module is one layer's page; a module uses only the layers above it in
//! this table (the imports hold to it), and the everyday types are at the root and in
//! [`prelude`].
//!
//! | layer | modules | what it holds | needs |
//! |-------|---------|---------------|-------|
//! | core | [`camera`], [`model`], [`inverse`], [`domain`], [`ranges`], [`sampler`], [`parameters`] | the camera, the forward model, its inverse, the valid domain, the paper's adaptive ranges and sampler, the network's parameter vector | nothing (`no_std`, no allocation) |
//! | tables | [`maps`], [`mesh`], [`remap`](mod@remap) | dense float and fixed-point maps, ISP mesh tables, remap through any of them | the core |
//! | metrics | [`metrics`] | the paper's error maps and line profiles (and, with `std`, their mean) | the core |
//! | std | `io`, `synth`, `refine`, `estimator` | camera files and whole images; synthetic data; the plumb-line refinement; the network | the layers above, `std` |
//!
//! ## Features
//!
//! | feature  | default | what it brings |
//! |----------|---------|----------------|
//! | `std`    | yes     | float functions from `std`; threads (the `_parallel` remaps); on x86-64, a copy of the point batches and maps compiled for AVX2, chosen at run time when the CPU has it (the same results to the bit); `io::CameraRecord`; `metrics::MeanMap` |
//! | `image`  | yes     | the `image` crate: `io::undistort_image`, `io::distort_image`, `io::decode_image` and the like (implies `std`) |
//! | `refine` | yes     | the plumb-line refinement on raw pixels, `refine` (implies `std`) |
//! | `synth`  | yes     | synthetic data: the renderer, camera priors, real lenses and the Table 1 degradations, `synth` (implies `image`) |
//! | `onnx`   | no      | single-image calibration with the shipped network, run by tract, `estimator` (implies `image` and `refine`) |
//! | `libm`   | no      | float functions from `libm`, for `#![no_std]` builds |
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
// `unsafe` is denied everywhere but in `remap::avx2` (the AVX2 remap blend, chosen at run
// time), the one module that allows it.
#![deny(unsafe_code)]
#![deny(missing_docs)]

// The core: no std, no allocation, f32 and f64.
pub mod camera;
pub mod domain;
pub mod inverse;
pub mod model;
pub mod parameters;
pub mod ranges;
pub mod sampler;

// The tables.
pub mod maps;
pub mod mesh;
pub mod remap;

// The paper's metrics.
pub mod metrics;

// The std layers.
#[cfg(feature = "onnx")]
pub mod estimator;
#[cfg(feature = "std")]
pub mod io;
#[cfg(feature = "refine")]
pub mod refine;
#[cfg(feature = "synth")]
pub mod synth;

// Private helpers of the layers.
mod batch;
mod dispatch;
mod error;
#[cfg(feature = "refine")]
mod gray;
mod numeric;
mod optimal;
mod real;

pub use camera::{Camera, Distortion, ImageSize, Intrinsics};
pub use error::Error;
pub use inverse::Criteria;
pub use real::Real;

/// glam, re-exported so that callers use the same point types.
pub use glam;
/// The `image` crate, re-exported (feature `image`).
#[cfg(feature = "image")]
pub use image;

/// The everyday types: `use brown_conrady::prelude::*;`.
pub mod prelude {
    pub use crate::{Camera, Criteria, Distortion, Error, ImageSize, Intrinsics, Real};
}
// The flat paths of earlier versions, hidden from the documentation: every item lives in
// its layer's module now. They go in the next release.
#[doc(hidden)]
pub use domain::SCALE_INTO_DOMAIN_TOLERANCE;
#[doc(hidden)]
pub use inverse::{BatchReport, Undistortion};
#[cfg(feature = "std")]
#[doc(hidden)]
pub use io::CameraRecord;
#[cfg(feature = "image")]
#[doc(hidden)]
pub use io::{decode_image, distort_image, open_image, remap_buffer, undistort_image};
#[doc(hidden)]
pub use maps::{NewIntrinsics, OutputCamera, Roi, FIXED_BITS};
#[cfg(feature = "std")]
#[doc(hidden)]
pub use mesh::remap_mesh_parallel;
#[allow(deprecated)]
#[doc(hidden)]
pub use mesh::MeshError;
#[doc(hidden)]
pub use mesh::{
    remap_mesh, Mesh, MeshAccuracy, MeshFormat, MeshGrid, DW100_STEP_LOG2, MAX_STEP_LOG2,
};
#[cfg(feature = "std")]
#[doc(hidden)]
pub use metrics::MeanMap;
#[doc(hidden)]
pub use metrics::{
    accumulate, error_map, line_profiles, ErrorMapSummary, LineProfiles, RowRange,
    INVALID_PIXEL_ERROR,
};
#[doc(hidden)]
pub use parameters::{
    CameraParameters, Parameter, ParameterNormalization, MIN_PARAMETER_SCALE, PARAMETER_COUNT,
    PARAMETER_NAMES,
};
#[doc(hidden)]
pub use ranges::{BisectionCriteria, Coefficient, Interval, ShiftBudget};
#[doc(hidden)]
pub use remap::{
    image_samples, map_entries, remap, remap_fixed, remap_from, Border, ImageMut, ImageRef,
    Interpolation, Sample, SourceMap,
};
#[cfg(feature = "std")]
#[doc(hidden)]
pub use remap::{remap_fixed_parallel, remap_from_parallel, remap_parallel};
#[doc(hidden)]
pub use sampler::{SplitMix64, MAX_SAMPLING_ATTEMPTS};
#[cfg(feature = "synth")]
#[allow(deprecated)]
#[doc(hidden)]
pub use synth::{Degradation, DegradationKind, Transform, TransformKind};
