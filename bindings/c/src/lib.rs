//! # liftfeat-c
//!
//! The C API of liftfeat: LiftFeat keypoints, descriptors and normals, mutual
//! nearest-neighbour matching and a robust homography, for C and C++
//! programs (ROS 2 nodes, SLAM front ends). The header is
//! `bindings/c/include/liftfeat.h`, generated from this crate by cbindgen;
//! `bindings/c/include/liftfeat.hpp` wraps it in RAII classes for C++.
//!
//! Conventions:
//! - Every function returns a [`LiftfeatStatus`]; [`LiftfeatStatus::Ok`] is 0.
//!   After any other status, [`liftfeat_last_error`] gives the message, in the
//!   words of the Rust library, for the calling thread.
//! - Handles ([`LiftfeatExtractor`], [`LiftfeatFeatures`]) are opaque; each
//!   `*_new` or producing call has a matching `*_free`, which accepts null.
//! - Arrays go into buffers the caller owns, with their capacity: a call
//!   whose buffer is too small returns [`LiftfeatStatus::Capacity`] and
//!   writes the needed count, so the caller can grow the buffer and call
//!   again.
//! - No panic crosses the boundary: one is caught and reported as
//!   [`LiftfeatStatus::Internal`].
//! - A handle is used by one thread at a time; different handles may be
//!   used from different threads.
// An FFI boundary dereferences the caller's pointers; each `unsafe` block
// states the contract the header documents.
#![allow(unsafe_code)]

mod error;
mod extractor;
mod features;
mod geometry;
mod matching;

pub use error::{liftfeat_last_error, LiftfeatStatus};
pub use extractor::{
    liftfeat_extract_file, liftfeat_extract_gray, liftfeat_extractor_free, liftfeat_extractor_new,
    liftfeat_extractor_options_default, LiftfeatExtractor, LiftfeatExtractorOptions,
    LIFTFEAT_PRECISION_FP32, LIFTFEAT_PRECISION_INT8,
};
pub use features::{
    liftfeat_features_descriptors, liftfeat_features_free, liftfeat_features_keypoints,
    liftfeat_features_len, liftfeat_features_normals, LiftfeatFeatures, LiftfeatKeypoint,
};
pub use geometry::liftfeat_estimate_homography;
pub use matching::{
    liftfeat_match, liftfeat_match_options_default, LiftfeatMatch, LiftfeatMatchOptions,
};

/// Length of a descriptor, in floats. (A literal, so that cbindgen writes
/// it into the header; the assertion below ties it to the library.)
pub const LIFTFEAT_DESCRIPTOR_DIM: usize = 64;
/// Length of a normal, in floats (x, y, z).
pub const LIFTFEAT_NORMAL_DIM: usize = 3;

const _: () = assert!(LIFTFEAT_DESCRIPTOR_DIM == liftfeat::DESCRIPTOR_DIM);
const _: () = assert!(LIFTFEAT_NORMAL_DIM == liftfeat::NORMAL_CHANNELS);
