//! The robustness transforms of the paper's Table 1 (feature `synth`): Gaussian blur, motion
//! blur, gamma and pixel dropout, on 8-bit images of interleaved channels, seeded where
//! random. They degrade an image's pixels; geometry is the camera's.

use crate::remap::ImageMut;
use crate::sampler::SplitMix64;
use crate::Error;

/// One degradation of the paper's Table 1 with its parameters (what the paper calls a
/// transform; the name says it changes pixels, not geometry).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Degradation {
    /// Gaussian blur of standard deviation `sigma` pixels (kernel radius `⌈3σ⌉`).
    GaussianBlur {
        /// Standard deviation, pixels.
        sigma: f32,
    },
    /// Average along a segment of `length` pixels at `angle_deg` (0 is horizontal).
    MotionBlur {
        /// Segment length, pixels.
        length: f32,
        /// Direction, degrees.
        angle_deg: f32,
    },
    /// `v ↦ 255·(v/255)^gamma`.
    Gamma {
        /// The exponent.
        gamma: f32,
    },
    /// Sets a random `fraction` of the pixels to black (all channels).
    Dropout {
        /// Fraction of the pixels, in `[0, 1]`.
        fraction: f32,
    },
}

/// Which transform [`Degradation::random`] draws.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DegradationKind {
    /// σ uniform in [0.5, 2] px.
    GaussianBlur,
    /// Length uniform in [3, 15] px, any angle.
    MotionBlur,
    /// γ log-uniform in [0.5, 2].
    Gamma,
    /// Fraction uniform in [0.01, 0.1].
    Dropout,
}

impl Degradation {
    /// A transform of `kind` with parameters drawn from the documented ranges.
    pub fn random(kind: DegradationKind, rng: &mut SplitMix64) -> Degradation {
        let mut uniform = |lo: f64, hi: f64| (lo + (hi - lo) * rng.next_f64()) as f32;
        match kind {
            DegradationKind::GaussianBlur => Degradation::GaussianBlur {
                sigma: uniform(0.5, 2.0),
            },
            DegradationKind::MotionBlur => Degradation::MotionBlur {
                length: uniform(3.0, 15.0),
                angle_deg: uniform(0.0, 180.0),
            },
            DegradationKind::Gamma => Degradation::Gamma {
                gamma: 2f32.powf(uniform(-1.0, 1.0)),
            },
            DegradationKind::Dropout => Degradation::Dropout {
                fraction: uniform(0.01, 0.1),
            },
        }
    }

    /// Applies the transform in place; `rng` drives the random ones (dropout).
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] for a bad layout or a parameter out of range (negative or
    /// non-finite σ, length or γ; a fraction outside `[0, 1]`).
    pub fn apply(&self, image: &mut ImageMut<'_, u8>, rng: &mut SplitMix64) -> Result<(), Error> {
        crate::remap::check_layout(
            image.width,
            image.height,
            image.stride,
            image.channels,
            image.data.len(),
        )?;
        let positive = |name: &'static str, v: f32| {
            if v.is_finite() && v >= 0.0 {
                Ok(v)
            } else {
                Err(Error::invalid(name, "must be finite and not negative"))
            }
        };
        match *self {
            Degradation::GaussianBlur { sigma } => {
                let sigma = positive("sigma", sigma)?;
                let radius = (3.0 * sigma).ceil() as i32;
                let weights: Vec<f32> = (-radius..=radius)
                    .map(|i| (-(i * i) as f32 / (2.0 * sigma * sigma).max(1e-12)).exp())
                    .collect();
                convolve_axis(image, &weights, Axis::X);
                convolve_axis(image, &weights, Axis::Y);
                Ok(())
            }
            Degradation::MotionBlur { length, angle_deg } => {
                let length = positive("length", length)?;
                if !angle_deg.is_finite() {
                    return Err(Error::invalid("angle_deg", "must be finite"));
                }
                let steps = length.ceil().max(1.0) as i32;
                let (dx, dy) = (angle_deg.to_radians().cos(), angle_deg.to_radians().sin());
                let taps: Vec<(f32, f32, f32)> = (0..=steps)
                    .map(|k| {
                        let t = length * (k as f32 / steps as f32 - 0.5);
                        (t * dx, t * dy, 1.0)
                    })
                    .collect();
                convolve(image, &taps)
            }
            Degradation::Gamma { gamma } => {
                let gamma = positive("gamma", gamma)?;
                let table: Vec<u8> = (0..256)
                    .map(|v| (255.0 * (v as f32 / 255.0).powf(gamma) + 0.5) as u8)
                    .collect();
                for_each_row(image, |row| {
                    row.iter_mut().for_each(|v| *v = table[usize::from(*v)])
                });
                Ok(())
            }
            Degradation::Dropout { fraction } => {
                if !(0.0..=1.0).contains(&fraction) {
                    return Err(Error::invalid("fraction", "must lie in [0, 1]"));
                }
                let channels = image.channels as usize;
                let threshold = (f64::from(fraction) * (1u64 << 53) as f64) as u64;
                for_each_row(image, |row| {
                    for px in row.chunks_exact_mut(channels) {
                        if rng.next_u64() >> 11 < threshold {
                            px.fill(0);
                        }
                    }
                });
                Ok(())
            }
        }
    }
}

