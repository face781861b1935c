//! The boundary: panics caught, pointers checked, the last error remembered per thread.

use std::cell::RefCell;
use std::ffi::{c_char, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

use brown_conrady::Error;

use crate::bc_status;

thread_local! {
    static LAST_ERROR: RefCell<CString> = RefCell::new(CString::default());
}

/// Why a call failed: a status and its text.
pub(crate) struct Failure {
    pub status: bc_status,
    pub message: String,
}

impl From<Error> for Failure {
    fn from(e: Error) -> Self {
        Failure {
            status: e.into(),
            message: e.to_string(),
        }
    }
}

impl Failure {
    pub fn null(name: &str) -> Self {
        Failure {
            status: bc_status::BC_NULL_POINTER,
            message: format!("{name} is NULL"),
        }
    }

    pub fn invalid(message: String) -> Self {
        Failure {
            status: bc_status::BC_INVALID_ARGUMENT,
            message,
        }
    }
}

/// What a panic inside the library becomes: `BC_PANIC`'s text and the last error's.
pub(crate) const PANIC_TEXT: &std::ffi::CStr = c"internal panic (a bug in brown-conrady)";

/// Decodes a C enum that arrives as an integer (so that an unknown value is an error, not
/// undefined behaviour): `decode!(value, "argument", bc_enum { VARIANT => result, ... })`
/// gives `Ok(result)` for the variant whose number `value` is, or a failure naming the
/// argument, the value and the enum.
macro_rules! decode {
    ($value:expr, $name:expr, $enum:ident { $($variant:ident => $result:expr),+ $(,)? }) => {{
        let value: u32 = $value;
        $(
            if value == $enum::$variant as u32 {
                Ok($result)
            } else
        )+
        {
            Err($crate::guard::Failure::invalid(format!(
                "{} = {} is not a {}",
                $name,
                value,
                stringify!($enum)
            )))
        }
    }};
}

/// Runs the body of an exported function: its failure or panic becomes the status, and its
/// message the thread's last error.
pub(crate) fn boundary(body: impl FnOnce() -> Result<(), Failure>) -> bc_status {
    let (status, message) = match catch_unwind(AssertUnwindSafe(body)) {
        Ok(Ok(())) => return bc_status::BC_OK,
        Ok(Err(f)) => (f.status, f.message),
        Err(_) => (
            bc_status::BC_PANIC,
            PANIC_TEXT.to_string_lossy().into_owned(),
        ),
    };
    let text = CString::new(message.replace('\0', " ")).unwrap_or_default();
    LAST_ERROR.with(|last| *last.borrow_mut() = text);
    status
}

/// A pointer to an input value, checked for NULL and alignment.
macro_rules! input {
    ($ptr:ident) => {{
        $crate::guard::check_pointer($ptr, stringify!($ptr))?;
        // SAFETY: non-null and aligned (checked above); the caller passes a valid object.
        unsafe { *$ptr }
    }};
}

/// A pointer to an output value, checked for NULL and alignment.
macro_rules! output {
    ($ptr:ident) => {{
        $crate::guard::check_pointer($ptr as *const _, stringify!($ptr))?;
        // SAFETY: non-null and aligned (checked above); the caller passes writable memory.
        unsafe { &mut *$ptr }
    }};
}

pub(crate) use {decode, input, output};

/// Fails for a NULL or misaligned pointer.
pub(crate) fn check_pointer<T>(ptr: *const T, name: &str) -> Result<(), Failure> {
    if ptr.is_null() {
        Err(Failure::null(name))
    } else if !(ptr as usize).is_multiple_of(align_of::<T>()) {
        Err(Failure::invalid(format!(
            "{name} is not aligned for its type"
        )))
    } else {
        Ok(())
    }
}

/// `len` elements at `ptr` as a shared slice, after checking the pointer and the size.
///
/// # Safety
/// A non-null `ptr` must point to `len` readable, initialized elements that nothing writes
/// while the slice lives.
pub(crate) unsafe fn slice<'a, T>(
    ptr: *const T,
    len: usize,
    name: &str,
) -> Result<&'a [T], Failure> {
    check_pointer(ptr, name)?;
    checked_bytes::<T>(len, name)?;
    // SAFETY: non-null and aligned (checked), size within isize (checked); the caller
    // guarantees the elements.
    Ok(unsafe { core::slice::from_raw_parts(ptr, len) })
}

