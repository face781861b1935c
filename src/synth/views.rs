//! Scenes that look like real photographs, seen through a known camera: a planar
//! chessboard at a random pose in front of a textured wall, and real photographs re-imaged
//! (each photo taken as a pinhole view of the world, cropped, scaled and turned at random).
//! Every (sub)pixel of the distorted image is undistorted to its ray, as the street renderer
//! does, so straight lines of the scene are exactly straight in the ideal image.
//!
//! [`PhotoArtifacts`] then gives a view what camera pipelines add: vignetting, sensor
//! noise, a dark frame of a few pixels and JPEG compression.

use glam::DVec2;
use image::RgbImage;

use super::random::Rng;
use crate::{Camera, Criteria, Distortion, Error, ImageSize};

/// Supersampling per axis of [`View::render`].
const SUPERSAMPLING: usize = 3;
/// Grey levels of the chessboard's dark and light squares (before artifacts).
const BOARD_DARK: f32 = 35.0;
const BOARD_LIGHT: f32 = 215.0;
/// The white margin around a board's squares, in squares.
const BOARD_MARGIN_SQUARES: f64 = 0.6;
/// Pixels around the image that a drawn lens's valid domain must hold too.
const DOMAIN_SLACK_PX: u32 = 2;
/// Texels of the wall per normalized unit.
const WALL_TEXELS: f64 = 320.0;

/// What a [`View`] shows.
#[derive(Clone, Debug)]
pub enum ViewScene {
    /// A chessboard of `columns × rows` unit squares with a white margin, its plane at
    /// `rotation · (u, v, 0) + translation` in camera coordinates (board coordinates
    /// centred), in front of a wall at depth `wall_depth` that wears `wall` (repeating).
    Chessboard {
        /// Squares across.
        columns: u32,
        /// Squares down.
        rows: u32,
        /// Board to camera, row-major.
        rotation: [[f64; 3]; 3],
        /// The board centre in camera coordinates.
        translation: [f64; 3],
        /// Depth of the fronto-parallel wall behind the board.
        wall_depth: f64,
        /// The wall's texture.
        wall: RgbImage,
    },
    /// A photograph as a pinhole view: the normalized point `x` shows the photo at pixel
    /// `centre + scale · R(angle) · x`.
    Photo {
        /// The photograph.
        photo: RgbImage,
        /// Photo pixels per normalized unit.
        scale: f64,
        /// Turn of the photo, radians.
        angle: f64,
        /// The photo pixel on the optical axis.
        centre: [f64; 2],
    },
}

/// A scene seen through a camera, at a size.
#[derive(Clone, Debug)]
pub struct View {
    /// The camera, whose valid domain holds the whole image.
    pub camera: Camera<f64>,
    /// The image size.
    pub size: ImageSize,
    /// What it shows.
    pub scene: ViewScene,
}

impl View {
    /// A chessboard of 8-12 × 6-9 squares covering `coverage` of the image width (the
    /// issue's 30-80 %), tilted up to 35° about each axis and turned up to 25° in its
    /// plane, placed at random where it fits; `wall` is the backdrop's texture.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] when `coverage` is not in `(0, 1]` or the wall texture is
    /// empty.
    pub fn chessboard(
        camera: Camera<f64>,
        size: ImageSize,
        coverage: f64,
        wall: RgbImage,
        seed: u64,
    ) -> Result<View, Error> {
        if !(coverage > 0.0 && coverage <= 1.0) {
            return Err(Error::invalid("coverage", "must be in (0, 1]"));
        }
        if wall.width() == 0 || wall.height() == 0 {
            return Err(Error::invalid("wall", "the texture is empty"));
        }
        let mut rng = Rng::new(seed);
        let columns = 8 + rng.below(5);
        let rows = 6 + rng.below(4);
        let degrees = |rng: &mut Rng, max: f64| rng.uniform_f64(-max, max).to_radians();
        let (ax, ay, az) = (
            degrees(&mut rng, 35.0),
            degrees(&mut rng, 35.0),
            degrees(&mut rng, 25.0),
        );
        let rotation = mul(&mul(&rot_x(ax), &rot_y(ay)), &rot_z(az));
        let k = camera.intrinsics();
        let board_width = f64::from(columns) + 2.0 * BOARD_MARGIN_SQUARES;
        let depth = k.fx * board_width / (coverage * f64::from(size.width()));
        // The board centre anywhere its (untilted) outline stays inside the image.
        let slack = |side: u32, f: f64| 0.5 * (1.0 - coverage) * f64::from(side) / f;
        let (sx, sy) = (
            slack(size.width(), k.fx),
            slack(size.height(), k.fy).max(0.0),
        );
        let centre_x = (k.cx - 0.5 * f64::from(size.width() - 1)) / k.fx;
        let centre_y = (k.cy - 0.5 * f64::from(size.height() - 1)) / k.fy;
        let translation = [
            depth * (rng.uniform_f64(-sx, sx) - centre_x),
            depth * (rng.uniform_f64(-sy, sy) - centre_y),
            depth,
        ];
        Ok(View {
            camera,
            size,
            scene: ViewScene::Chessboard {
                columns,
                rows,
                rotation,
                translation,
                wall_depth: 4.0 * depth,
                wall,
            },
        })
    }

