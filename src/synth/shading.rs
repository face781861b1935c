//! Colours of the city: procedural materials (asphalt with lane markings and crossings,
//! paved sidewalks, facades with window grids, poles and signs) lit by a sun and a sky,
//! with distance fog. Patterns are box-filtered over the pixel footprint so that distant
//! stripes fade to their mean instead of aliasing.

use glam::Vec3;
use image::RgbImage;

use super::city::{City, Hit, Material};
use super::random::{floor, hash2, value_noise, Rng};

/// Lighting and colour grading of one frame.
#[derive(Clone, Debug)]
pub struct Look {
    /// Unit vector towards the sun (world, z up).
    pub sun: Vec3,
    /// Sun colour and strength (linear RGB).
    pub sun_color: Vec3,
    /// Ambient sky light (linear RGB).
    pub ambient: Vec3,
    /// Sky colour at the horizon and at the zenith (linear RGB).
    pub horizon: Vec3,
    /// Sky colour straight up.
    pub zenith: Vec3,
    /// Distance over which fog reaches 63 %, metres.
    pub fog_distance: f32,
    /// Exposure multiplier before the sRGB curve.
    pub exposure: f32,
    /// Seed of the texture noise.
    pub texture_seed: u32,
}

impl Look {
    pub(crate) fn random(rng: &mut Rng) -> Look {
        let elevation = rng.uniform(10.0, 70.0).to_radians();
        let azimuth = rng.uniform(0.0, 360.0).to_radians();
        let sun = Vec3::new(
            elevation.cos() * azimuth.cos(),
            elevation.cos() * azimuth.sin(),
            elevation.sin(),
        );
        let overcast = rng.uniform(0.0, 1.0);
        let warm = rng.uniform(-0.1, 0.15);
        let sun_color = Vec3::new(1.0 + warm, 1.0, 1.0 - warm) * (1.0 - 0.8 * overcast) * 2.2;
        let zenith = Vec3::new(0.15, 0.3, 0.75).lerp(Vec3::splat(0.6), overcast);
        let horizon = Vec3::new(0.65, 0.75, 0.9).lerp(Vec3::splat(0.8), overcast);
        Look {
            sun,
            sun_color,
            ambient: (zenith * 0.5 + horizon * 0.5) * (0.5 + 0.4 * overcast),
            horizon,
            zenith,
            fog_distance: rng.uniform(150.0, 900.0),
            exposure: rng.uniform(0.6, 1.3),
            texture_seed: rng.below(u32::MAX),
        }
    }

    /// The sky seen along `dir`.
    pub(crate) fn sky(&self, dir: Vec3) -> Vec3 {
        let up = dir.z.clamp(0.0, 1.0).sqrt();
        let glow = dir.dot(self.sun).max(0.0).powi(64) * 2.0;
        self.horizon.lerp(self.zenith, up) + self.sun_color * glow
    }
}

/// How much brighter road paint (albedo 0.7) is than the asphalt under it (0.12).
const ROAD_PAINT_OVER_ASPHALT: f32 = 0.7 - 0.12;

/// The colour of the plain walls of [`City::with_buildings`].
const PLAIN_WALL_ALBEDO: Vec3 = Vec3::splat(0.05);

/// Looks of one building, derived from its index.
struct BuildingStyle {
    wall: Vec3,
    glass: Vec3,
    floor_height: f32,
    bay_width: f32,
    window_width: f32,
    window_height: f32,
    texture: Option<usize>,
}

fn building_style(style: u16, seed: u32, textures: usize) -> BuildingStyle {
    let h = |k: i32| hash2(i32::from(style), k, seed);
    const WALLS: [[f32; 3]; 6] = [
        [0.55, 0.53, 0.5],
        [0.45, 0.22, 0.15],
        [0.7, 0.62, 0.48],
        [0.3, 0.32, 0.35],
        [0.8, 0.8, 0.78],
        [0.35, 0.4, 0.5],
    ];
    let base = Vec3::from(WALLS[(h(0) * WALLS.len() as f32) as usize % WALLS.len()]);
    let tint = Vec3::new(h(1), h(2), h(3)) * 0.15 - Vec3::splat(0.075);
    let texture = if textures > 0 && h(9) < 0.4 {
        Some((h(10) * textures as f32) as usize % textures)
    } else {
        None
    };
    BuildingStyle {
        wall: (base + tint).clamp(Vec3::ZERO, Vec3::ONE),
        glass: Vec3::new(0.08, 0.1, 0.14) + Vec3::splat(h(4) * 0.12),
        floor_height: 2.8 + h(5) * 1.4,
        bay_width: 1.6 + h(6) * 2.4,
        window_width: 0.3 + h(7) * 0.45,
        window_height: 0.35 + h(8) * 0.35,
        texture,
    }
}

