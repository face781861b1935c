//! Real lenses as a camera prior: the measured distortion profiles of the lensfun
//! database (the repository's `training/lensfun.tsv`: 5264 calibrations of 1044
//! rectilinear lenses, CC BY-SA 3.0, read with [`parse_profiles`]), converted to the
//! Brown-Conrady radial terms.
//!
//! lensfun describes a lens at one focal length by a radial polynomial in its own units
//! (radius 1 at half the shorter side of the calibration frame, whose diagonal is the full
//! frame's over the crop factor). [`LensProfile::radial_fit`] turns it into `k1, k2, k3`
//! per *half-diagonal*: with the undistorted radius `Q` in half-diagonals,
//! `Q_d = Q·(1 + k1·Q² + k2·Q⁴ + k3·Q⁶)`, fitted by least squares over the calibration
//! frame, with the magnification at the centre (which Brown-Conrady calls the focal length)
//! fitted too. A camera whose focal length is `f` half-diagonals then has `kᵢ·f^(2i)` as
//! its coefficients ([`RadialFit::at_focal`]).

use crate::{Distortion, Error};

/// The diagonal of the 36 × 24 mm frame that crop factors refer to.
pub const FULL_FRAME_DIAGONAL_MM: f64 = 43.266_615_305_567_87;

/// Points per axis of the quarter frame the fit runs over.
const FIT_GRID: usize = 48;

/// A lensfun distortion model, in lensfun's units (radius 1 at half the shorter side of
/// the calibration frame); each maps the undistorted radius `r` to the distorted one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LensfunModel {
    /// `r·(1 − k1 + k1·r²)`.
    Poly3 {
        /// The cubic term.
        k1: f64,
    },
    /// `r·(1 + k1·r² + k2·r⁴)`.
    Poly5 {
        /// The cubic term.
        k1: f64,
        /// The quintic term.
        k2: f64,
    },
    /// PanoTools' `r·(a·r³ + b·r² + c·r + 1 − a − b − c)`.
    PtLens {
        /// The quartic term.
        a: f64,
        /// The cubic term.
        b: f64,
        /// The quadratic term.
        c: f64,
    },
}

impl LensfunModel {
    /// The distorted radius of the undistorted radius `r`.
    #[must_use]
    pub fn distorted_radius(&self, r: f64) -> f64 {
        match *self {
            LensfunModel::Poly3 { k1 } => r * (1.0 - k1 + k1 * r * r),
            LensfunModel::Poly5 { k1, k2 } => r * (1.0 + r * r * (k1 + k2 * r * r)),
            LensfunModel::PtLens { a, b, c } => r * (1.0 - a - b - c + r * (c + r * (b + r * a))),
        }
    }
}

/// One calibration of the lensfun database: a lens at one focal length.
#[derive(Clone, Debug, PartialEq)]
pub struct LensProfile {
    /// Maker and model.
    pub lens: &'static str,
    /// Crop factor of the camera it was calibrated on.
    pub crop_factor: f64,
    /// Long side over short side of the calibration frame.
    pub aspect: f64,
    /// The focal length, mm.
    pub focal_mm: f64,
    /// The distortion model.
    pub model: LensfunModel,
}

/// A lens profile as Brown-Conrady radial terms per half-diagonal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RadialFit {
    /// `k1, k2, k3` for radii measured in half-diagonals.
    pub k: [f64; 3],
    /// The Brown-Conrady focal length over the profile's (lensfun's undistorted scale): the
    /// fitted magnification at the centre, near 1.
    pub focal_scale: f64,
    /// The largest difference of distorted radius between the fit and the lensfun model
    /// over the calibration frame, in half-diagonals.
    pub max_error: f64,
}

impl RadialFit {
    /// The coefficients of a camera whose focal length is `focal` half-diagonals (the same
    /// distortion in pixels): `kᵢ·focal^(2i)`, no tangential terms.
    #[must_use]
    pub fn at_focal(&self, focal: f64) -> Distortion<f64> {
        let f2 = focal * focal;
        Distortion {
            k1: self.k[0] * f2,
            k2: self.k[1] * f2 * f2,
            k3: self.k[2] * f2 * f2 * f2,
            p1: 0.0,
            p2: 0.0,
        }
    }
}

