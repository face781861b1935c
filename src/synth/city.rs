//! The procedural city: a grid of blocks separated by roads, each block a raised sidewalk
//! with box buildings, poles and signs on it; rays find the nearest surface by walking the
//! block grid (2-D DDA), so a frame costs a few box tests per pixel whatever the city size.

use glam::{Vec2, Vec3};

use super::random::Rng;

/// What a ray hit, for shading.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Material {
    /// The road surface (z = 0), with lane markings and crossings.
    Road,
    /// The top of a block's raised sidewalk.
    Sidewalk,
    /// The vertical face of a curb.
    Curb,
    /// A building wall, with its window grid.
    Facade(u16),
    /// A building roof.
    Roof(u16),
    /// A street-light pole.
    Pole,
    /// A sign panel.
    Sign(u16),
}

/// One axis-aligned box of the city and its material.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Solid {
    pub min: Vec3,
    pub max: Vec3,
    /// Index of the building or sign (its style); unused for curbs and poles.
    pub style: u16,
    pub kind: SolidKind,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum SolidKind {
    Block,
    Building,
    Pole,
    Sign,
}

/// The surface a ray hit.
#[derive(Clone, Copy, Debug)]
pub struct Hit {
    /// Distance along the (unit) ray, metres.
    pub distance: f32,
    /// Where, in world coordinates (z up), metres.
    pub point: Vec3,
    /// The outward normal of the face.
    pub normal: Vec3,
    /// What was hit.
    pub material: Material,
}

/// Layout constants of one city.
#[derive(Clone, Copy, Debug)]
pub struct CityLayout {
    /// Distance between road centre lines, metres.
    pub block_pitch: f32,
    /// Half the width of a road (kerb to kerb), metres.
    pub road_half_width: f32,
    /// Height of the sidewalk above the road, metres.
    pub curb_height: f32,
    /// Width of the sidewalk in front of the buildings, metres.
    pub sidewalk_width: f32,
}

/// A generated city around the origin.
#[derive(Clone, Debug)]
pub struct City {
    pub(crate) layout: CityLayout,
    /// Side of a cell of the ray walk, metres (the block pitch, for a generated city).
    cell_size: f32,
    /// World position of the corner of cell (0, 0).
    grid_origin: Vec2,
    /// Cells span `[-radius, radius]` in x and y.
    radius: i32,
    /// Per cell, the range of its groups in `groups`.
    cells: Vec<(u32, u32)>,
    /// Bounding boxes of runs of solids (the sidewalk, the buildings, a row of poles), so
    /// that a ray skips a whole row it misses.
    groups: Vec<Group>,
    pub(crate) solids: Vec<Solid>,
    /// The top of the tallest solid, metres: rays climbing above it hit nothing more.
    max_height: f32,
    /// How many building styles were drawn.
    pub(crate) building_count: u16,
    /// How many sign styles were drawn.
    pub(crate) sign_count: u16,
}

/// The bounding box of the solids `start..end`.
#[derive(Clone, Copy, Debug)]
struct Group {
    min: Vec3,
    max: Vec3,
    start: u32,
    end: u32,
}

/// The style of the plain walls of [`City::with_buildings`].
pub(crate) const PLAIN_WALL: u16 = u16::MAX;

/// Most blocks generated from the centre block in each direction.
pub const CITY_RADIUS_BLOCKS: i32 = 5;

impl City {
    /// Draws a city: block size, road width, and per block a number of buildings of random
    /// footprint and height, poles with signs along the kerb.
    pub(crate) fn random(rng: &mut Rng) -> City {
        let layout = CityLayout {
            block_pitch: rng.uniform(36.0, 70.0),
            road_half_width: rng.uniform(4.0, 9.0),
            curb_height: rng.uniform(0.1, 0.2),
            sidewalk_width: rng.uniform(1.5, 4.0),
        };
        let radius = CITY_RADIUS_BLOCKS;
        let side = (2 * radius + 1) as usize;
        let mut city = City {
            layout,
            cell_size: layout.block_pitch,
            grid_origin: Vec2::ZERO,
            radius,
            cells: Vec::with_capacity(side * side),
            groups: Vec::new(),
            solids: Vec::new(),
            max_height: 0.0,
            building_count: 0,
            sign_count: 0,
        };
        for j in -radius..=radius {
            for i in -radius..=radius {
                let start = city.groups.len() as u32;
                city.fill_block(i, j, rng);
                city.cells.push((start, city.groups.len() as u32));
            }
        }
        city.max_height = city.solids.iter().fold(0.0, |h, s| h.max(s.max.z));
        city
    }