/// Fraction of `[x - w/2, x + w/2]` covered by the periodic pulse that is on over
/// `[0, duty·period)` of each period: the pattern box-filtered over a footprint `w`.
#[inline]
fn pulse(x: f32, period: f32, duty: f32, w: f32) -> f32 {
    let integral = |u: f32| {
        let k = floor(u / period);
        k * duty * period + (u - k * period).min(duty * period)
    };
    let w = w.max(1e-4);
    ((integral(x + 0.5 * w) - integral(x - 0.5 * w)) / w).clamp(0.0, 1.0)
}

/// A stripe `[a, b]` of a non-periodic coordinate, box-filtered over `w`.
#[inline]
fn band(x: f32, a: f32, b: f32, w: f32) -> f32 {
    let w = w.max(1e-4);
    let lo = (x - 0.5 * w).max(a);
    let hi = (x + 0.5 * w).min(b);
    ((hi - lo) / w).clamp(0.0, 1.0)
}

/// Offset of `x` from the nearest multiple of `pitch`.
#[inline]
fn from_grid_line(x: f32, pitch: f32) -> f32 {
    x - floor(x / pitch + 0.5) * pitch
}

/// Everything shading needs besides the hit.
pub(crate) struct Shader<'a> {
    city: &'a City,
    look: &'a Look,
    textures: &'a [RgbImage],
    buildings: Vec<BuildingStyle>,
}