    /// `photo` re-imaged through `camera`: the photo is scaled so that it covers the whole
    /// field of view (a crop of 70-100 % of the largest that fits), turned by up to ±8°,
    /// and shifted at random within what stays covered.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] for an empty photo; [`Error::OutOfDomain`] when the image
    /// border cannot be undistorted.
    pub fn photo(
        camera: Camera<f64>,
        size: ImageSize,
        photo: RgbImage,
        seed: u64,
    ) -> Result<View, Error> {
        if photo.width() < 2 || photo.height() < 2 {
            return Err(Error::invalid("photo", "needs at least 2 × 2 pixels"));
        }
        let mut rng = Rng::new(seed);
        let (hx, hy) = normalized_extent(&camera, size)?;
        let angle = rng.uniform_f64(-8.0, 8.0).to_radians();
        let (c, s) = (angle.cos().abs(), angle.sin().abs());
        let (pw, ph) = (
            0.5 * f64::from(photo.width() - 1),
            0.5 * f64::from(photo.height() - 1),
        );
        let fit = (pw / (hx * c + hy * s)).min(ph / (hx * s + hy * c));
        let scale = fit * rng.uniform_f64(0.7, 1.0);
        let (ex, ey) = (scale * (hx * c + hy * s), scale * (hx * s + hy * c));
        let centre = [
            pw + rng.uniform_f64(-1.0, 1.0) * (pw - ex).max(0.0),
            ph + rng.uniform_f64(-1.0, 1.0) * (ph - ey).max(0.0),
        ];
        Ok(View {
            camera,
            size,
            scene: ViewScene::Photo {
                photo,
                scale,
                angle,
                centre,
            },
        })
    }

    /// Renders the view: each pixel averages 3 × 3 rays, each undistorted exactly.
    ///
    /// # Errors
    /// [`Error::OutOfDomain`] or [`Error::NotConverged`] when a pixel cannot be
    /// undistorted (the camera's valid domain must hold the image).
    pub fn render(&self) -> Result<RgbImage, Error> {
        let w = self.size.width() as usize;
        let ss = SUPERSAMPLING;
        let mut image = RgbImage::new(self.size.width(), self.size.height());
        let mut rays = vec![DVec2::ZERO; w * ss * ss];
        let criteria = Criteria::<f64>::default();
        for (y, row) in image.chunks_exact_mut(w * 3).enumerate() {
            super::render::subpixel_rays::<f64>(&mut rays, y, ss);
            self.camera
                .undistort_pixels_in_place(&mut rays, &criteria)
                .status()?;
            for (pixel, chunk) in row.chunks_exact_mut(3).zip(rays.chunks_exact(ss * ss)) {
                let mut sum = [0f32; 3];
                for ideal in chunk {
                    let colour = self.shade(self.camera.to_normalized(*ideal));
                    for c in 0..3 {
                        sum[c] += colour[c];
                    }
                }
                for c in 0..3 {
                    pixel[c] = (sum[c] / (ss * ss) as f32).round().clamp(0.0, 255.0) as u8;
                }
            }
        }
        Ok(image)
    }

