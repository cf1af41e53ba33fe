//! Status codes, the per-thread last error message, and the guard that
//! keeps panics inside the library.

use std::cell::RefCell;
use std::ffi::{c_char, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

/// Outcome of a call. 0 is success.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LiftfeatStatus {
    /// Success.
    Ok = 0,
    /// A null pointer where a value is required, a bad size or stride, an
    /// option out of range, or a path that is not UTF-8.
    InvalidArgument = 1,
    /// The image could not be read or decoded, or is too large.
    Image = 2,
    /// The model could not be read, verified or loaded.
    Model = 3,
    /// An output buffer is too small; the needed count was written.
    Capacity = 4,
    /// Too few matches, or no model fits them.
    Geometry = 5,
    /// The network or another stage failed at run time.
    Runtime = 6,
    /// A bug inside liftfeat (a caught panic). Please report it.
    Internal = 7,
}

thread_local! {
    static LAST_ERROR: RefCell<CString> = RefCell::new(CString::default());
}

/// Records `message` as the calling thread's last error.
pub(crate) fn set_last_error(message: &str) {
    // An interior NUL would cut the C string short: replace it.
    let cleaned = message.replace('\0', " ");
    let text = CString::new(cleaned).unwrap_or_default();
    LAST_ERROR.with(|e| *e.borrow_mut() = text);
}

/// A failure to report: its status and message.
pub(crate) struct Failure {
    pub(crate) status: LiftfeatStatus,
    pub(crate) message: String,
}

impl Failure {
    /// A failure with `status` and `message`.
    pub(crate) fn new(status: LiftfeatStatus, message: impl Into<String>) -> Self {
        Self {
            status,
            message: message.into(),
        }
    }

    /// [`LiftfeatStatus::InvalidArgument`] with `message`.
    pub(crate) fn argument(message: impl Into<String>) -> Self {
        Self::new(LiftfeatStatus::InvalidArgument, message)
    }
}

impl From<liftfeat::Error> for Failure {
    fn from(e: liftfeat::Error) -> Self {
        use liftfeat::Error as E;
        let status = match &e {
            E::ImageRead { .. }
            | E::ImageDecode { .. }
            | E::EmptyImage { .. }
            | E::ImageTooLarge { .. }
            | E::ImageBuffer { .. }
            | E::UnsupportedPixelFormat(_)
            | E::ImageDoesNotFit { .. } => LiftfeatStatus::Image,
            E::ModelRead { .. }
            | E::ModelChecksum { .. }
            | E::ModelChecksumFile { .. }
            | E::ModelInvalid(_)
            | E::ModelShape { .. } => LiftfeatStatus::Model,
            E::InputSize { .. } | E::Config { .. } => LiftfeatStatus::InvalidArgument,
            E::Geometry(_) => LiftfeatStatus::Geometry,
            _ => LiftfeatStatus::Runtime,
        };
        Self::new(status, e.to_string())
    }
}

/// Runs `body`, turning its failure or panic into a status and the last
/// error message.
pub(crate) fn guard(body: impl FnOnce() -> Result<(), Failure>) -> LiftfeatStatus {
    match catch_unwind(AssertUnwindSafe(body)) {
        Ok(Ok(())) => LiftfeatStatus::Ok,
        Ok(Err(f)) => {
            set_last_error(&f.message);
            f.status
        }
        Err(_) => {
            set_last_error("internal error: a panic was caught at the C boundary");
            LiftfeatStatus::Internal
        }
    }
}

/// The message of the calling thread's last failed call, as a NUL-terminated
/// UTF-8 string; empty when no call has failed on this thread. The pointer
/// stays valid until the next liftfeat call on the same thread.
#[no_mangle]
pub extern "C" fn liftfeat_last_error() -> *const c_char {
    LAST_ERROR.with(|e| e.borrow().as_ptr())
}