    /// A city of just the road plane and the given buildings (`(min, max)` corners,
    /// metres), with plain walls: a known scene for tests and demonstrations. Layout
    /// matters only for the road markings.
    #[must_use]
    pub fn with_buildings(layout: CityLayout, buildings: &[(Vec3, Vec3)]) -> City {
        let solids: Vec<Solid> = buildings
            .iter()
            .map(|&(a, b)| Solid {
                min: a.min(b),
                max: a.max(b),
                style: PLAIN_WALL,
                kind: SolidKind::Building,
            })
            .collect();
        let mut city = City {
            layout,
            cell_size: layout.block_pitch,
            grid_origin: Vec2::ZERO,
            radius: 0,
            cells: vec![(0, 0)],
            groups: Vec::new(),
            solids: Vec::new(),
            max_height: 0.0,
            building_count: 0,
            sign_count: 0,
        };
        // One cell centred on the origin and holding the whole scene.
        let extent = solids.iter().fold(1.0f32, |e, s| {
            e.max(s.min.abs().max_element())
                .max(s.max.abs().max_element())
        });
        city.cell_size = 4.0 * extent;
        city.grid_origin = Vec2::splat(-2.0 * extent);
        city.solids = solids;
        let mut start = 0;
        city.close_group(&mut start);
        city.cells[0] = (0, city.groups.len() as u32);
        city.max_height = city.solids.iter().fold(0.0, |h, s| h.max(s.max.z));
        city
    }

    /// The solids of block (i, j): the raised sidewalk, buildings in rows along its edges,
    /// and poles with signs near its kerbs. Everything stays inside the block's footprint,
    /// which the ray walk relies on.
    fn fill_block(&mut self, i: i32, j: i32, rng: &mut Rng) {
        let l = self.layout;
        let lo = Vec2::new(i as f32, j as f32) * l.block_pitch + Vec2::splat(l.road_half_width);
        let hi = Vec2::new(i as f32 + 1.0, j as f32 + 1.0) * l.block_pitch
            - Vec2::splat(l.road_half_width);
        let mut start = self.solids.len();
        self.solids.push(Solid {
            min: lo.extend(0.0),
            max: hi.extend(l.curb_height),
            style: 0,
            kind: SolidKind::Block,
        });
        self.close_group(&mut start);
        // Building lots: the block minus the sidewalk, cut into a grid of 1-3 by 1-3 lots,
        // each built with some probability, set back a little from the sidewalk.
        let inner_lo = lo + Vec2::splat(l.sidewalk_width);
        let inner_hi = hi - Vec2::splat(l.sidewalk_width);
        let (nx, ny) = (1 + rng.below(3), 1 + rng.below(3));
        let lot = (inner_hi - inner_lo) / Vec2::new(nx as f32, ny as f32);
        for a in 0..nx {
            for b in 0..ny {
                if rng.uniform(0.0, 1.0) < 0.12 {
                    continue;
                }
                let cell_lo = inner_lo + lot * Vec2::new(a as f32, b as f32);
                let gap = Vec2::new(rng.uniform(0.0, 0.15), rng.uniform(0.0, 0.15)) * lot;
                let min = cell_lo + gap * 0.5;
                let max = cell_lo + lot - gap * 0.5;
                let height = if rng.uniform(0.0, 1.0) < 0.15 {
                    rng.uniform(30.0, 80.0)
                } else {
                    rng.uniform(6.0, 28.0)
                };
                self.solids.push(Solid {
                    min: min.extend(l.curb_height),
                    max: max.extend(l.curb_height + height),
                    style: self.building_count,
                    kind: SolidKind::Building,
                });
                self.building_count = self.building_count.wrapping_add(1);
            }
        }
        self.close_group(&mut start);
        // Street lights along the two kerbs facing -x and -y, a sign on some of them.
        let spacing = rng.uniform(12.0, 25.0);
        let kerb_inset = 0.5;
        for side in 0..2 {
            let length = if side == 0 { hi.y - lo.y } else { hi.x - lo.x };
            let count = (length / spacing) as i32;
            for n in 0..count {
                let along = (n as f32 + 0.5) * length / count as f32;
                let c = if side == 0 {
                    Vec2::new(lo.x + kerb_inset, lo.y + along)
                } else {
                    Vec2::new(lo.x + along, lo.y + kerb_inset)
                };
                let half = rng.uniform(0.06, 0.12);
                let height = rng.uniform(3.5, 8.0);
                self.solids.push(Solid {
                    min: (c - Vec2::splat(half)).extend(l.curb_height),
                    max: (c + Vec2::splat(half)).extend(l.curb_height + height),
                    style: 0,
                    kind: SolidKind::Pole,
                });
                if rng.uniform(0.0, 1.0) < 0.35 {
                    let (w, h) = (rng.uniform(0.5, 1.2), rng.uniform(0.4, 1.0));
                    let z0 = l.curb_height + rng.uniform(2.0, (height - h).max(2.2));
                    // A thin panel just in front of the pole, facing the road.
                    let (min, max) = if side == 0 {
                        (
                            Vec2::new(c.x - half - 0.04, c.y - w * 0.5),
                            Vec2::new(c.x - half, c.y + w * 0.5),
                        )
                    } else {
                        (
                            Vec2::new(c.x - w * 0.5, c.y - half - 0.04),
                            Vec2::new(c.x + w * 0.5, c.y - half),
                        )
                    };
                    self.solids.push(Solid {
                        min: min.extend(z0),
                        max: max.extend(z0 + h),
                        style: self.sign_count,
                        kind: SolidKind::Sign,
                    });
                    self.sign_count = self.sign_count.wrapping_add(1);
                }
            }
            self.close_group(&mut start);
        }
    }