    /// The colour the ray through the normalized point `x` sees.
    fn shade(&self, x: DVec2) -> [f32; 3] {
        match &self.scene {
            ViewScene::Chessboard {
                columns,
                rows,
                rotation,
                translation,
                wall_depth,
                wall,
            } => {
                let d = [x.x, x.y, 1.0];
                let normal = [rotation[0][2], rotation[1][2], rotation[2][2]];
                let along = dot(&normal, &d);
                let s = dot(&normal, translation) / along;
                if along.abs() > 1e-9 && s > 0.0 && s < *wall_depth {
                    let p = [
                        s * d[0] - translation[0],
                        s * d[1] - translation[1],
                        s * d[2] - translation[2],
                    ];
                    // Board coordinates: Rᵀ p.
                    let u = rotation[0][0] * p[0] + rotation[1][0] * p[1] + rotation[2][0] * p[2];
                    let v = rotation[0][1] * p[0] + rotation[1][1] * p[1] + rotation[2][1] * p[2];
                    let (hc, hr) = (0.5 * f64::from(*columns), 0.5 * f64::from(*rows));
                    let margin = BOARD_MARGIN_SQUARES;
                    if u.abs() <= hc + margin && v.abs() <= hr + margin {
                        let inside = u.abs() < hc && v.abs() < hr;
                        let dark = inside && ((u + hc).floor() + (v + hr).floor()) as i64 % 2 == 0;
                        let g = if dark { BOARD_DARK } else { BOARD_LIGHT };
                        return [g, g, 0.97 * g];
                    }
                }
                // The fronto-parallel wall.
                sample_repeating(wall, x.x * WALL_TEXELS, x.y * WALL_TEXELS)
            }
            ViewScene::Photo {
                photo,
                scale,
                angle,
                centre,
            } => {
                let (c, s) = (angle.cos(), angle.sin());
                let px = centre[0] + scale * (c * x.x - s * x.y);
                let py = centre[1] + scale * (s * x.x + c * x.y);
                sample_clamped(photo, px, py)
            }
        }
    }
}

/// The largest |x| and |y| of the normalized points of the image border.
fn normalized_extent(camera: &Camera<f64>, size: ImageSize) -> Result<(f64, f64), Error> {
    let (w, h) = (f64::from(size.width()), f64::from(size.height()));
    let steps = 64;
    let mut border = Vec::with_capacity(4 * steps);
    for i in 0..steps {
        let t = i as f64 / (steps - 1) as f64;
        border.push(DVec2::new(-0.5 + t * w, -0.5));
        border.push(DVec2::new(-0.5 + t * w, h - 0.5));
        border.push(DVec2::new(-0.5, -0.5 + t * h));
        border.push(DVec2::new(w - 0.5, -0.5 + t * h));
    }
    camera
        .undistort_pixels_in_place(&mut border, &Criteria::default())
        .status()?;
    Ok(border.iter().fold((0.0f64, 0.0f64), |(mx, my), &p| {
        let n = camera.to_normalized(p);
        (mx.max(n.x.abs()), my.max(n.y.abs()))
    }))
}

