//! The C ABI of brown-conrady.
//!
//! Conventions (those of rustls-ffi and hyper's C API): every name starts with `bc_`; every
//! function returns a [`bc_status`] (numbers never reused); pointers are checked for null and
//! alignment; outputs come last and are written only on success (point batches excepted, as
//! documented on them); a panic never crosses the boundary, it becomes `BC_PANIC`. The last
//! error's text is kept per thread for [`bc_last_error_message`].
//!
//! The header `include/brown_conrady.h` is generated from this file by cbindgen
//! (`ffi/cbindgen.toml`); `tests/header.rs` fails when the two drift apart.

#![allow(non_camel_case_types)]

mod camera;
#[cfg(feature = "onnx")]
mod estimator;
mod guard;
mod maps;
mod mesh;
mod opencv;
mod points;
mod ranges;
mod refine;
mod remap;

use brown_conrady::{Camera, Distortion, Error, Intrinsics};

pub use camera::*;
#[cfg(feature = "onnx")]
pub use estimator::*;
pub use maps::*;
pub use mesh::*;
pub use opencv::*;
pub use points::*;
pub use ranges::*;
pub use refine::*;
pub use remap::*;

/// Major version of the library this header belongs to (the number in the shared
/// library's name, libbrown_conrady.so.0): a change means an incompatible ABI.
pub const BC_VERSION_MAJOR: u32 = 0;
/// Minor version of the library this header belongs to.
pub const BC_VERSION_MINOR: u32 = 1;
/// Patch version of the library this header belongs to.
pub const BC_VERSION_PATCH: u32 = 0;

/// The version of the library linked, "MAJOR.MINOR.PATCH": compare it with the
/// BC_VERSION_* macros of the header compiled against. A static string, never NULL;
/// reentrant.
#[no_mangle]
pub extern "C" fn bc_version() -> *const core::ffi::c_char {
    concat!(env!("CARGO_PKG_VERSION"), "\0").as_ptr().cast()
}

/// A camera: pinhole intrinsics in pixels (pixel centres at integer coordinates) and the
/// five Brown-Conrady coefficients in OpenCV's convention (barrel distortion is `k1 < 0`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct bc_camera {
    /// Focal length along x, pixels.
    pub fx: f64,
    /// Focal length along y, pixels.
    pub fy: f64,
    /// Principal point x, pixels.
    pub cx: f64,
    /// Principal point y, pixels.
    pub cy: f64,
    /// Radial coefficient of r².
    pub k1: f64,
    /// Radial coefficient of r⁴.
    pub k2: f64,
    /// Radial coefficient of r⁶.
    pub k3: f64,
    /// First tangential coefficient.
    pub p1: f64,
    /// Second tangential coefficient.
    pub p2: f64,
}

/// The result of every call. The numbers are part of the ABI and are never reused.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum bc_status {
    /// Success.
    BC_OK = 0,
    /// A required pointer was NULL.
    BC_NULL_POINTER = 1,
    /// An argument is unusable: NaN or infinite, a focal length not above zero, a zero
    /// image size, a field of view outside (0°, 180°), a misaligned or partly overlapping
    /// buffer, an unknown enum value.
    BC_INVALID_ARGUMENT = 2,
    /// An output buffer is too small for the call.
    BC_BUFFER_TOO_SMALL = 3,
    /// A point lies outside the valid (invertible) domain of the distortion.
    BC_OUT_OF_DOMAIN = 4,
    /// An iterative solver did not reach its tolerance.
    BC_NOT_CONVERGED = 5,
    /// The library panicked; this is a bug, please report it.
    BC_PANIC = 6,
    /// A network file is corrupt, or its inputs, outputs or metadata do not fit.
    BC_INVALID_MODEL = 7,
}

impl From<Error> for bc_status {
    fn from(e: Error) -> Self {
        match e {
            Error::InvalidArgument { .. } => bc_status::BC_INVALID_ARGUMENT,
            Error::BufferTooSmall { .. } => bc_status::BC_BUFFER_TOO_SMALL,
            Error::OutOfDomain => bc_status::BC_OUT_OF_DOMAIN,
            Error::NotConverged => bc_status::BC_NOT_CONVERGED,
            Error::InvalidModel { .. } => bc_status::BC_INVALID_MODEL,
            _ => bc_status::BC_INVALID_ARGUMENT,
        }
    }
}

/// One of the five coefficients, for [`bc_coefficient_interval`].
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum bc_coefficient {
    /// Radial r².
    BC_K1 = 0,
    /// Radial r⁴.
    BC_K2 = 1,
    /// Radial r⁶.
    BC_K3 = 2,
    /// Tangential p1.
    BC_P1 = 3,
    /// Tangential p2.
    BC_P2 = 4,
}

/// How a `bc_coefficient` arrives from C: as its integer, which may hold any value, so that
/// an unknown one is an error instead of undefined behaviour. The header shows it as
/// `bc_coefficient` (see `ffi/cbindgen.toml`).
pub type bc_coefficient_value = u32;

impl bc_camera {
    /// The validated Rust camera.
    fn to_camera(self) -> Result<Camera<f64>, Error> {
        Camera::new(
            Intrinsics {
                fx: self.fx,
                fy: self.fy,
                cx: self.cx,
                cy: self.cy,
            },
            Distortion {
                k1: self.k1,
                k2: self.k2,
                k3: self.k3,
                p1: self.p1,
                p2: self.p2,
            },
        )
    }

    fn from_camera(camera: &Camera<f64>) -> Self {
        let k = camera.intrinsics();
        let d = camera.distortion();
        bc_camera {
            fx: k.fx,
            fy: k.fy,
            cx: k.cx,
            cy: k.cy,
            k1: d.k1,
            k2: d.k2,
            k3: d.k3,
            p1: d.p1,
            p2: d.p2,
        }
    }
}

/// How a `bc_status` arrives as an argument: any integer (shown as `bc_status`).
pub type bc_status_value = u32;

/// A static, NUL-terminated description of a status code; never NULL.
#[no_mangle]
pub extern "C" fn bc_status_string(status: bc_status_value) -> *const core::ffi::c_char {
    let text: Result<&'static core::ffi::CStr, _> = guard::decode!(status, "status", bc_status {
        BC_OK => c"ok",
        BC_NULL_POINTER => c"null pointer",
        BC_INVALID_ARGUMENT => c"invalid argument",
        BC_BUFFER_TOO_SMALL => c"buffer too small",
        BC_OUT_OF_DOMAIN => c"point outside the valid domain of the distortion model",
        BC_NOT_CONVERGED => c"iterative solver did not converge",
        BC_PANIC => guard::PANIC_TEXT,
        BC_INVALID_MODEL => c"invalid model file",
    });
    text.unwrap_or(c"unknown status").as_ptr()
}

pub use guard::bc_last_error_message;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_version_macros_and_string_are_the_crate_version() {
        let parts = [BC_VERSION_MAJOR, BC_VERSION_MINOR, BC_VERSION_PATCH].map(|v| v.to_string());
        assert_eq!(parts.join("."), env!("CARGO_PKG_VERSION"));
        // SAFETY: bc_version returns a static NUL-terminated string.
        let text = unsafe { core::ffi::CStr::from_ptr(bc_version()) };
        assert_eq!(text.to_str().unwrap(), env!("CARGO_PKG_VERSION"));
    }
}
