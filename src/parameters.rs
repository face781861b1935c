//! The camera as the paper's network sees it: eight numbers in a fixed order, and their
//! normalization, with the normalized-parameter MSE of the paper's Table 1.
//!
//! Layer: the core. Uses [`crate::camera`]; the network (`estimator`, feature `onnx`)
//! and the data generator read and write it.

use crate::{Camera, Distortion, Error, ImageSize};

/// How many numbers [`CameraParameters`] holds.
pub const PARAMETER_COUNT: usize = 8;

/// One of the eight numbers of a camera as the network predicts it (and, but for the H-FOV,
/// as the plumb-line refinement frees them): the one list of parameter names.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Parameter {
    /// Horizontal field of view (radians in [`CameraParameters`]).
    Hfov,
    /// First radial coefficient.
    K1,
    /// Second radial coefficient.
    K2,
    /// Third radial coefficient.
    K3,
    /// First tangential coefficient.
    P1,
    /// Second tangential coefficient.
    P2,
    /// Principal point, x (a fraction of the width in [`CameraParameters`]).
    Cx,
    /// Principal point, y (a fraction of the height in [`CameraParameters`]).
    Cy,
}

impl Parameter {
    /// All eight, in the order of [`CameraParameters`] (the network's output order).
    pub const ALL: [Parameter; PARAMETER_COUNT] = [
        Parameter::Hfov,
        Parameter::K1,
        Parameter::K2,
        Parameter::K3,
        Parameter::P1,
        Parameter::P2,
        Parameter::Cx,
        Parameter::Cy,
    ];

    /// The short name: `hfov`, `k1`, `k2`, `k3`, `p1`, `p2`, `cx`, `cy` (as the
    /// refinement reports the parameters it determined).
    #[must_use]
    pub const fn name(self) -> &'static str {
        self.names().0
    }

    /// The name of the network's value, with its unit: `hfov_rad`, `k1` … `p2`,
    /// `cx_over_width`, `cy_over_height` (the model file's `parameter_names`).
    #[must_use]
    pub const fn network_name(self) -> &'static str {
        self.names().1
    }

    /// The position in [`CameraParameters`] (and in a normalization or a `sigma` array).
    #[must_use]
    pub const fn index(self) -> usize {
        self as usize
    }

    const fn names(self) -> (&'static str, &'static str) {
        match self {
            Parameter::Hfov => ("hfov", "hfov_rad"),
            Parameter::K1 => ("k1", "k1"),
            Parameter::K2 => ("k2", "k2"),
            Parameter::K3 => ("k3", "k3"),
            Parameter::P1 => ("p1", "p1"),
            Parameter::P2 => ("p2", "p2"),
            Parameter::Cx => ("cx", "cx_over_width"),
            Parameter::Cy => ("cy", "cy_over_height"),
        }
    }
}

/// The network names of the parameters ([`Parameter::network_name`]), in order: the output
/// order of the authors' network.
pub const PARAMETER_NAMES: [&str; PARAMETER_COUNT] = {
    let mut names = [""; PARAMETER_COUNT];
    let mut i = 0;
    while i < PARAMETER_COUNT {
        names[i] = Parameter::ALL[i].network_name();
        i += 1;
    }
    names
};

/// `[hfov (radians), k1, k2, k3, p1, p2, cx / width, cy / height]` of a camera with square
/// pixels (`fx = fy`), as the network predicts them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraParameters(pub [f64; PARAMETER_COUNT]);

impl core::ops::Index<Parameter> for CameraParameters {
    type Output = f64;
    fn index(&self, p: Parameter) -> &f64 {
        &self.0[p.index()]
    }
}

impl core::ops::IndexMut<Parameter> for CameraParameters {
    fn index_mut(&mut self, p: Parameter) -> &mut f64 {
        &mut self.0[p.index()]
    }
}

impl CameraParameters {
    /// The parameters of `camera` for images of `size` (the H-FOV comes from `fx`).
    #[must_use]
    pub fn from_camera(camera: &Camera<f64>, size: ImageSize) -> CameraParameters {
        let k = camera.intrinsics();
        let d = camera.distortion();
        CameraParameters([
            camera.hfov_deg(size.width()).to_radians(),
            d.k1,
            d.k2,
            d.k3,
            d.p1,
            d.p2,
            k.cx / f64::from(size.width()),
            k.cy / f64::from(size.height()),
        ])
    }

    /// The camera back: `fx = fy = (width / 2) / tan(hfov / 2)`, principal point in pixels.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] for a non-finite value or an H-FOV outside (0°, 180°).
    pub fn to_camera(&self, size: ImageSize) -> Result<Camera<f64>, Error> {
        let [hfov, k1, k2, k3, p1, p2, cx, cy] = self.0;
        let pinhole = Camera::from_hfov(
            hfov.to_degrees(),
            size,
            cx * f64::from(size.width()),
            cy * f64::from(size.height()),
        )?;
        pinhole.with_distortion(Distortion { k1, k2, k3, p1, p2 })
    }
}