fn dot(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn mul(a: &[[f64; 3]; 3], b: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    core::array::from_fn(|i| core::array::from_fn(|j| (0..3).map(|k| a[i][k] * b[k][j]).sum()))
}

fn rot_x(a: f64) -> [[f64; 3]; 3] {
    let (c, s) = (a.cos(), a.sin());
    [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]
}

fn rot_y(a: f64) -> [[f64; 3]; 3] {
    let (c, s) = (a.cos(), a.sin());
    [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]
}

fn rot_z(a: f64) -> [[f64; 3]; 3] {
    let (c, s) = (a.cos(), a.sin());
    [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
}

/// Bilinear lookup with the border repeated outward.
fn sample_clamped(image: &RgbImage, x: f64, y: f64) -> [f32; 3] {
    let (w, h) = (image.width() as i64, image.height() as i64);
    bilinear(image, x, y, |i, n| i.clamp(0, n - 1), w, h)
}

/// Bilinear lookup of a texture that repeats.
fn sample_repeating(image: &RgbImage, x: f64, y: f64) -> [f32; 3] {
    let (w, h) = (image.width() as i64, image.height() as i64);
    bilinear(image, x, y, |i, n| i.rem_euclid(n), w, h)
}

fn bilinear(
    image: &RgbImage,
    x: f64,
    y: f64,
    wrap: impl Fn(i64, i64) -> i64,
    w: i64,
    h: i64,
) -> [f32; 3] {
    let (x0, y0) = (x.floor(), y.floor());
    let (ax, ay) = ((x - x0) as f32, (y - y0) as f32);
    let (x0, y0) = (x0 as i64, y0 as i64);
    let at = |i: i64, j: i64| image.get_pixel(wrap(i, w) as u32, wrap(j, h) as u32).0;
    let (a, b, c, d) = (
        at(x0, y0),
        at(x0 + 1, y0),
        at(x0, y0 + 1),
        at(x0 + 1, y0 + 1),
    );
    core::array::from_fn(|k| {
        let top = f32::from(a[k]) * (1.0 - ax) + f32::from(b[k]) * ax;
        let bottom = f32::from(c[k]) * (1.0 - ax) + f32::from(d[k]) * ax;
        top * (1.0 - ay) + bottom * ay
    })
}

/// What a camera pipeline adds to a photo.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PhotoArtifacts {
    /// Light lost at the image corners (0: none, 1: black), falling off as `r⁴`.
    pub vignetting: f32,
    /// Standard deviation of the sensor noise, grey levels.
    pub noise_sigma: f32,
    /// Width of the dark frame on every side, pixels (0 for none).
    pub frame_px: u32,
    /// Grey level of the frame.
    pub frame_level: u8,
    /// JPEG quality (1-100), or 0 for no compression.
    pub jpeg_quality: u8,
}

impl PhotoArtifacts {
    /// Artifacts drawn from the ranges of real camera output: vignetting 0.2-0.6, noise
    /// 1-3 levels, a 1-3 px frame of level 0-20, JPEG quality 70-90.
    #[must_use]
    pub fn random(seed: u64) -> PhotoArtifacts {
        let mut rng = Rng::new(seed);
        PhotoArtifacts {
            vignetting: rng.uniform(0.2, 0.6),
            noise_sigma: rng.uniform(1.0, 3.0),
            frame_px: 1 + rng.below(3),
            frame_level: rng.below(21) as u8,
            jpeg_quality: 70 + rng.below(21) as u8,
        }
    }

    /// Applies the artifacts (noise drawn from `seed`) and returns the image as a decoder
    /// would read it back.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] for a JPEG quality above 100 or a vignetting outside
    /// `[0, 1]`.
    pub fn apply(&self, image: &RgbImage, seed: u64) -> Result<RgbImage, Error> {
        if self.jpeg_quality > 100 {
            return Err(Error::invalid("jpeg_quality", "must be at most 100"));
        }
        if !(0.0..=1.0).contains(&self.vignetting) {
            return Err(Error::invalid("vignetting", "must be in [0, 1]"));
        }
        crate::error::ensure_finite("noise_sigma", self.noise_sigma)?;
        let mut rng = Rng::new(seed);
        let (w, h) = image.dimensions();
        let (cx, cy) = (0.5 * (w as f32 - 1.0), 0.5 * (h as f32 - 1.0));
        let corner2 = (cx * cx + cy * cy).max(1.0);
        let mut out = image.clone();
        for (x, y, pixel) in out.enumerate_pixels_mut() {
            let (dx, dy) = (x as f32 - cx, y as f32 - cy);
            let r2 = (dx * dx + dy * dy) / corner2;
            let gain = 1.0 - self.vignetting * r2 * r2;
            let frame = x < self.frame_px
                || y < self.frame_px
                || x + self.frame_px >= w
                || y + self.frame_px >= h;
            for c in pixel.0.iter_mut() {
                let noise = self.noise_sigma * rng.normal() as f32;
                let v = if frame {
                    f32::from(self.frame_level) + noise
                } else {
                    f32::from(*c) * gain + noise
                };
                *c = v.round().clamp(0.0, 255.0) as u8;
            }
        }
        if self.jpeg_quality == 0 {
            return Ok(out);
        }
        let mut bytes = Vec::new();
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, self.jpeg_quality)
            .encode_image(&out)
            .map_err(|_| Error::invalid("image", "JPEG encoding failed"))?;
        Ok(image::load_from_memory(&bytes)
            .map_err(|_| Error::invalid("image", "JPEG decoding failed"))?
            .to_rgb8())
    }
}

