//! Conveniences for the `image` crate (feature `image`): undistort or distort a whole
//! [`image::DynamicImage`] in one call.

use image::{DynamicImage, ImageBuffer, Pixel};

use crate::inverse::BatchReport;
use crate::maps::OutputCamera;
use crate::remap::{remap, Border, ImageMut, ImageRef, Interpolation, Sample};
use crate::{Camera, Error, ImageSize};

/// Undistorts an image taken with `camera` into the view of `output` (same size), bilinear,
/// black outside the source. Gray, RGB and RGBA images of 8, 16 or 32-bit float keep their
/// type; gray with alpha becomes RGBA.
///
/// # Errors
/// [`Error::InvalidArgument`] for an empty image or a bad output camera.
///
/// See also [`Camera::optimal_new_intrinsics`] for an `output` without black borders.
pub fn undistort_image(
    camera: &Camera<f64>,
    image: &DynamicImage,
    output: &OutputCamera<f64>,
) -> Result<DynamicImage, Error> {
    let size = ImageSize::new(image.width(), image.height())?;
    let n = size.pixel_count();
    let (mut mx, mut my) = (vec![0f32; n], vec![0f32; n]);
    camera.undistort_map(output, size, &mut mx, &mut my)?;
    remap_dynamic(image, &mx, &my)
}

/// Renders how `camera` sees the scene of a pinhole image taken with `source` (same size):
/// each distorted pixel is undistorted and looked up in `pinhole`. Pixels that cannot be
/// undistorted are black and counted in the report.
///
/// # Errors
/// As [`undistort_image`].
///
/// See also [`Camera::focal_scale_without_black_pixels`] for a `source` that covers every
/// distorted pixel.
pub fn distort_image(
    camera: &Camera<f64>,
    pinhole: &DynamicImage,
    source: &OutputCamera<f64>,
) -> Result<(DynamicImage, BatchReport<f64>), Error> {
    let size = ImageSize::new(pinhole.width(), pinhole.height())?;
    let n = size.pixel_count();
    let (mut mx, mut my) = (vec![0f32; n], vec![0f32; n]);
    let report = camera.distort_map(source, size, &mut mx, &mut my)?;
    Ok((remap_dynamic(pinhole, &mx, &my)?, report))
}

/// Remaps any `DynamicImage` through a same-size float map.
fn remap_dynamic(image: &DynamicImage, mx: &[f32], my: &[f32]) -> Result<DynamicImage, Error> {
    Ok(match image {
        DynamicImage::ImageLuma8(i) => DynamicImage::ImageLuma8(remap_buffer(i, mx, my)?),
        DynamicImage::ImageRgb8(i) => DynamicImage::ImageRgb8(remap_buffer(i, mx, my)?),
        DynamicImage::ImageRgba8(i) => DynamicImage::ImageRgba8(remap_buffer(i, mx, my)?),
        DynamicImage::ImageLuma16(i) => DynamicImage::ImageLuma16(remap_buffer(i, mx, my)?),
        DynamicImage::ImageRgb16(i) => DynamicImage::ImageRgb16(remap_buffer(i, mx, my)?),
        DynamicImage::ImageRgba16(i) => DynamicImage::ImageRgba16(remap_buffer(i, mx, my)?),
        DynamicImage::ImageRgb32F(i) => DynamicImage::ImageRgb32F(remap_buffer(i, mx, my)?),
        DynamicImage::ImageRgba32F(i) => DynamicImage::ImageRgba32F(remap_buffer(i, mx, my)?),
        DynamicImage::ImageLumaA8(_) => {
            DynamicImage::ImageRgba8(remap_buffer(&image.to_rgba8(), mx, my)?)
        }
        DynamicImage::ImageLumaA16(_) => {
            DynamicImage::ImageRgba16(remap_buffer(&image.to_rgba16(), mx, my)?)
        }
        _ => DynamicImage::ImageRgba32F(remap_buffer(&image.to_rgba32f(), mx, my)?),
    })
}

/// Remaps one `ImageBuffer` of 1, 3 or 4 channels through a same-size float map.
pub fn remap_buffer<P>(
    src: &ImageBuffer<P, Vec<P::Subpixel>>,
    map_x: &[f32],
    map_y: &[f32],
) -> Result<ImageBuffer<P, Vec<P::Subpixel>>, Error>
where
    P: Pixel,
    P::Subpixel: Sample,
{
    let (w, h) = src.dimensions();
    let channels = u32::from(P::CHANNEL_COUNT);
    let stride = w as usize * channels as usize;
    let view = ImageRef {
        data: src.as_raw().as_slice(),
        width: w,
        height: h,
        stride,
        channels,
    };
    let mut out = vec![P::Subpixel::default(); stride * h as usize];
    let mut dst = ImageMut {
        data: &mut out,
        width: w,
        height: h,
        stride,
        channels,
    };
    remap(
        &view,
        map_x,
        map_y,
        &mut dst,
        Interpolation::Bilinear,
        Border::Constant(P::Subpixel::default()),
    )?;
    ImageBuffer::from_raw(w, h, out)
        .ok_or(Error::invalid("image", "buffer does not match its size"))
}