impl LensProfile {
    /// The nominal focal length in half-diagonals of the frame (the crop factor's frame);
    /// times [`RadialFit::focal_scale`], the Brown-Conrady camera's.
    #[must_use]
    pub fn focal_over_half_diagonal(&self) -> f64 {
        2.0 * self.focal_mm * self.crop_factor / FULL_FRAME_DIAGONAL_MM
    }

    /// The least-squares Brown-Conrady radial terms of this profile over its calibration
    /// frame (a grid of undistorted points, up to the corner), and how far they stray.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] for a profile with a non-positive crop factor, an aspect
    /// below 1, or one the fit cannot represent (a singular system, a magnification at the
    /// centre that is not positive).
    pub fn radial_fit(&self) -> Result<RadialFit, Error> {
        if !(self.crop_factor > 0.0 && self.aspect >= 1.0) {
            return Err(Error::invalid(
                "profile",
                "needs a positive crop factor and an aspect of at least 1",
            ));
        }
        // Half-diagonals per lensfun unit (half the shorter side).
        let unit = 1.0 / (1.0 + self.aspect * self.aspect).sqrt();
        // lensfun's distorted radius of the undistorted radius `q`, both in half-diagonals.
        let lensfun = |q: f64| unit * self.model.distorted_radius(q / unit);
        let (half_w, half_h) = (self.aspect * unit, unit);
        let radii = (0..FIT_GRID * FIT_GRID).map(|i| {
            let (x, y) = (i % FIT_GRID, i / FIT_GRID);
            let at = |j: usize, half: f64| (j as f64 + 0.5) / FIT_GRID as f64 * half;
            at(x, half_w).hypot(at(y, half_h))
        });
        // lensfun(q) ≈ a1·q + a3·q³ + a5·q⁵ + a7·q⁷, with only the powers the model has
        // (poly3 and poly5 are exact; the others stay exactly zero).
        let terms = match self.model {
            LensfunModel::Poly3 { .. } => 2,
            LensfunModel::Poly5 { .. } => 3,
            LensfunModel::PtLens { .. } => 4,
        };
        let (mut normal, mut rhs) = ([[0.0; 4]; 4], [0.0; 4]);
        for q in radii.clone() {
            let basis = [q, q.powi(3), q.powi(5), q.powi(7)];
            let target = lensfun(q);
            for i in 0..terms {
                rhs[i] += basis[i] * target;
                for j in 0..terms {
                    normal[i][j] += basis[i] * basis[j];
                }
            }
        }
        for (i, row) in normal.iter_mut().enumerate().skip(terms) {
            row[i] = 1.0;
        }
        let singular = Error::invalid("profile", "the radial fit is singular");
        let [a1, a3, a5, a7] =
            crate::numeric::cholesky_solve(&normal, &rhs, &[true; 4]).ok_or(singular)?;
        if a1 <= 0.0 {
            return Err(singular);
        }
        let max_error = radii
            .chain([1.0])
            .map(|q| {
                let q2 = q * q;
                (q * (a1 + q2 * (a3 + q2 * (a5 + q2 * a7))) - lensfun(q)).abs()
            })
            .fold(0.0, f64::max);
        // In Brown-Conrady's scale q' = a1·q: Q_d = q'·(1 + k1·q'² + k2·q'⁴ + k3·q'⁶).
        Ok(RadialFit {
            k: [a3 / a1.powi(3), a5 / a1.powi(5), a7 / a1.powi(7)],
            focal_scale: a1,
            max_error,
        })
    }
}

