//! The two floating-point precisions, behind one sealed trait.
//!
//! glam makes `Vec2` and `DVec2` separate concrete types from one code template. This crate
//! keeps the math in one generic body instead, over [`Real`], which only `f32` and `f64`
//! implement: rustfmt, clippy and rustdoc then see every line of it, and the public types
//! read as `Camera<f32>` / `Camera<f64>`. The float functions come from `std` or from
//! `libm`, chosen once here, as glam's private `math` module does.

use core::fmt::Debug;
use core::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

#[cfg(not(any(feature = "std", feature = "libm")))]
compile_error!("brown-conrady needs a math backend: enable the `std` feature (default) or `libm`");

mod sealed {
    pub trait Sealed {}
    impl Sealed for f32 {}
    impl Sealed for f64 {}
}

/// A floating-point precision the library is written for: `f32` or `f64`.
///
/// Sealed: it cannot be implemented outside this crate. Its associated types are glam's
/// point and matrix types of the same precision.
pub trait Real:
    sealed::Sealed
    + Copy
    + Debug
    + Default
    + PartialEq
    + PartialOrd
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
    + Send
    + Sync
    + 'static
{
    /// glam's 2-D vector of this precision (`Vec2` or `DVec2`).
    type Vec2: Copy + Debug + PartialEq + Send + Sync + 'static;
    /// glam's 2×2 matrix of this precision (`Mat2` or `DMat2`).
    type Mat2: Copy + Debug + PartialEq + Send + Sync + 'static;

    /// 0.
    const ZERO: Self;
    /// 1.
    const ONE: Self;
    /// 2.
    const TWO: Self;
    /// 0.5.
    const HALF: Self;
    /// Machine epsilon.
    const EPSILON: Self;
    /// Positive infinity.
    const INFINITY: Self;
    /// Not a number.
    const NAN: Self;
    /// π.
    const PI: Self;
    /// Default tolerance of the inverse model, in pixels: 1e-12 (f64) or 1e-4 (f32).
    const UNDISTORT_TOLERANCE_PX: Self;
    /// Default tolerance of the interval bisection, in pixels: 1e-9 (f64) or 1e-3 (f32).
    const INTERVAL_TOLERANCE_PX: Self;

    /// Converts from `f64`, rounding to nearest for `f32`.
    fn from_f64(v: f64) -> Self;
    /// Converts an integer, rounding to nearest (exactly what going through `f64` gives, in
    /// one instruction on an `f32`-only FPU).
    fn from_u32(v: u32) -> Self;
    /// As [`Real::from_u32`], for indices.
    fn from_usize(v: usize) -> Self;
    /// Converts from `f32` (exactly).
    fn from_f32(v: f32) -> Self;
    /// Converts to `f32`, rounding to nearest.
    fn to_f32(self) -> f32;
    /// Converts to `f64` (exact).
    fn to_f64(self) -> f64;
    /// Square root.
    fn sqrt(self) -> Self;
    /// Cube root.
    fn cbrt(self) -> Self;
    /// Absolute value.
    fn abs(self) -> Self;
    /// Cosine.
    fn cos(self) -> Self;
    /// Arc cosine.
    fn acos(self) -> Self;
    /// Tangent.
    fn tan(self) -> Self;
    /// Arc tangent.
    fn atan(self) -> Self;
    /// Neither NaN nor infinite.
    fn is_finite(self) -> bool;
    /// Not a number.
    fn is_nan(self) -> bool;
    /// Rounds to the nearest integer, ties to even (as `cvRound`), in the default rounding
    /// mode and without `std`.
    fn round_ties_even(self) -> Self;
    /// Largest integer not above `self`.
    fn floor(self) -> Self;
    /// Builds a point.
    fn vec2(x: Self, y: Self) -> Self::Vec2;
    /// Splits a point into its coordinates.
    fn xy(v: Self::Vec2) -> (Self, Self);
    /// Builds a matrix from its rows `[[m00, m01], [m10, m11]]`.
    fn mat2(m00: Self, m01: Self, m10: Self, m11: Self) -> Self::Mat2;
}

