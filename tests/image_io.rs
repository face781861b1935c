//! The `image` crate integration: whole images through the maps and back.

mod support;

use brown_conrady::image::{DynamicImage, GrayAlphaImage, Rgb, RgbImage};
use brown_conrady::io::{distort_image, undistort_image};
use brown_conrady::maps::OutputCamera;
use brown_conrady::Error;

#[test]
fn distort_then_undistort_restores_the_image() {
    let (w, h) = (200u32, 150u32);
    // Smooth content, so that two bilinear passes change it by little.
    let original = RgbImage::from_fn(w, h, |u, v| {
        Rgb([((u + v) / 2) as u8, v as u8, (255 - u) as u8])
    });
    let cam = support::camera::<f64>([170.0, 170.0, 99.5, 74.5], [-0.2, 0.04, 0.0, 0.0005, 0.0]);
    let same = OutputCamera::same_as(&cam);
    let (distorted, report) =
        distort_image(&cam, &DynamicImage::ImageRgb8(original.clone()), &same).unwrap();
    assert_eq!(report.status(), Ok(()));
    let restored = undistort_image(&cam, &distorted, &same).unwrap();
    let restored = restored.as_rgb8().expect("RGB stays RGB");
    let changed = distorted.as_rgb8().unwrap().get_pixel(10, 10) != original.get_pixel(10, 10);
    assert!(changed, "the distortion moves the corners");
    let mut worst = 0;
    for v in 30..h - 30 {
        for u in 40..w - 40 {
            for c in 0..3 {
                let d = (i32::from(restored.get_pixel(u, v)[c])
                    - i32::from(original.get_pixel(u, v)[c]))
                .abs();
                worst = worst.max(d);
            }
        }
    }
    assert!(worst <= 2, "worst difference {worst} grey levels");
}

#[test]
fn pixel_types_are_kept_or_widened_and_empty_images_refused() {
    let cam = support::camera::<f64>([50.0, 50.0, 15.5, 11.5], [-0.1, 0.0, 0.0, 0.0, 0.0]);
    let same = OutputCamera::same_as(&cam);
    let gray16 = DynamicImage::new_luma16(32, 24);
    assert!(matches!(
        undistort_image(&cam, &gray16, &same).unwrap(),
        DynamicImage::ImageLuma16(_)
    ));
    let rgba32 = DynamicImage::new_rgba32f(32, 24);
    assert!(matches!(
        undistort_image(&cam, &rgba32, &same).unwrap(),
        DynamicImage::ImageRgba32F(_)
    ));
    let gray_alpha = DynamicImage::ImageLumaA8(GrayAlphaImage::new(32, 24));
    assert!(matches!(
        undistort_image(&cam, &gray_alpha, &same).unwrap(),
        DynamicImage::ImageRgba8(_)
    ));
    let empty = DynamicImage::new_rgb8(0, 10);
    assert!(matches!(
        undistort_image(&cam, &empty, &same),
        Err(Error::InvalidArgument { name: "width", .. })
    ));
}
