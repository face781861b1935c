//! Conveniences for the `image` crate (feature `std`): undistort or distort a whole
//! [`image::DynamicImage`] in one call.

use image::{DynamicImage, ImageBuffer, Pixel};

use crate::remap::{remap, Border, ImageMut, ImageRef, Interpolation, Sample};
use crate::{BatchReport, Camera, Error, ImageSize, OutputCamera};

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