/// Per-parameter affine normalization `(value - mean) / scale`: the network's targets.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParameterNormalization {
    /// Subtracted first.
    pub mean: [f64; PARAMETER_COUNT],
    /// Divided by next (positive).
    pub scale: [f64; PARAMETER_COUNT],
}

/// Smallest scale [`ParameterNormalization::from_samples`] returns, so a parameter that
/// never varies (k3 with the others zero, say) does not divide by zero.
pub const MIN_PARAMETER_SCALE: f64 = 1e-6;

impl ParameterNormalization {
    /// Checks that every mean is finite and every scale positive and finite.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] naming `mean` or `scale`.
    pub fn validate(&self) -> Result<(), Error> {
        if !self.mean.iter().all(|m| m.is_finite()) {
            return Err(Error::invalid("mean", "must be finite"));
        }
        if !self.scale.iter().all(|s| s.is_finite() && *s > 0.0) {
            return Err(Error::invalid("scale", "must be positive and finite"));
        }
        Ok(())
    }

    /// The mean and standard deviation of each parameter over `samples` (floored at
    /// [`MIN_PARAMETER_SCALE`]).
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] for no samples or a non-finite value.
    pub fn from_samples<I>(samples: I) -> Result<ParameterNormalization, Error>
    where
        I: IntoIterator<Item = CameraParameters>,
    {
        let (mut n, mut sum, mut sum_sq) = (0usize, [0.0; PARAMETER_COUNT], [0.0; PARAMETER_COUNT]);
        for CameraParameters(p) in samples {
            for i in 0..PARAMETER_COUNT {
                if !p[i].is_finite() {
                    return Err(Error::invalid("samples", "must be finite"));
                }
                sum[i] += p[i];
                sum_sq[i] += p[i] * p[i];
            }
            n += 1;
        }
        if n == 0 {
            return Err(Error::invalid("samples", "must not be empty"));
        }
        let mut out = ParameterNormalization {
            mean: [0.0; PARAMETER_COUNT],
            scale: [1.0; PARAMETER_COUNT],
        };
        for i in 0..PARAMETER_COUNT {
            let mean = sum[i] / n as f64;
            let variance = (sum_sq[i] / n as f64 - mean * mean).max(0.0);
            out.mean[i] = mean;
            out.scale[i] = crate::Real::sqrt(variance).max(MIN_PARAMETER_SCALE);
        }
        Ok(out)
    }

    /// `(value - mean) / scale`, per parameter.
    #[must_use]
    pub fn normalize(&self, p: &CameraParameters) -> [f64; PARAMETER_COUNT] {
        core::array::from_fn(|i| (p.0[i] - self.mean[i]) / self.scale[i])
    }

    /// `value · scale + mean`, per parameter: the way back from the network's output.
    #[must_use]
    pub fn denormalize(&self, normalized: &[f64; PARAMETER_COUNT]) -> CameraParameters {
        CameraParameters(core::array::from_fn(|i| {
            normalized[i] * self.scale[i] + self.mean[i]
        }))
    }

    /// The paper's normalized-parameter MSE: the mean over the eight parameters of the
    /// squared difference of the normalized truth and estimate.
    ///
    /// # Errors
    /// As [`ParameterNormalization::validate`].
    pub fn mse(&self, truth: &CameraParameters, estimate: &CameraParameters) -> Result<f64, Error> {
        self.validate()?;
        let (a, b) = (self.normalize(truth), self.normalize(estimate));
        Ok(a.iter()
            .zip(&b)
            .map(|(x, y)| (x - y) * (x - y))
            .sum::<f64>()
            / PARAMETER_COUNT as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parameters_are_named_once_in_the_network_order() {
        for (i, p) in Parameter::ALL.iter().enumerate() {
            assert_eq!(p.index(), i);
        }
        assert_eq!(
            PARAMETER_NAMES,
            [
                "hfov_rad",
                "k1",
                "k2",
                "k3",
                "p1",
                "p2",
                "cx_over_width",
                "cy_over_height"
            ]
        );
        let short: [&str; PARAMETER_COUNT] = Parameter::ALL.map(Parameter::name);
        assert_eq!(short, ["hfov", "k1", "k2", "k3", "p1", "p2", "cx", "cy"]);
    }

    #[test]
    fn camera_parameters_read_and_write_by_name() {
        let size = ImageSize::new(640, 480).unwrap();
        let camera = Camera::from_hfov(70.0, size, 330.0, 236.0)
            .unwrap()
            .with_distortion(Distortion {
                k1: -0.2,
                p2: 1e-3,
                ..Distortion::NONE
            })
            .unwrap();
        let mut p = CameraParameters::from_camera(&camera, size);
        assert_eq!(p[Parameter::K1], -0.2);
        assert_eq!(p[Parameter::P2], 1e-3);
        assert_eq!(p[Parameter::Cx], 330.0 / 640.0);
        assert!((p[Parameter::Hfov] - 70f64.to_radians()).abs() < 1e-12);
        p[Parameter::K1] = -0.1;
        let back = p.to_camera(size).unwrap();
        assert_eq!(back.distortion().k1, -0.1);
        assert_eq!(back.intrinsics().cy, 236.0);
    }
}
