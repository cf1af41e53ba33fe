//! The features handle, and copying its arrays into the caller's buffers.

use liftfeat::{Features, DESCRIPTOR_DIM, NORMAL_CHANNELS};

use crate::error::{guard, Failure, LiftfeatStatus};
use crate::extractor::check_out;

/// Keypoints, descriptors and normals of one image. Opaque: made by an
/// extraction, freed with [`liftfeat_features_free`].
pub struct LiftfeatFeatures(pub(crate) Features);

/// One keypoint, in pixels of the image given to the extractor.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LiftfeatKeypoint {
    /// Column, in pixels.
    pub x: f32,
    /// Row, in pixels.
    pub y: f32,
    /// Detector score, in `(0, 1]`.
    pub score: f32,
}

/// Borrows the features behind a handle.
///
/// # Safety
/// `f` is null or a live features handle.
pub(crate) unsafe fn features_ref<'a>(
    f: *const LiftfeatFeatures,
    what: &str,
) -> Result<&'a Features, Failure> {
    // SAFETY: null or live by the caller's contract.
    unsafe { f.as_ref() }
        .map(|f| &f.0)
        .ok_or(Failure::argument(format!("{what} is null")))
}

/// Copies `src` into the caller's `dst` of `capacity` elements, writing the
/// needed count to `*written`; [`LiftfeatStatus::Capacity`] if it does not fit.
///
/// # Safety
/// `dst` is null only when `capacity` is 0, else points to `capacity`
/// writable elements; `written` is writable.
unsafe fn copy_out<T: Copy>(
    src: &[T],
    dst: *mut T,
    capacity: usize,
    written: *mut usize,
    what: &str,
) -> Result<(), Failure> {
    check_out(written, "written")?;
    // SAFETY: checked non-null.
    unsafe { *written = src.len() };
    if src.len() > capacity {
        return Err(Failure::new(
            LiftfeatStatus::Capacity,
            format!("{what}: {} needed, the buffer holds {capacity}", src.len()),
        ));
    }
    if src.is_empty() {
        return Ok(());
    }
    check_out(dst, what)?;
    // SAFETY: `dst` holds at least `capacity >= src.len()` elements.
    unsafe { std::ptr::copy_nonoverlapping(src.as_ptr(), dst, src.len()) };
    Ok(())
}

/// Number of keypoints.
///
/// # Safety
/// `features` is a live handle; `len` is writable.
#[no_mangle]
pub unsafe extern "C" fn liftfeat_features_len(
    features: *const LiftfeatFeatures,
    len: *mut usize,
) -> LiftfeatStatus {
    guard(|| {
        check_out(len, "len")?;
        // SAFETY: by the caller's contract.
        let f = unsafe { features_ref(features, "features") }?;
        // SAFETY: checked non-null.
        unsafe { *len = f.len() };
        Ok(())
    })
}

/// Copies the keypoints into `out` (room for `capacity`), best first in
/// top-k mode; `*written` receives the count.
///
/// # Safety
/// `features` is a live handle; `out` holds `capacity` elements (null if 0);
/// `written` is writable.
#[no_mangle]
pub unsafe extern "C" fn liftfeat_features_keypoints(
    features: *const LiftfeatFeatures,
    out: *mut LiftfeatKeypoint,
    capacity: usize,
    written: *mut usize,
) -> LiftfeatStatus {
    guard(|| {
        // SAFETY: by the caller's contract.
        let f = unsafe { features_ref(features, "features") }?;
        let kps: Vec<LiftfeatKeypoint> = f
            .keypoints()
            .iter()
            .map(|k| LiftfeatKeypoint {
                x: k.x,
                y: k.y,
                score: k.score,
            })
            .collect();
        // SAFETY: by the caller's contract.
        unsafe { copy_out(&kps, out, capacity, written, "keypoints") }
    })
}

/// Copies the unit descriptors, `LIFTFEAT_DESCRIPTOR_DIM` floats per
/// keypoint, row-major, into `out` (room for `capacity` floats).
///
/// # Safety
/// As [`liftfeat_features_keypoints`], with floats.
#[no_mangle]
pub unsafe extern "C" fn liftfeat_features_descriptors(
    features: *const LiftfeatFeatures,
    out: *mut f32,
    capacity: usize,
    written: *mut usize,
) -> LiftfeatStatus {
    guard(|| {
        // SAFETY: by the caller's contract.
        let f = unsafe { features_ref(features, "features") }?;
        debug_assert_eq!(f.descriptors().len(), f.len() * DESCRIPTOR_DIM);
        // SAFETY: by the caller's contract.
        unsafe { copy_out(f.descriptors(), out, capacity, written, "descriptors") }
    })
}

/// Copies the unit surface normals, `LIFTFEAT_NORMAL_DIM` floats (x, y, z)
/// per keypoint, into `out` (room for `capacity` floats).
///
/// # Safety
/// As [`liftfeat_features_keypoints`], with floats.
#[no_mangle]
pub unsafe extern "C" fn liftfeat_features_normals(
    features: *const LiftfeatFeatures,
    out: *mut f32,
    capacity: usize,
    written: *mut usize,
) -> LiftfeatStatus {
    guard(|| {
        // SAFETY: by the caller's contract.
        let f = unsafe { features_ref(features, "features") }?;
        debug_assert_eq!(f.normals().len(), f.len() * NORMAL_CHANNELS);
        // SAFETY: by the caller's contract.
        unsafe { copy_out(f.normals(), out, capacity, written, "normals") }
    })
}

/// Frees features; null is ignored.
///
/// # Safety
/// `features` is null or a live handle not yet freed.
#[no_mangle]
pub unsafe extern "C" fn liftfeat_features_free(features: *mut LiftfeatFeatures) {
    if !features.is_null() {
        // SAFETY: a live handle from `Box::into_raw`, by the caller's contract.
        drop(unsafe { Box::from_raw(features) });
    }
}
