//! COLMAP databases (feature `colmap`): liftfeat's keypoints, descriptors,
//! matches and two-view geometries written into the SQLite file that
//! COLMAP's mappers (`colmap mapper`, `pycolmap.incremental_mapping`) read.
//!
//! | module | what it does |
//! |---|---|
//! | `schema` | the tables of COLMAP 3.12 and later (rigs and frames included), created if missing |
//! | [`camera`] | camera models and their parameters in COLMAP's pixel convention |
//! | [`pairs`] | which image pairs are matched: exhaustive, sequential, or a pair list |
//! | [`database`] | the writer: one transaction per run, committed at the end |
//!
//! # Conventions
//! - Pixels: COLMAP puts the centre of the top-left pixel at (0.5, 0.5),
//!   liftfeat (and OpenCV) at (0, 0); keypoints, principal points and
//!   two-view geometries are written in COLMAP's convention
//!   ([`COLMAP_PIXEL_OFFSET`] added).
//! - Descriptors: COLMAP stores unsigned bytes; liftfeat's int8 descriptors
//!   are stored offset by [`DESCRIPTOR_BYTE_OFFSET`] (`u8 = i8 + 128`), 64
//!   per keypoint, with the descriptor type "undefined" (they are not SIFT).
//! - Image pairs: the pair of images `a < b` has the id
//!   `a * MAX_IMAGE_ID + b` ([`pair_id`]); its match columns are the
//!   keypoint indices of `a` then of `b`.
//! - Blobs are little-endian, as COLMAP writes them on every platform it
//!   supports.

pub mod camera;
pub mod database;
pub mod pairs;
mod schema;

pub use camera::{Camera, CameraModel};
pub use database::{CameraId, Database, ImageId, TwoViewGeometry};
pub use pairs::{pair_id, PairSelection, MAX_IMAGE_ID};

/// Added to liftfeat's pixel coordinates (pixel centres at integers) to give
/// COLMAP's (the top-left pixel's centre at (0.5, 0.5)).
pub const COLMAP_PIXEL_OFFSET: f64 = 0.5;
/// Added to an int8 descriptor value to store it as COLMAP's unsigned byte.
pub const DESCRIPTOR_BYTE_OFFSET: i16 = 128;