/// Decodes a PNG, JPEG or PNM image from memory, refusing one that is cut short: a JPEG
/// whose data end before its end-of-image marker decodes (leniently) to an image with a
/// gray or smeared rest, which an estimate would then be made of.
///
/// # Errors
/// [`Error::InvalidArgument`] (`image`) for a truncated JPEG, data that are not an image of
/// a supported format, or data that do not decode.
pub fn decode_image(bytes: &[u8]) -> Result<DynamicImage, Error> {
    if bytes.starts_with(&[0xFF, 0xD8]) && !jpeg_is_complete(bytes) {
        return Err(Error::invalid(
            "image",
            "JPEG data end before the end-of-image marker (the file is cut short)",
        ));
    }
    image::load_from_memory(bytes).map_err(|e| match e {
        image::ImageError::Unsupported(_) => {
            Error::invalid("image", "not a PNG, JPEG or PNM image")
        }
        image::ImageError::Limits(_) => Error::invalid("image", "too large to decode"),
        _ => Error::invalid(
            "image",
            "the image data do not decode (corrupt or cut short)",
        ),
    })
}

/// [`decode_image`] of a file.
///
/// # Errors
/// As [`decode_image`], and [`Error::InvalidArgument`] (`path`) when the file cannot be read.
pub fn open_image(path: impl AsRef<std::path::Path>) -> Result<DynamicImage, Error> {
    let bytes =
        std::fs::read(path).map_err(|_| Error::invalid("path", "the file cannot be read"))?;
    decode_image(&bytes)
}

/// Whether the marker segments of a JPEG file reach its end-of-image marker: segments are
/// skipped by their lengths (so a thumbnail inside APP1 does not count), and the
/// entropy-coded data after each start of scan end at the next marker that is not a
/// stuffed byte or a restart.
fn jpeg_is_complete(bytes: &[u8]) -> bool {
    const SOS: u8 = 0xDA;
    const EOI: u8 = 0xD9;
    let mut i = 2;
    while i + 1 < bytes.len() {
        if bytes[i] != 0xFF {
            return false;
        }
        let marker = bytes[i + 1];
        match marker {
            EOI => return true,
            // Fill bytes before a marker.
            0xFF => i += 1,
            // Markers without a length.
            0x01 | 0xD0..=0xD7 => i += 2,
            _ => {
                let Some(&[hi, lo]) = bytes.get(i + 2..i + 4) else {
                    return false;
                };
                i += 2 + usize::from(u16::from_be_bytes([hi, lo]));
                if marker == SOS {
                    // The scan's data run to the next real marker.
                    loop {
                        match bytes.get(i..i + 2) {
                            None => return false,
                            Some(&[0xFF, next])
                                if next != 0x00 && !(0xD0..=0xD7).contains(&next) =>
                            {
                                break
                            }
                            Some(_) => i += 1,
                        }
                    }
                }
            }
        }
    }
    false
}

#[cfg(test)]
mod tests {
    use super::*;

    fn jpeg(width: u32, height: u32) -> Vec<u8> {
        let image = image::RgbImage::from_fn(width, height, |x, y| {
            image::Rgb([(x * 7) as u8, (y * 5) as u8, ((x + y) * 3) as u8])
        });
        let mut bytes = Vec::new();
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, 85)
            .encode_image(&image)
            .unwrap();
        bytes
    }

    #[test]
    fn a_whole_jpeg_decodes_and_a_cut_one_is_an_error() {
        let bytes = jpeg(64, 48);
        assert_eq!(decode_image(&bytes).unwrap().width(), 64);
        for keep in [bytes.len() - 2, bytes.len() / 2, 700, 4, 2] {
            assert!(
                matches!(
                    decode_image(&bytes[..keep]),
                    Err(Error::InvalidArgument { name: "image", .. })
                ),
                "{keep} of {} bytes",
                bytes.len()
            );
        }
        // Bytes after the end-of-image marker are allowed, as decoders allow them.
        let mut padded = bytes.clone();
        padded.extend_from_slice(&[0, 0, 0]);
        assert!(decode_image(&padded).is_ok());
        assert!(decode_image(b"not an image at all").is_err());
        assert!(open_image("/nonexistent/photo.jpg").is_err());
    }
}