/// Parses a table in the format of the repository's `training/lensfun.tsv` (which
/// `training/lensfun_profiles.py` writes from the lensfun database): `#` comments, a
/// header, then tab-separated `lens, crop, aspect, focal_mm, model, c1, c2, c3`. The table
/// is data under CC BY-SA 3.0 and is not part of the library; training tools read it.
///
/// # Errors
/// [`Error::InvalidArgument`] for a row with the wrong number of fields, a number that does
/// not parse or is not finite, or an unknown model.
pub fn parse_profiles(text: &'static str) -> Result<Vec<LensProfile>, Error> {
    let bad = |what: &'static str| Error::invalid("lens table", what);
    let mut rows = text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.is_empty());
    rows.next().ok_or(bad("has no header"))?;
    rows.map(|row| {
        let fields: Vec<&'static str> = row.split('\t').collect();
        let [lens, crop, aspect, focal, model, c1, c2, c3] = fields[..] else {
            return Err(bad("a row does not have 8 fields"));
        };
        let number = |s: &str| {
            s.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or(bad("a number does not parse"))
        };
        let (c1, c2, c3) = (number(c1)?, number(c2)?, number(c3)?);
        let model = match model {
            "poly3" => LensfunModel::Poly3 { k1: c1 },
            "poly5" => LensfunModel::Poly5 { k1: c1, k2: c2 },
            "ptlens" => LensfunModel::PtLens {
                a: c1,
                b: c2,
                c: c3,
            },
            _ => return Err(bad("an unknown model")),
        };
        Ok(LensProfile {
            lens,
            crop_factor: number(crop)?,
            aspect: number(aspect)?,
            focal_mm: number(focal)?,
            model,
        })
    })
    .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn profile(model: LensfunModel) -> LensProfile {
        LensProfile {
            lens: "test",
            crop_factor: 1.5,
            aspect: 1.5,
            focal_mm: 18.0,
            model,
        }
    }

    #[test]
    fn poly5_is_brown_conrady_in_other_units() {
        let fit = profile(LensfunModel::Poly5 {
            k1: -0.03,
            k2: 0.004,
        })
        .radial_fit()
        .unwrap();
        // Half the shorter side of a 3:2 frame is 1/√(1 + 1.5²) half-diagonals.
        let s2 = 1.0 + 1.5f64 * 1.5;
        assert!((fit.k[0] - (-0.03 * s2)).abs() < 1e-9, "{fit:?}");
        assert!((fit.k[1] - 0.004 * s2 * s2).abs() < 1e-9, "{fit:?}");
        assert!(fit.k[2] == 0.0 && fit.max_error < 1e-12, "{fit:?}");
        assert!((fit.focal_scale - 1.0).abs() < 1e-12);
    }

    #[test]
    fn poly3_moves_the_focal_length() {
        let k1 = -0.05;
        let fit = profile(LensfunModel::Poly3 { k1 }).radial_fit().unwrap();
        // r·(1 − k1 + k1·r²) = r'·(1 + k1/(1 − k1)³·r'²) with r' = (1 − k1)·r.
        let s2 = 1.0 + 1.5f64 * 1.5;
        assert!((fit.focal_scale - (1.0 - k1)).abs() < 1e-12, "{fit:?}");
        assert!(
            (fit.k[0] - k1 / (1.0 - k1).powi(3) * s2).abs() < 1e-9,
            "{fit:?}"
        );
        assert!(fit.max_error < 1e-12, "{fit:?}");
    }

    #[test]
    fn ptlens_odd_terms_are_fitted_closely() {
        // The Canon EF-S 10-22 mm at 10 mm, as lensfun lists it.
        let fit = profile(LensfunModel::PtLens {
            a: 0.01986,
            b: -0.06874,
            c: 0.05166,
        })
        .radial_fit()
        .unwrap();
        // 1.4e-3 half-diagonals, at the corner: 1.5 px of a 1920 × 1080 frame.
        assert!(fit.max_error < 2e-3, "{fit:?}");
        assert!(fit.k[0] < 0.0, "a wide angle is barrel: {fit:?}");
        // A 3x stronger lens is fitted to within 3x the error: the fit is linear.
        let strong = profile(LensfunModel::PtLens {
            a: 3.0 * 0.01986,
            b: -3.0 * 0.06874,
            c: 3.0 * 0.05166,
        })
        .radial_fit()
        .unwrap();
        assert!(
            strong.max_error < 3.5 * fit.max_error.max(1e-6),
            "{strong:?}"
        );
    }

    #[test]
    fn bad_rows_are_errors() {
        for text in [
            "",
            "header\nx\t1\t1.5\t18\tpoly3\t0.1\t0\n",
            "header\nx\t1\t1.5\t18\tpoly7\t0.1\t0\t0\n",
            "header\nx\tNaN\t1.5\t18\tpoly3\t0.1\t0\t0\n",
        ] {
            assert!(parse_profiles(text).is_err(), "{text:?}");
        }
        let bad = LensProfile {
            crop_factor: 0.0,
            ..profile(LensfunModel::Poly3 { k1: 0.0 })
        };
        assert!(bad.radial_fit().is_err());
    }
}