/// Implements [`Real`] for one float type; the only place the two precisions differ.
macro_rules! impl_real {
    ($t:ident, $vec2:ty, $mat2:ty, $undistort_tol:expr, $interval_tol:expr) => {
        impl Real for $t {
            type Vec2 = $vec2;
            type Mat2 = $mat2;
            const ZERO: Self = 0.0;
            const ONE: Self = 1.0;
            const TWO: Self = 2.0;
            const HALF: Self = 0.5;
            const EPSILON: Self = $t::EPSILON;
            const INFINITY: Self = $t::INFINITY;
            const NAN: Self = $t::NAN;
            const PI: Self = core::$t::consts::PI;
            const UNDISTORT_TOLERANCE_PX: Self = $undistort_tol;
            const INTERVAL_TOLERANCE_PX: Self = $interval_tol;

            #[inline(always)]
            fn from_f64(v: f64) -> Self {
                v as $t
            }
            #[inline(always)]
            fn from_u32(v: u32) -> Self {
                v as $t
            }
            #[inline(always)]
            fn from_usize(v: usize) -> Self {
                v as $t
            }
            #[inline(always)]
            fn from_f32(v: f32) -> Self {
                v as $t
            }
            #[inline(always)]
            fn to_f32(self) -> f32 {
                self as f32
            }
            #[inline(always)]
            fn to_f64(self) -> f64 {
                self as f64
            }
            #[inline(always)]
            fn sqrt(self) -> Self {
                math::$t::sqrt(self)
            }
            #[inline(always)]
            fn cbrt(self) -> Self {
                math::$t::cbrt(self)
            }
            #[inline(always)]
            fn abs(self) -> Self {
                math::$t::abs(self)
            }
            #[inline(always)]
            fn cos(self) -> Self {
                math::$t::cos(self)
            }
            #[inline(always)]
            fn acos(self) -> Self {
                math::$t::acos(self)
            }
            #[inline(always)]
            fn tan(self) -> Self {
                math::$t::tan(self)
            }
            #[inline(always)]
            fn atan(self) -> Self {
                math::$t::atan(self)
            }
            #[inline(always)]
            fn is_finite(self) -> bool {
                $t::is_finite(self)
            }
            #[inline(always)]
            fn is_nan(self) -> bool {
                $t::is_nan(self)
            }
            #[inline(always)]
            fn round_ties_even(self) -> Self {
                // Adding and removing 1.5·2^(mantissa bits) rounds to an integer, ties to even.
                const MAGIC: $t = 1.5 * (1u64 << ($t::MANTISSA_DIGITS - 1)) as $t;
                if math::$t::abs(self) < MAGIC / 3.0 {
                    (self + MAGIC) - MAGIC
                } else {
                    self // already an integer, or NaN / infinite
                }
            }
            #[inline(always)]
            fn floor(self) -> Self {
                let r = Real::round_ties_even(self);
                if r > self {
                    r - 1.0
                } else {
                    r
                }
            }
            #[inline(always)]
            fn vec2(x: Self, y: Self) -> Self::Vec2 {
                <$vec2>::new(x, y)
            }
            #[inline(always)]
            fn xy(v: Self::Vec2) -> (Self, Self) {
                (v.x, v.y)
            }
            #[inline(always)]
            fn mat2(m00: Self, m01: Self, m10: Self, m11: Self) -> Self::Mat2 {
                <$mat2>::from_cols(<$vec2>::new(m00, m10), <$vec2>::new(m01, m11))
            }
        }
    };
}

impl_real!(f32, glam::Vec2, glam::Mat2, 1e-4, 1e-3);
impl_real!(f64, glam::DVec2, glam::DMat2, 1e-12, 1e-9);

/// The float functions, from `std` when it is enabled.
#[cfg(feature = "std")]
mod math {
    macro_rules! std_backend {
        ($($t:ident),*) => {$(
            pub mod $t {
                #[inline(always)]
                pub fn sqrt(v: $t) -> $t { v.sqrt() }
                #[inline(always)]
                pub fn cbrt(v: $t) -> $t { v.cbrt() }
                #[inline(always)]
                pub fn abs(v: $t) -> $t { v.abs() }
                #[inline(always)]
                pub fn cos(v: $t) -> $t { v.cos() }
                #[inline(always)]
                pub fn acos(v: $t) -> $t { v.acos() }
                #[inline(always)]
                pub fn tan(v: $t) -> $t { v.tan() }
                #[inline(always)]
                pub fn atan(v: $t) -> $t { v.atan() }
            }
        )*};
    }
    std_backend!(f32, f64);
}

/// The float functions from `libm`, for the no_std build.
#[cfg(all(not(feature = "std"), feature = "libm"))]
mod math {
    pub mod f64 {
        pub use libm::{acos, atan, cbrt, cos, fabs as abs, sqrt, tan};
    }
    pub mod f32 {
        pub use libm::{
            acosf as acos, atanf as atan, cbrtf as cbrt, cosf as cos, fabsf as abs, sqrtf as sqrt,
            tanf as tan,
        };
    }
}