    /// Ends the group of the solids from `start` on (if any) and starts the next.
    fn close_group(&mut self, start: &mut usize) {
        let members = &self.solids[*start..];
        if let Some(first) = members.first() {
            let (min, max) = members.iter().fold((first.min, first.max), |(lo, hi), s| {
                (lo.min(s.min), hi.max(s.max))
            });
            self.groups.push(Group {
                min,
                max,
                start: *start as u32,
                end: self.solids.len() as u32,
            });
        }
        *start = self.solids.len();
    }

    /// The nearest surface along the ray `origin + t·dir` (`dir` a unit vector), out to
    /// `max_distance`; `None` is sky.
    pub fn trace(&self, origin: Vec3, dir: Vec3, max_distance: f32) -> Option<Hit> {
        let ground_t = if dir.z < 0.0 {
            -origin.z / dir.z
        } else {
            f32::INFINITY
        };
        let escape_t = if dir.z > 0.0 {
            (self.max_height - origin.z).max(0.0) / dir.z
        } else {
            f32::INFINITY
        };
        let limit = ground_t.min(max_distance).min(escape_t);
        if let Some(hit) = self.walk_cells(origin, dir, limit) {
            return Some(hit);
        }
        if ground_t <= max_distance {
            let point = origin + dir * ground_t;
            return Some(Hit {
                distance: ground_t,
                point,
                normal: Vec3::Z,
                material: Material::Road,
            });
        }
        None
    }

    /// Walks the block grid cell by cell (Amanatides and Woo) and returns the first hit
    /// with `t <= limit`.
    fn walk_cells(&self, origin: Vec3, dir: Vec3, limit: f32) -> Option<Hit> {
        let pitch = self.cell_size;
        let p = (Vec2::new(origin.x, origin.y) - self.grid_origin) / pitch;
        let (mut ix, mut iy) = (p.x.floor() as i32, p.y.floor() as i32);
        let step_x = if dir.x >= 0.0 { 1 } else { -1 };
        let step_y = if dir.y >= 0.0 { 1 } else { -1 };
        let delta = |d: f32| {
            if d == 0.0 {
                f32::INFINITY
            } else {
                pitch / d.abs()
            }
        };
        let (dx, dy) = (delta(dir.x), delta(dir.y));
        let first = |pos: f32, cell: i32, step: i32, d: f32| {
            if d == 0.0 {
                f32::INFINITY
            } else {
                let edge = if step > 0 { cell + 1 } else { cell } as f32;
                (edge - pos) * pitch / d
            }
        };
        let mut next_x = first(p.x, ix, step_x, dir.x);
        let mut next_y = first(p.y, iy, step_y, dir.y);
        let inv = dir.recip();
        let mut t_enter = 0.0f32;
        while t_enter <= limit {
            if ix.abs() > self.radius || iy.abs() > self.radius {
                return None;
            }
            let cell = ((iy + self.radius) * (2 * self.radius + 1) + ix + self.radius) as usize;
            let (first, last) = self.cells[cell];
            let mut best: Option<(f32, usize, Vec3)> = None;
            for group in &self.groups[first as usize..last as usize] {
                let bound = best.map_or(limit, |b| b.0);
                if !box_entered_within(origin, inv, group.min, group.max, bound) {
                    continue;
                }
                for k in group.start as usize..group.end as usize {
                    let solid = &self.solids[k];
                    if let Some((t, normal)) = intersect_box(origin, dir, inv, solid.min, solid.max)
                    {
                        if t <= limit && best.is_none_or(|(bt, _, _)| t < bt) {
                            best = Some((t, k, normal));
                        }
                    }
                }
            }
            if let Some((t, k, normal)) = best {
                let solid = &self.solids[k];
                return Some(Hit {
                    distance: t,
                    point: origin + dir * t,
                    normal,
                    material: material_of(solid, normal),
                });
            }
            if next_x < next_y {
                t_enter = next_x;
                next_x += dx;
                ix += step_x;
            } else {
                t_enter = next_y;
                next_y += dy;
                iy += step_y;
            }
        }
        None
    }
}

