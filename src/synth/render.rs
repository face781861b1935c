//! Rendering a city through a Brown-Conrady camera: one ray per distorted (sub)pixel,
//! through the inverse model, so the image has exactly the camera's distortion.

use glam::{Mat3, Vec2, Vec3};
use image::RgbImage;

use super::city::City;
use super::random::Rng;
use super::shading::{Look, Shader};
use crate::{Camera, Criteria, Error, ImageSize};

/// Where the camera stands and how it is turned. World axes: x east, y north, z up,
/// metres. At zero angles the camera looks north (+y), level, its image x axis east.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// Camera centre.
    pub position: Vec3,
    /// Heading, degrees counter-clockwise from north seen from above.
    pub yaw_deg: f32,
    /// Tilt about the image x axis, degrees; positive looks up.
    pub pitch_deg: f32,
    /// Rotation about the optical axis, degrees.
    pub roll_deg: f32,
}

impl Pose {
    /// A camera on a vehicle: in a lane of a road, 1-2 m up, any heading, pitch within
    /// ±6° and roll within ±4°.
    pub(crate) fn random(city: &City, rng: &mut Rng) -> Pose {
        let l = &city.layout;
        let across = rng.uniform(-l.road_half_width + 1.0, l.road_half_width - 1.0);
        let along = rng.uniform(0.0, l.block_pitch);
        let position = if rng.below(2) == 0 {
            Vec3::new(across, along, 0.0)
        } else {
            Vec3::new(along, across, 0.0)
        };
        Pose {
            position: position + Vec3::Z * rng.uniform(1.0, 2.0),
            yaw_deg: rng.uniform(0.0, 360.0),
            pitch_deg: rng.uniform(-6.0, 6.0),
            roll_deg: rng.uniform(-4.0, 4.0),
        }
    }

    /// The rotation taking camera coordinates (OpenCV: x right, y down, z forward) to
    /// world coordinates.
    #[must_use]
    pub fn camera_to_world(&self) -> Mat3 {
        let level = Mat3::from_cols(Vec3::X, Vec3::NEG_Z, Vec3::Y);
        Mat3::from_rotation_z(self.yaw_deg.to_radians())
            * level
            * Mat3::from_rotation_x(-self.pitch_deg.to_radians())
            * Mat3::from_rotation_z(self.roll_deg.to_radians())
    }
}

/// How a frame is rendered.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderOptions {
    /// Rays per pixel along each axis (1 is one ray through the pixel centre; 2 averages
    /// a 2×2 grid).
    pub supersampling: u32,
    /// Standard deviation of the sensor noise added to each channel, in 8-bit levels.
    pub noise_sigma: f32,
    /// Rays that hit nothing nearer than this see the sky, metres.
    pub max_distance: f32,
}

impl Default for RenderOptions {
    /// One ray per pixel, noise of 2 levels, 1 km view.
    fn default() -> Self {
        RenderOptions {
            supersampling: 1,
            noise_sigma: 2.0,
            max_distance: 1000.0,
        }
    }
}

/// One scene: a city, the camera's pose in it and the light.
#[derive(Clone, Debug)]
pub struct Scene {
    /// The buildings, roads and street furniture.
    pub city: City,
    /// Where the camera stands.
    pub pose: Pose,
    /// Sun, sky, fog and exposure.
    pub look: Look,
}

impl Scene {
    /// A random scene, deterministic for the generator's state.
    pub(crate) fn random(rng: &mut Rng) -> Scene {
        let city = City::random(rng);
        let pose = Pose::random(&city, rng);
        let look = Look::random(rng);
        Scene { city, pose, look }
    }

    /// A random scene for `seed`. (Datasets draw theirs from a stream of the dataset seed
    /// and the image index instead; see [`super::DatasetConfig::sample`].)
    #[must_use]
    pub fn from_seed(seed: u64) -> Scene {
        Scene::random(&mut Rng::new(seed))
    }