/// A barrel lens as real ones are: the image corner displaced by `corner_fraction` of the
/// width (the 1-5 %), k2 and k3 in the proportions of calibrated lenses
/// (`k2 ≈ −0.1…−0.5 · k1`, `|k3|` below `0.1 · |k1|` at 70° on 4:3, the same shape over
/// the image at other fields of view), tangential terms below 2e-3, on
/// `pinhole` (its focal length and principal point kept). Its displacement grows from the
/// principal point out to every corner, as a barrel lens's does: at wide fields of view a
/// large `k2` can bring the corner back while the image between folds outward, and such a
/// lens is refused rather than passed off as one that moves the corner a few per cent.
///
/// # Errors
/// [`Error::OutOfDomain`] when no such lens keeps the image in its valid domain, or none
/// with a growing displacement reaches the corner displacement asked for.
pub fn barrel_lens(
    pinhole: &Camera<f64>,
    size: ImageSize,
    corner_fraction: f64,
    seed: u64,
) -> Result<Camera<f64>, Error> {
    let mut rng = Rng::new(seed);
    // The proportions hold over the image, per half-diagonal as lens databases give them
    // (k_n in normalized units scale by the corner radius to the power 2n): the same
    // lens shape at every field of view, from k2 ≈ 0.1-0.5 · |k1| and |k3| below
    // 0.1 · |k1| at 70° on 4:3.
    let corner = corner_radius(pinhole, size);
    let per_diagonal = |n: i32| corner.powi(-2 * n);
    let (at70, ratio2, ratio3) = (0.766, rng.uniform_f64(0.1, 0.5), rng.uniform_f64(-0.1, 0.1));
    let shape = Distortion {
        k1: -per_diagonal(1),
        k2: ratio2 * at70 * per_diagonal(2),
        k3: ratio3 * at70 * at70 * per_diagonal(3),
        p1: rng.uniform_f64(-2e-3, 2e-3),
        p2: rng.uniform_f64(-2e-3, 2e-3),
    };
    let target = corner_fraction * f64::from(size.width());
    let with_scale = |scale: f64| {
        pinhole.with_distortion(Distortion {
            k1: shape.k1 * scale,
            k2: shape.k2 * scale,
            k3: shape.k3 * scale,
            p1: shape.p1,
            p2: shape.p2,
        })
    };
    // Bisection on the radial scale for the corner's displacement.
    let (mut lo, mut hi) = (0.0f64, 3.0f64);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        let camera = with_scale(mid)?;
        match corner_displacement(&camera, size) {
            Some(d)
                if d < target
                    && camera.covers_with_margin(size, DOMAIN_SLACK_PX)
                    && displacement_grows(&camera, size) =>
            {
                lo = mid;
            }
            _ => hi = mid,
        }
    }
    let camera = with_scale(lo)?;
    let reached = corner_displacement(&camera, size).is_some_and(|d| d > (1.0 - 1e-6) * target);
    if camera.covers_with_margin(size, DOMAIN_SLACK_PX) && reached {
        Ok(camera)
    } else {
        Err(Error::OutOfDomain)
    }
}

/// The normalized radius of the image corner farthest from the principal point of
/// `pinhole`.
fn corner_radius(pinhole: &Camera<f64>, size: ImageSize) -> f64 {
    size.corner_pixels()
        .iter()
        .map(|&c| pinhole.to_normalized(c).length())
        .fold(0.0, f64::max)
}

/// Points sampled on each ray from the principal point to a corner by
/// [`displacement_grows`].
const RAY_SAMPLES: usize = 32;

/// Whether the radial undistortion displacement of `camera` (its tangential terms left
/// out: they add a displacement whose direction turns, so its length alone may dip) grows
/// from the principal point out along the rays to all four corners of the image.
fn displacement_grows(camera: &Camera<f64>, size: ImageSize) -> bool {
    let criteria = Criteria::default();
    let Ok(camera) = camera.with_distortion(Distortion {
        p1: 0.0,
        p2: 0.0,
        ..*camera.distortion()
    }) else {
        return false;
    };
    let k = camera.intrinsics();
    let centre = glam::DVec2::new(k.cx, k.cy);
    size.corner_pixels().iter().all(|&corner| {
        let mut last = 0.0;
        (1..=RAY_SAMPLES).all(|i| {
            let p = centre + (corner - centre) * (i as f64 / RAY_SAMPLES as f64);
            let Ok(s) = camera.undistort_pixel(p, &criteria) else {
                return false;
            };
            let d = (s.point - p).length();
            // Allowing for the inverse's rounding, a millionth of a pixel.
            let grows = d + 1e-6 >= last;
            last = d;
            grows
        })
    })
}