fn material_of(solid: &Solid, normal: Vec3) -> Material {
    let top = normal.z > 0.5;
    match solid.kind {
        SolidKind::Block if top => Material::Sidewalk,
        SolidKind::Block => Material::Curb,
        SolidKind::Building if top => Material::Roof(solid.style),
        SolidKind::Building => Material::Facade(solid.style),
        SolidKind::Pole => Material::Pole,
        SolidKind::Sign => Material::Sign(solid.style),
    }
}

/// Whether the ray (given by its direction's reciprocal) meets the box at some distance
/// in `(0, bound]`, entering or already inside.
#[inline]
fn box_entered_within(origin: Vec3, inv: Vec3, min: Vec3, max: Vec3, bound: f32) -> bool {
    let t0 = (min - origin) * inv;
    let t1 = (max - origin) * inv;
    let t_near = t0.min(t1).max_element();
    let t_far = t0.max(t1).min_element();
    t_near <= t_far && t_far > 0.0 && t_near <= bound
}

/// Slab test: the entry distance and face normal of a ray that starts outside the box.
/// `inv` is `dir.recip()`.
#[inline]
fn intersect_box(origin: Vec3, dir: Vec3, inv: Vec3, min: Vec3, max: Vec3) -> Option<(f32, Vec3)> {
    let t0 = (min - origin) * inv;
    let t1 = (max - origin) * inv;
    let near = t0.min(t1);
    let far = t0.max(t1);
    let t_near = near.max_element();
    let t_far = far.min_element();
    if !(t_near <= t_far && t_far > 0.0 && t_near > 0.0) {
        return None;
    }
    let normal = if t_near == near.x {
        Vec3::new(-dir.x.signum(), 0.0, 0.0)
    } else if t_near == near.y {
        Vec3::new(0.0, -dir.y.signum(), 0.0)
    } else {
        Vec3::new(0.0, 0.0, -dir.z.signum())
    };
    Some((t_near, normal))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_hit_reports_entry_face() {
        let inv = Vec3::X.recip();
        let (t, n) = intersect_box(
            Vec3::new(-5.0, 0.5, 0.5),
            Vec3::X,
            inv,
            Vec3::ZERO,
            Vec3::ONE,
        )
        .unwrap();
        assert!((t - 5.0).abs() < 1e-6 && n == Vec3::NEG_X);
        let miss = intersect_box(
            Vec3::new(-5.0, 2.0, 0.5),
            Vec3::X,
            inv,
            Vec3::ZERO,
            Vec3::ONE,
        );
        assert!(miss.is_none());
    }

    #[test]
    fn walk_finds_the_same_hit_as_testing_every_solid() {
        let city = City::random(&mut Rng::new(7));
        let mut rng = Rng::new(8);
        let origin = Vec3::new(0.3, 5.0, 1.5);
        for _ in 0..2000 {
            let dir = Vec3::new(
                rng.uniform(-1.0, 1.0),
                rng.uniform(-1.0, 1.0),
                rng.uniform(-0.5, 0.3),
            )
            .normalize();
            let walked = city.trace(origin, dir, 400.0).map(|h| h.distance);
            let mut brute: Option<f32> = None;
            for s in &city.solids {
                if let Some((t, _)) = intersect_box(origin, dir, dir.recip(), s.min, s.max) {
                    if t <= 400.0 && brute.is_none_or(|b| t < b) {
                        brute = Some(t);
                    }
                }
            }
            let ground = if dir.z < 0.0 {
                -origin.z / dir.z
            } else {
                f32::INFINITY
            };
            let expected = match brute {
                Some(b) if b <= ground => Some(b),
                _ if ground <= 400.0 => Some(ground),
                _ => None,
            };
            match (walked, expected) {
                (Some(a), Some(b)) => assert!((a - b).abs() < 1e-3, "{a} vs {b}"),
                (None, None) => {}
                other => panic!("walk {other:?} for dir {dir}"),
            }
        }
    }
}