    /// Renders the scene as `camera` sees it, at `size`: every (sub)pixel is undistorted
    /// to its ray. `textures` are photos that some facades wear (may be empty). `noise`
    /// seeds the sensor noise.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] for bad options (zero supersampling, negative or
    /// non-finite noise or distance) or a camera that cannot be converted to `f32`;
    /// [`Error::OutOfDomain`] or [`Error::NotConverged`] when some pixel of the image
    /// cannot be undistorted (draw cameras with [`Camera::image_in_domain`] true).
    pub fn render(
        &self,
        camera: &Camera<f64>,
        size: ImageSize,
        options: &RenderOptions,
        textures: &[RgbImage],
        noise_seed: u64,
    ) -> Result<RgbImage, Error> {
        if options.supersampling == 0 || options.supersampling > 8 {
            return Err(Error::invalid("supersampling", "must be in 1..=8"));
        }
        crate::error::ensure_finite("noise_sigma", options.noise_sigma)?;
        if options.noise_sigma < 0.0 {
            return Err(Error::invalid("noise_sigma", "must not be negative"));
        }
        crate::error::ensure_positive("max_distance", options.max_distance)?;
        let camera32 = camera.convert::<f32>()?;
        let rotation = self.pose.camera_to_world();
        let shader = Shader::new(&self.city, &self.look, textures);
        let ss = options.supersampling as usize;
        let footprint = 1.0 / (camera32.intrinsics().fx * ss as f32);
        let encode = SrgbEncoder::new(self.look.exposure / (ss * ss) as f32);
        let mut noise = Rng::new(noise_seed);
        let width = size.width() as usize;
        let mut image = RgbImage::new(size.width(), size.height());
        let mut rays = vec![Vec2::ZERO; width * ss * ss];
        let criteria = Criteria::<f32>::default();
        for (y, row) in image.chunks_exact_mut(width * 3).enumerate() {
            subpixel_rays::<f32>(&mut rays, y, ss);
            camera32
                .undistort_pixels_in_place(&mut rays, &criteria)
                .status()?;
            for (pixel, chunk) in row.chunks_exact_mut(3).zip(rays.chunks_exact(ss * ss)) {
                let mut sum = Vec3::ZERO;
                for ideal in chunk {
                    let n = camera32.to_normalized(*ideal);
                    let dir = (rotation * n.extend(1.0)).normalize();
                    let hit = self
                        .city
                        .trace(self.pose.position, dir, options.max_distance);
                    sum += shader.shade(dir, hit, footprint);
                }
                let grain = sensor_noise(&mut noise, options.noise_sigma);
                for c in 0..3 {
                    pixel[c] = encode.encode(sum[c], grain[c]);
                }
            }
        }
        Ok(image)
    }
}

/// Fills `rays` with the `ss × ss` subpixel centres of each pixel of row `y`, pixel by
/// pixel (pixel centres at integer coordinates).
pub(super) fn subpixel_rays<T: crate::Real>(rays: &mut [T::Vec2], y: usize, ss: usize) {
    let n = T::from_f64(ss as f64);
    let half = T::HALF;
    for (x, chunk) in rays.chunks_exact_mut(ss * ss).enumerate() {
        for (k, ray) in chunk.iter_mut().enumerate() {
            let (i, j) = (T::from_f64((k % ss) as f64), T::from_f64((k / ss) as f64));
            *ray = T::vec2(
                T::from_f64(x as f64) + (i + half) / n - half,
                T::from_f64(y as f64) + (j + half) / n - half,
            );
        }
    }
}

/// Triangular noise of standard deviation `sigma` per channel, from two random words.
fn sensor_noise(rng: &mut Rng, sigma: f32) -> [f32; 3] {
    if sigma == 0.0 {
        return [0.0; 3];
    }
    let (a, b) = (rng.inner().next_u64(), rng.inner().next_u64());
    let unit = |w: u64, s: u32| ((w >> s) & 0xFFFF) as f32 * (1.0 / 65536.0);
    // The sum of two uniforms minus one has variance 1/6.
    let scale = sigma * 6f32.sqrt();
    [
        (unit(a, 0) + unit(a, 16) - 1.0) * scale,
        (unit(a, 32) + unit(a, 48) - 1.0) * scale,
        (unit(b, 0) + unit(b, 16) - 1.0) * scale,
    ]
}

/// Linear light → 8-bit sRGB by table.
struct SrgbEncoder {
    scale: f32,
    table: Vec<f32>,
}

const SRGB_TABLE_SIZE: usize = 4096;

impl SrgbEncoder {
    fn new(exposure: f32) -> SrgbEncoder {
        let table = (0..SRGB_TABLE_SIZE)
            .map(|i| {
                let v = i as f32 / (SRGB_TABLE_SIZE - 1) as f32;
                let s = if v <= 0.003_130_8 {
                    12.92 * v
                } else {
                    1.055 * v.powf(1.0 / 2.4) - 0.055
                };
                s * 255.0
            })
            .collect();
        SrgbEncoder {
            scale: exposure * (SRGB_TABLE_SIZE - 1) as f32,
            table,
        }
    }

    #[inline]
    fn encode(&self, linear: f32, noise: f32) -> u8 {
        let index = (linear * self.scale).clamp(0.0, (SRGB_TABLE_SIZE - 1) as f32) as usize;
        (self.table[index] + noise + 0.5).clamp(0.0, 255.0) as u8
    }
}
