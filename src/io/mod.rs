//! Files and whole images (the std layer; feature `std`, and `image` for the images).
//!
//! - [`CameraRecord`]: the camera file and label format of the tools, one flat JSON object
//!   (size, intrinsics, coefficients), with a reader whose errors name the key.
//! - With feature `image`: `undistort_image` and `distort_image` for a whole
//!   `image::DynamicImage`, `remap_buffer` for an `image` crate buffer, and
//!   `decode_image` / `open_image`, which refuse a file that cannot be read whole.
//!
//! It uses the core ([`crate::camera`], [`crate::inverse`]) and the tables
//! ([`crate::maps`], [`remap`](mod@crate::remap)); nothing below it uses it.

#[cfg(feature = "image")]
mod images;
mod record;

#[cfg(feature = "image")]
pub use images::{decode_image, distort_image, open_image, remap_buffer, undistort_image};
pub use record::CameraRecord;