/// `len` elements at `ptr` as a mutable slice, after checking the pointer and the size.
///
/// # Safety
/// A non-null `ptr` must point to `len` writable elements that nothing else accesses while
/// the slice lives (the callers check that their buffers do not overlap).
pub(crate) unsafe fn slice_mut<'a, T>(
    ptr: *mut T,
    len: usize,
    name: &str,
) -> Result<&'a mut [T], Failure> {
    check_pointer(ptr as *const T, name)?;
    checked_bytes::<T>(len, name)?;
    // SAFETY: as for `slice`, with exclusive access guaranteed by the caller.
    Ok(unsafe { core::slice::from_raw_parts_mut(ptr, len) })
}

/// The bytes of an 8-bit photo of `channels` 1 (gray), 3 (RGB) or 4 (RGBA) interleaved
/// samples at `pixels`, after checking the channels, the layout and the pointer.
///
/// # Safety
/// A non-null `pixels` must point to `(height - 1) · stride + width · channels` readable
/// bytes that nothing writes while the slice lives.
pub(crate) unsafe fn photo<'a>(
    pixels: *const u8,
    width: u32,
    height: u32,
    stride: usize,
    channels: u32,
) -> Result<&'a [u8], Failure> {
    let len = brown_conrady::remap::image_samples(width, height, stride, channels)?;
    // SAFETY: the caller's contract: `len` readable bytes at `pixels`.
    unsafe { slice(pixels, len, "pixels") }
}

/// The row stride of a map for a `width × height` destination (`map_stride` 0 means
/// `width`) and the entries one plane of it spans.
pub(crate) fn map_extent(
    width: u32,
    height: u32,
    map_stride: usize,
) -> Result<(usize, usize), Failure> {
    let stride = if map_stride == 0 {
        width as usize
    } else {
        map_stride
    };
    Ok((
        stride,
        brown_conrady::remap::map_entries(width, height, stride)?,
    ))
}

/// The size in bytes of `len` elements, if it fits an `isize`.
pub(crate) fn checked_bytes<T>(len: usize, name: &str) -> Result<usize, Failure> {
    len.checked_mul(size_of::<T>())
        .filter(|&b| b <= isize::MAX as usize)
        .ok_or_else(|| Failure::invalid(format!("{name} is too large to exist")))
}

/// Fails when two buffers (address, bytes) overlap. NULL ones are left to the pointer
/// checks that follow.
pub(crate) fn ensure_disjoint(
    a: (usize, usize),
    b: (usize, usize),
    names: &str,
) -> Result<(), Failure> {
    if a.0 != 0 && b.0 != 0 && a.0 < b.0.saturating_add(b.1) && b.0 < a.0.saturating_add(a.1) {
        Err(Failure::invalid(format!("{names} overlap")))
    } else {
        Ok(())
    }
}

/// The text of the last failed call on this thread ("" when none failed yet). The pointer
/// stays valid until the next failing call on the same thread; never NULL.
///
/// # Thread safety
/// Reentrant: each thread has its own last error.
#[no_mangle]
pub extern "C" fn bc_last_error_message() -> *const c_char {
    LAST_ERROR.with(|last| last.borrow().as_ptr())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_panic_becomes_bc_panic_and_a_message() {
        let status = boundary(|| panic!("deliberate"));
        assert_eq!(status, bc_status::BC_PANIC);
        // SAFETY: the function returns a valid NUL-terminated string.
        let text = unsafe { std::ffi::CStr::from_ptr(bc_last_error_message()) };
        assert!(text.to_str().unwrap().contains("panic"));
    }

    #[test]
    fn errors_map_one_to_one_onto_statuses() {
        use brown_conrady::Error;
        let cases = [
            (
                Error::InvalidArgument {
                    name: "x",
                    reason: "y",
                },
                bc_status::BC_INVALID_ARGUMENT,
            ),
            (
                Error::BufferTooSmall {
                    needed: 2,
                    actual: 1,
                },
                bc_status::BC_BUFFER_TOO_SMALL,
            ),
            (Error::OutOfDomain, bc_status::BC_OUT_OF_DOMAIN),
            (Error::NotConverged, bc_status::BC_NOT_CONVERGED),
        ];
        for (error, status) in cases {
            assert_eq!(bc_status::from(error), status);
            assert_eq!(boundary(|| Err(error.into())), status);
        }
    }
}