/// Calls `f` on the used part of every row.
fn for_each_row(image: &mut ImageMut<'_, u8>, mut f: impl FnMut(&mut [u8])) {
    let row = image.width as usize * image.channels as usize;
    for r in image
        .data
        .chunks_mut(image.stride)
        .take(image.height as usize)
    {
        f(&mut r[..row]);
    }
}

/// The direction of a one-dimensional convolution.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Axis {
    X,
    Y,
}

/// Replaces the image by the normalized weighted sum of its pixels at the integer offsets
/// `-r..=r` along `axis` (`weights` has `2r + 1` entries), with replicated borders: the
/// integer-tap case of [`convolve`], the same sums in the same order, without the bilinear
/// lookups.
fn convolve_axis(image: &mut ImageMut<'_, u8>, weights: &[f32], axis: Axis) {
    let (w, h, c) = (
        image.width as usize,
        image.height as usize,
        image.channels as usize,
    );
    let radius = (weights.len() / 2) as isize;
    let total: f32 = weights.iter().sum();
    let stride = image.stride;
    let src: Vec<u8> = image.data.to_vec();
    let (len, step) = match axis {
        Axis::X => (w, c),
        Axis::Y => (h, stride),
    };
    let mut sums = vec![0f32; w * c];
    let clamped = |along: usize, k: usize| {
        (along as isize + k as isize - radius).clamp(0, len as isize - 1) as usize
    };
    for v in 0..h {
        sums.fill(0.0);
        match axis {
            Axis::X => {
                for (u, px) in sums.chunks_exact_mut(c).enumerate() {
                    for (k, &wt) in weights.iter().enumerate() {
                        let at = v * stride + clamped(u, k) * step;
                        for (ch, sum) in px.iter_mut().enumerate() {
                            *sum += wt * f32::from(src[at + ch]);
                        }
                    }
                }
            }
            // Whole rows at a time (the same sums in the same order, cache-friendly).
            Axis::Y => {
                for (k, &wt) in weights.iter().enumerate() {
                    let at = clamped(v, k) * step;
                    for (sum, &s) in sums.iter_mut().zip(&src[at..at + w * c]) {
                        *sum += wt * f32::from(s);
                    }
                }
            }
        }
        let row = &mut image.data[v * stride..v * stride + w * c];
        for (out, sum) in row.iter_mut().zip(&sums) {
            *out = (sum / total + 0.5) as u8;
        }
    }
}

/// Replaces the image by the normalized weighted sum of its bilinear samples at the offsets
/// `(dx, dy)` of `taps` (weights `w`), with replicated borders.
fn convolve(image: &mut ImageMut<'_, u8>, taps: &[(f32, f32, f32)]) -> Result<(), Error> {
    let (w, h, c) = (
        image.width as usize,
        image.height as usize,
        image.channels as usize,
    );
    let total: f32 = taps.iter().map(|t| t.2).sum();
    let src: Vec<u8> = image.data.to_vec();
    let stride = image.stride;
    let at = |x: f32, y: f32, ch: usize| {
        let x = x.clamp(0.0, (w - 1) as f32);
        let y = y.clamp(0.0, (h - 1) as f32);
        let (x0, y0) = (x.floor() as usize, y.floor() as usize);
        let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
        let (ax, ay) = (x - x0 as f32, y - y0 as f32);
        let p = |xx: usize, yy: usize| f32::from(src[yy * stride + xx * c + ch]);
        (1.0 - ay) * ((1.0 - ax) * p(x0, y0) + ax * p(x1, y0))
            + ay * ((1.0 - ax) * p(x0, y1) + ax * p(x1, y1))
    };
    for v in 0..h {
        for u in 0..w {
            for ch in 0..c {
                let sum: f32 = taps
                    .iter()
                    .map(|&(dx, dy, wt)| wt * at(u as f32 + dx, v as f32 + dy, ch))
                    .sum();
                image.data[v * stride + u * c + ch] = (sum / total + 0.5) as u8;
            }
        }
    }
    Ok(())
}

/// The old name of [`Degradation`].
#[deprecated(note = "renamed Degradation: it degrades pixels, it is not a geometric transform")]
pub type Transform = Degradation;

/// The old name of [`DegradationKind`].
#[deprecated(note = "renamed DegradationKind")]
pub type TransformKind = DegradationKind;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axis_convolution_equals_the_general_one_with_integer_taps() {
        let (w, h) = (13usize, 9usize);
        let stride = w * 3 + 2;
        let mut rng = SplitMix64::new(3);
        let data: Vec<u8> = (0..stride * h).map(|_| rng.next_u64() as u8).collect();
        let weights = [0.2f32, 1.0, 3.0, 1.0, 0.5];
        for axis in [Axis::X, Axis::Y] {
            let (mut a, mut b) = (data.clone(), data.clone());
            fn image(d: &mut [u8], w: usize, h: usize, stride: usize) -> ImageMut<'_, u8> {
                ImageMut {
                    data: d,
                    width: w as u32,
                    height: h as u32,
                    stride,
                    channels: 3,
                }
            }
            convolve_axis(&mut image(&mut a, w, h, stride), &weights, axis);
            let taps: Vec<(f32, f32, f32)> = (-2..=2)
                .zip(weights)
                .map(|(i, wt)| match axis {
                    Axis::X => (i as f32, 0.0, wt),
                    Axis::Y => (0.0, i as f32, wt),
                })
                .collect();
            convolve(&mut image(&mut b, w, h, stride), &taps).unwrap();
            assert_eq!(a, b);
        }
    }
}
