//! 8-bit interleaved samples to one gray plane (for the refinement and the estimator).

use crate::remap::check_layout;
use crate::{Error, ImageSize};

/// ITU-R 601 luma weights in 16-bit fixed point, as PIL's `convert("L")` uses them.
const LUMA_WEIGHTS: [u32; 3] = [19595, 38470, 7471];

/// The luma of an 8-bit image with `channels` 1 (gray), 3 (RGB) or 4 (RGBA), rows `stride`
/// samples apart, as `f32` grey levels in `[0, 255]`, row-major without padding. Rounded as
/// PIL rounds, so that the network sees what it was trained on.
///
/// # Errors
/// [`Error::InvalidArgument`] for a bad layout or too short a buffer.
pub(crate) fn luma_from_u8(
    pixels: &[u8],
    width: u32,
    height: u32,
    stride: usize,
    channels: u32,
) -> Result<(Vec<f32>, ImageSize), Error> {
    check_layout(width, height, stride, channels, pixels.len())?;
    let size = ImageSize::new(width, height)?;
    let (w, c) = (width as usize, channels as usize);
    let mut gray = vec![0f32; size.pixel_count()];
    for (y, row) in gray.chunks_exact_mut(w).enumerate() {
        let src = &pixels[y * stride..y * stride + w * c];
        // One loop per channel count, so that each knows its step (and vectorizes).
        match c {
            1 => luma_row::<1>(src, row),
            3 => luma_row::<3>(src, row),
            _ => luma_row::<4>(src, row),
        }
    }
    Ok((gray, size))
}

/// One row of [`luma_from_u8`] with `C` channels.
fn luma_row<const C: usize>(src: &[u8], row: &mut [f32]) {
    for (g, px) in row.iter_mut().zip(src.chunks_exact(C)) {
        *g = if C == 1 {
            f32::from(px[0])
        } else {
            let l = u32::from(px[0]) * LUMA_WEIGHTS[0]
                + u32::from(px[1]) * LUMA_WEIGHTS[1]
                + u32::from(px[2]) * LUMA_WEIGHTS[2];
            ((l + 0x8000) >> 16) as f32
        };
    }
}

/// [`luma_from_u8`] for an `image` crate image (any colour type, via 8-bit RGB).
#[cfg(feature = "image")]
pub(crate) fn luma_from_image(image: &image::DynamicImage) -> Result<(Vec<f32>, ImageSize), Error> {
    let rgb = image.to_rgb8();
    let (w, h) = rgb.dimensions();
    luma_from_u8(rgb.as_raw(), w, h, w as usize * 3, 3)
}