/// How far the farthest image corner moves when undistorted, pixels; `None` when one
/// cannot be.
#[must_use]
pub fn corner_displacement(camera: &Camera<f64>, size: ImageSize) -> Option<f64> {
    if !camera.image_in_domain(size) {
        return None;
    }
    let criteria = Criteria::default();
    size.corner_pixels()
        .iter()
        .map(|&c| {
            camera
                .undistort_pixel(c, &criteria)
                .ok()
                .map(|s| (s.point - c).length())
        })
        .try_fold(0.0f64, |m, d| d.map(|d| m.max(d)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pinhole(size: ImageSize) -> Camera<f64> {
        Camera::from_hfov(70.0, size, 321.0, 238.0).unwrap()
    }

    #[test]
    fn the_barrel_lens_displaces_the_corner_as_asked() {
        let size = ImageSize::new(640, 480).unwrap();
        for hfov in [45.0, 70.0, 100.0] {
            let pinhole = Camera::from_hfov(hfov, size, 321.0, 238.0).unwrap();
            for (i, fraction) in [0.01, 0.03, 0.05].into_iter().enumerate() {
                let camera = barrel_lens(&pinhole, size, fraction, i as u64).unwrap();
                let d = corner_displacement(&camera, size).unwrap();
                assert!((d / 640.0 - fraction).abs() < 1e-6, "{d} at {hfov}°");
                let k = camera.distortion();
                assert!(k.k1 < 0.0 && k.k2 > 0.0 && k.p1.abs() < 2e-3);
                // A barrel lens at every field of view: no fold between centre and corner.
                assert!(displacement_grows(&camera, size), "{k:?} at {hfov}°");
            }
        }
    }

    #[test]
    fn a_lens_whose_displacement_turns_back_is_seen() {
        // At 96° on 4:3 this k2 brings the corner back in while the image between folds.
        let size = ImageSize::new(640, 480).unwrap();
        let pinhole = Camera::from_hfov(96.0, size, 319.5, 239.5).unwrap();
        let folding = pinhole
            .with_distortion(Distortion {
                k1: -0.03,
                k2: 0.0101,
                k3: 0.0015,
                p1: 0.0,
                p2: 0.0,
            })
            .unwrap();
        assert!(!displacement_grows(&folding, size));
        let barrel = pinhole
            .with_distortion(Distortion {
                k2: 0.0,
                k3: 0.0,
                ..*folding.distortion()
            })
            .unwrap();
        assert!(displacement_grows(&barrel, size));
    }

    #[test]
    fn a_board_and_a_photo_render_and_artifacts_frame_them() {
        let size = ImageSize::new(160, 120).unwrap();
        let camera = barrel_lens(&pinhole(size), size, 0.03, 1).unwrap();
        let wall = RgbImage::from_fn(8, 8, |x, y| {
            image::Rgb([(x * 30) as u8, (y * 30) as u8, 90])
        });
        let board = View::chessboard(camera, size, 0.6, wall.clone(), 3)
            .unwrap()
            .render()
            .unwrap();
        // The board's dark and light squares are both there.
        let lumas: Vec<u8> = board.pixels().map(|p| p.0[0]).collect();
        assert!(lumas.iter().any(|&v| v < 45) && lumas.iter().any(|&v| v > 205));
        let photo = View::photo(camera, size, wall, 4)
            .unwrap()
            .render()
            .unwrap();
        assert_eq!(photo.dimensions(), (160, 120));
        let artifacts = PhotoArtifacts {
            vignetting: 0.5,
            noise_sigma: 0.0,
            frame_px: 2,
            frame_level: 5,
            jpeg_quality: 0,
        };
        let framed = artifacts.apply(&board, 9).unwrap();
        assert_eq!(framed.get_pixel(1, 60).0, [5, 5, 5]);
        assert_eq!(framed.get_pixel(80, 118).0, [5, 5, 5]);
        assert!(artifacts.apply(&board, 9).unwrap() == framed);
        let jpeg = PhotoArtifacts {
            jpeg_quality: 80,
            ..artifacts
        };
        assert_eq!(jpeg.apply(&board, 9).unwrap().dimensions(), (160, 120));
        assert!(View::chessboard(camera, size, 0.0, board.clone(), 1).is_err());
    }
}