impl<'a> Shader<'a> {
    pub(crate) fn new(city: &'a City, look: &'a Look, textures: &'a [RgbImage]) -> Shader<'a> {
        let buildings = (0..city.building_count)
            .map(|b| building_style(b, look.texture_seed, textures.len()))
            .collect();
        Shader {
            city,
            look,
            textures,
            buildings,
        }
    }

    /// Linear RGB seen along `dir` given what it hit; `footprint` is the pixel's width per
    /// metre of distance (radians).
    pub(crate) fn shade(&self, dir: Vec3, hit: Option<Hit>, footprint: f32) -> Vec3 {
        let Some(hit) = hit else {
            return self.look.sky(dir);
        };
        let slant = hit.normal.dot(dir).abs().max(0.08);
        let w = hit.distance * footprint / slant;
        let albedo = self.albedo(&hit, w);
        let lambert = hit.normal.dot(self.look.sun).max(0.0);
        let lit = albedo * (self.look.ambient + self.look.sun_color * lambert);
        // 1 - 1/(1 + d + d²/2): close to 1 - exp(-d), without the libm call.
        let d = hit.distance / self.look.fog_distance;
        let fog = 1.0 - 1.0 / (1.0 + d * (1.0 + 0.5 * d));
        lit.lerp(self.look.horizon, fog)
    }

    fn albedo(&self, hit: &Hit, w: f32) -> Vec3 {
        let seed = self.look.texture_seed;
        let p = hit.point;
        let grain = |scale: f32, amount: f32| {
            // Fine grain fades out once a pixel covers several noise cells.
            let fade = (1.0 - w * scale * 0.5).clamp(0.0, 1.0);
            1.0 + amount * fade * (value_noise(p.x * scale, p.y * scale + p.z * scale, seed) - 0.5)
        };
        match hit.material {
            Material::Road => {
                Vec3::splat(0.14) * grain(3.0, 0.5)
                    + Vec3::splat(ROAD_PAINT_OVER_ASPHALT) * self.road_paint(p.x, p.y, w)
            }
            Material::Sidewalk => {
                let tile = 0.5 + hash2(0, 1, seed) * 0.7;
                let joint_x = 1.0 - pulse(p.x, tile, 0.95, w);
                let joint_y = 1.0 - pulse(p.y, tile, 0.95, w);
                let joints = (joint_x + joint_y).min(1.0);
                Vec3::splat(0.42) * grain(2.0, 0.2) * (1.0 - 0.5 * joints)
            }
            Material::Curb => Vec3::splat(0.55) * grain(4.0, 0.2),
            Material::Pole => Vec3::new(0.25, 0.27, 0.28),
            Material::Sign(style) => {
                let h = |k| hash2(i32::from(style), k, seed ^ 0x5151);
                const SIGNS: [[f32; 3]; 4] = [
                    [0.7, 0.05, 0.05],
                    [0.05, 0.2, 0.6],
                    [0.8, 0.7, 0.05],
                    [0.05, 0.4, 0.1],
                ];
                let face = Vec3::from(SIGNS[(h(0) * 4.0) as usize % 4]);
                // White horizontal lettering bands across the face.
                let stripe = pulse(p.z * 5.0, 1.0, 0.3, w * 5.0);
                face.lerp(Vec3::splat(0.85), stripe)
            }
            Material::Roof(_) => Vec3::splat(0.3) * grain(1.0, 0.3),
            Material::Facade(style) => self.facade(style, hit, w),
        }
    }

    /// White paint on the road: dashed centre lines and solid edge lines along both road
    /// directions, and zebra crossings before the intersections.
    fn road_paint(&self, x: f32, y: f32, w: f32) -> f32 {
        let l = &self.city.layout;
        let (dx, dy) = (
            from_grid_line(x, l.block_pitch),
            from_grid_line(y, l.block_pitch),
        );
        let half = l.road_half_width;
        let in_x_road = dx.abs() < half; // a road running along y
        let in_y_road = dy.abs() < half; // a road running along x
        if in_x_road && in_y_road {
            return 0.0; // the intersection itself
        }
        let lines = |across: f32, along: f32, along_gap: f32| {
            let centre = band(across, -0.08, 0.08, w) * pulse(along, 9.0, 0.35, w);
            let edge = band(across.abs(), half - 0.5, half - 0.35, w);
            let crossing = if along_gap > half + 0.5 && along_gap < half + 3.5 {
                pulse(across + 100.0, 1.0, 0.5, w) * band(across.abs(), 0.0, half - 0.6, w)
            } else {
                0.0
            };
            (centre + edge + crossing).min(1.0)
        };
        if in_x_road {
            lines(dx, y, dy.abs())
        } else if in_y_road {
            lines(dy, x, dx.abs())
        } else {
            0.0
        }
    }

    fn facade(&self, style: u16, hit: &Hit, w: f32) -> Vec3 {
        let Some(s) = self.buildings.get(usize::from(style)) else {
            return PLAIN_WALL_ALBEDO;
        };
        let p = hit.point;
        let u = if hit.normal.x.abs() > 0.5 { p.y } else { p.x };
        let v = p.z - self.city.layout.curb_height;
        if let Some(t) = s.texture {
            return sample_photo(&self.textures[t], u / 12.0, v / 12.0);
        }
        let bay = pulse(
            u + s.bay_width * 0.5 * (1.0 - s.window_width),
            s.bay_width,
            s.window_width,
            w,
        );
        let floor = if v < 0.8 {
            0.0
        } else {
            pulse(v - 0.8, s.floor_height, s.window_height, w)
        };
        let window = bay * floor;
        let noise = value_noise(u * 0.5, v * 0.5, self.look.texture_seed ^ 0xFACE);
        let wall = s.wall * (0.85 + 0.3 * noise);
        wall.lerp(s.glass, window)
    }
}

/// Bilinear, repeating lookup of a photo texture at texture coordinates `(u, v)` (one
/// repeat per unit; v up), in linear RGB.
fn sample_photo(image: &RgbImage, u: f32, v: f32) -> Vec3 {
    let (w, h) = (image.width() as f32, image.height() as f32);
    let x = (u.rem_euclid(1.0)) * (w - 1.0);
    let y = (1.0 - v.rem_euclid(1.0)) * (h - 1.0);
    let (x0, y0) = (x.floor() as u32, y.floor() as u32);
    let (x1, y1) = (
        (x0 + 1).min(image.width() - 1),
        (y0 + 1).min(image.height() - 1),
    );
    let (fx, fy) = (x - x0 as f32, y - y0 as f32);
    let texel = |x, y| {
        let p = image.get_pixel(x, y).0;
        let c = Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32) / 255.0;
        c * c
    };
    let top = texel(x0, y0).lerp(texel(x1, y0), fx);
    let bottom = texel(x0, y1).lerp(texel(x1, y1), fx);
    top.lerp(bottom, fy)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pulse_is_the_box_filtered_duty_cycle() {
        // A footprint of whole periods sees the duty cycle exactly.
        assert!((pulse(0.3, 2.0, 0.25, 4.0) - 0.25).abs() < 1e-5);
        // A tiny footprint sees the pattern itself.
        assert!(pulse(0.2, 2.0, 0.25, 1e-3) > 0.999);
        assert!(pulse(1.0, 2.0, 0.25, 1e-3) < 1e-3);
        // Half a footprint over the edge at 0.5 is half covered.
        assert!((pulse(0.5, 2.0, 0.25, 0.2) - 0.5).abs() < 1e-5);
    }

    #[test]
    fn band_covers_its_stripe() {
        assert_eq!(band(0.0, -1.0, 1.0, 0.1), 1.0);
        assert_eq!(band(3.0, -1.0, 1.0, 0.1), 0.0);
        assert!((band(1.0, -1.0, 1.0, 0.2) - 0.5).abs() < 1e-5);
    }
}
