//! The crate's one error type.

use core::fmt;

/// Everything that can go wrong in this crate.
///
/// Small and `Copy`, so the firmware path can return it without allocation. The C ABI maps
/// each variant onto one `bc_status` code (and adds codes of its own for null pointers and
/// caught panics).
#[non_exhaustive]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Error {
    /// An argument cannot be used: `name` says which one, `reason` why.
    InvalidArgument {
        /// The argument, as named in the API (`"fx"`, `"hfov_deg"`, `"points"`, ...).
        name: &'static str,
        /// What is wrong with it, e.g. `"must be finite"`.
        reason: &'static str,
    },
    /// An output buffer holds fewer elements than the call writes.
    BufferTooSmall {
        /// Elements the call needs.
        needed: usize,
        /// Elements the buffer has.
        actual: usize,
    },
    /// A point lies outside the valid (invertible) domain of the distortion model.
    OutOfDomain,
    /// An iterative solver stopped before it met its tolerance.
    NotConverged,
    /// A network file cannot be used (feature `onnx`): truncated or corrupt, or its
    /// inputs, outputs or metadata are not what the estimator needs.
    InvalidModel {
        /// What is wrong, e.g. `"metadata `target_mean` is missing"`.
        reason: &'static str,
    },
}

impl Error {
    /// Shorthand for [`Error::InvalidArgument`].
    pub(crate) const fn invalid(name: &'static str, reason: &'static str) -> Self {
        Error::InvalidArgument { name, reason }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::InvalidArgument { name, reason } => {
                write!(f, "invalid argument {name}: {reason}")
            }
            Error::BufferTooSmall { needed, actual } => {
                write!(
                    f,
                    "buffer too small: {needed} elements needed, {actual} given"
                )
            }
            Error::OutOfDomain => {
                f.write_str("point outside the valid (invertible) domain of the distortion model")
            }
            Error::NotConverged => f.write_str("iterative solver did not reach its tolerance"),
            Error::InvalidModel { reason } => write!(f, "invalid model: {reason}"),
        }
    }
}

impl core::error::Error for Error {}

/// Checks that a value is finite.
pub(crate) fn ensure_finite<T: crate::Real>(name: &'static str, value: T) -> Result<T, Error> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(Error::invalid(name, "must be finite (not NaN or infinite)"))
    }
}

/// Checks that a value is finite and strictly positive.
pub(crate) fn ensure_positive<T: crate::Real>(name: &'static str, value: T) -> Result<T, Error> {
    ensure_finite(name, value)?;
    if value > T::ZERO {
        Ok(value)
    } else {
        Err(Error::invalid(name, "must be greater than zero"))
    }
}

/// Checks that an output buffer can hold `needed` elements.
pub(crate) fn ensure_capacity(needed: usize, actual: usize) -> Result<(), Error> {
    if actual >= needed {
        Ok(())
    } else {
        Err(Error::BufferTooSmall { needed, actual })
    }
}
