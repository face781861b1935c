//! Synthetic calibration data (feature `synth`): procedural city scenes rendered through
//! known Brown-Conrady cameras, as the paper trains on.
//!
//! A dataset is a [`DatasetConfig`] (size, seed, camera ranges, render options); image
//! `i` is [`DatasetConfig::sample`]`(i, textures)`, a function of the config, `i` and the
//! textures only, so generation shards over machines ([`shard_range`]) with identical
//! results.
//!
//! - [`CameraRanges`]: H-FOV from a range, principal-point offsets, the five coefficients
//!   from the adaptive ranges of [`Camera::sample_distortion`](crate::Camera::sample_distortion),
//!   a share with zero distortion, and a share from real lenses ([`real_lenses`]: the
//!   lensfun database's measured profiles).
//! - [`Scene`]: a city of blocks with raised sidewalks, box buildings with window grids,
//!   poles and signs, lane markings and zebra crossings; a camera pose on a vehicle;
//!   sun, sky and fog. Rendering casts one ray per distorted (sub)pixel through the
//!   inverse model.
//!
//! ```
//! use brown_conrady::synth::DatasetConfig;
//! use brown_conrady::ImageSize;
//!
//! # fn main() -> Result<(), brown_conrady::Error> {
//! let config = DatasetConfig::new(ImageSize::new(96, 54)?, 7);
//! let sample = config.sample(0, &[])?;
//! assert_eq!(sample.image.dimensions(), (96, 54));
//! assert!(sample.camera.image_in_domain(config.size));
//! # Ok(())
//! # }
//! ```
//!
//! Layer: std (feature `synth`). Uses the core ([`crate::ranges`], [`crate::sampler`]), the
//! tables ([`mod@crate::remap`]) and the `image` crate.

mod cameras;
mod city;
mod dataset;
mod degradation;
mod random;
pub mod real_lenses;
mod render;
mod shading;
mod views;

pub use cameras::{CameraRanges, MAX_CAMERA_ATTEMPTS};
pub use city::{City, CityLayout, Hit, Material, CITY_RADIUS_BLOCKS};
pub use dataset::{shard_range, DatasetConfig, Sample, Split};
#[allow(deprecated)]
pub use degradation::{Degradation, DegradationKind, Transform, TransformKind};
pub use render::{Pose, RenderOptions, Scene};
pub use shading::Look;
pub use views::{barrel_lens, corner_displacement, PhotoArtifacts, View, ViewScene};
