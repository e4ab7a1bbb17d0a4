//! Status codes, the calling thread's last error message, and the guard that turns
//! errors and panics into them.

use std::cell::RefCell;
use std::ffi::{c_char, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

use crate::error::Error;

/// Success.
pub const ISOCAST_OK: i32 = 0;
/// A required pointer was NULL.
pub const ISOCAST_ERROR_NULL_POINTER: i32 = 1;
/// A struct's `struct_size` is not one this library knows.
pub const ISOCAST_ERROR_STRUCT_SIZE: i32 = 2;
/// An argument or setting is out of range or inconsistent.
pub const ISOCAST_ERROR_INVALID_ARGUMENT: i32 = 3;
/// The volume (file or memory) is malformed.
pub const ISOCAST_ERROR_BAD_VOLUME: i32 = 4;
/// A file could not be read.
pub const ISOCAST_ERROR_IO: i32 = 5;
/// No loader, no usable device, or a device without a feature isocast needs.
pub const ISOCAST_ERROR_DEVICE: i32 = 6;
/// A size over a device limit (e.g. a volume over the memory budget).
pub const ISOCAST_ERROR_OVER_LIMIT: i32 = 7;
/// GPU work (or a recorded frame's signal) did not finish in time.
pub const ISOCAST_ERROR_TIMEOUT: i32 = 8;
/// A Vulkan call failed.
pub const ISOCAST_ERROR_VULKAN: i32 = 9;
/// GPU memory could not be allocated.
pub const ISOCAST_ERROR_OUT_OF_MEMORY: i32 = 10;
/// A bug in isocast: a panic, caught at the boundary.
pub const ISOCAST_ERROR_PANIC: i32 = 11;

thread_local! {
    static LAST_ERROR: RefCell<CString> = RefCell::new(CString::default());
}

/// A failure on its way to C: a status and its message.
pub(crate) struct Failure {
    pub status: i32,
    pub message: String,
}

impl Failure {
    pub fn new(status: i32, message: impl Into<String>) -> Self {
        Self {
            status,
            message: message.into(),
        }
    }

    pub fn null(what: &str) -> Self {
        Self::new(ISOCAST_ERROR_NULL_POINTER, format!("{what} is NULL"))
    }

    pub fn invalid(message: impl Into<String>) -> Self {
        Self::new(ISOCAST_ERROR_INVALID_ARGUMENT, message)
    }
}

impl From<Error> for Failure {
    fn from(e: Error) -> Self {
        let status = match &e {
            Error::NoLoader(_)
            | Error::NoDevice(_)
            | Error::NoValidationLayer
            | Error::MissingFeature { .. }
            | Error::NoTimestamps { .. } => ISOCAST_ERROR_DEVICE,
            Error::BadVolume(_) => ISOCAST_ERROR_BAD_VOLUME,
            Error::InvalidInput { .. } => ISOCAST_ERROR_INVALID_ARGUMENT,
            Error::OverLimit { .. } => ISOCAST_ERROR_OVER_LIMIT,
            Error::FrameNotSignalled { .. } | Error::Timeout(_) => ISOCAST_ERROR_TIMEOUT,
            Error::Vulkan { .. } => ISOCAST_ERROR_VULKAN,
            Error::Allocation { .. } => ISOCAST_ERROR_OUT_OF_MEMORY,
            Error::Io { .. } => ISOCAST_ERROR_IO,
        };
        Self::new(status, e.to_string())
    }
}

fn set_last_error(message: &str) {
    // A message with a NUL in it is cut there (C strings end at the first NUL).
    let text = message.split('\0').next().unwrap_or_default();
    let text = CString::new(text).unwrap_or_default();
    LAST_ERROR.with(|last| *last.borrow_mut() = text);
}

/// Runs `body`, turning its failure or panic into a status and the thread's last error.
pub(crate) fn guard(body: impl FnOnce() -> Result<(), Failure>) -> i32 {
    match catch_unwind(AssertUnwindSafe(body)) {
        Ok(Ok(())) => {
            set_last_error("");
            ISOCAST_OK
        }
        Ok(Err(failure)) => {
            set_last_error(&failure.message);
            failure.status
        }
        Err(panic) => {
            let what = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            set_last_error(&format!("internal error in isocast (a bug): {what}"));
            ISOCAST_ERROR_PANIC
        }
    }
}

/// The calling thread's message for the last failed call (empty after a successful
/// one), valid until the thread's next isocast call. Never NULL.
#[no_mangle]
pub extern "C" fn isocast_last_error() -> *const c_char {
    LAST_ERROR.with(|last| last.borrow().as_ptr())
}

/// The library's version, e.g. "0.1.0" (static; never NULL).
#[no_mangle]
pub extern "C" fn isocast_version() -> *const c_char {
    concat!(env!("CARGO_PKG_VERSION"), "\0").as_ptr().cast()
}

/// Checks a C struct's `struct_size` against the size this library was built with.
pub(crate) fn check_size(what: &str, given: u32, expected: usize) -> Result<(), Failure> {
    if given as usize != expected {
        return Err(Failure::new(
            ISOCAST_ERROR_STRUCT_SIZE,
            format!("{what}.struct_size is {given}, this isocast expects {expected}: sizeof({what}) with this version's isocast.h"),
        ));
    }
    Ok(())
}

/// `*ptr` for a C pointer that must not be NULL.
///
/// # Safety
/// `ptr` is NULL or points to a valid `T` for the returned lifetime.
pub(crate) unsafe fn deref<'a, T>(ptr: *const T, what: &str) -> Result<&'a T, Failure> {
    // SAFETY: the caller's contract; NULL is refused.
    unsafe { ptr.as_ref() }.ok_or_else(|| Failure::null(what))
}

/// `*ptr` (mutable) for a C pointer that must not be NULL.
///
/// # Safety
/// `ptr` is NULL or points to a valid `T` not aliased for the returned lifetime.
pub(crate) unsafe fn deref_mut<'a, T>(ptr: *mut T, what: &str) -> Result<&'a mut T, Failure> {
    // SAFETY: the caller's contract; NULL is refused.
    unsafe { ptr.as_mut() }.ok_or_else(|| Failure::null(what))
}
