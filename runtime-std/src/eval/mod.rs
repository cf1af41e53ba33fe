//! Evaluation: readers of the standard benchmark layouts and the metrics of
//! the paper's tables and of visual odometry. Estimation itself lives in
//! `geometry`; this module only reads ground truth and scores estimates.
//!
//! | module | what it does |
//! |---|---|
//! | [`hpatches`] | the HPatches sequence layout (`i_*` / `v_*`, `1.ppm` .. `6.ppm`, `H_1_k`) |
//! | [`homography_metrics`] | corner error, mean homography accuracy split by kind |
//! | [`pairs`] | the 38-token relative-pose pairs file (MegaDepth-1500 / ScanNet-1500 style) |
//! | [`pose_metrics`] | rotation / translation angle errors, pose AUC |
//! | [`kitti`] | KITTI pose files |
//!
//! The pose type [`RigidTransform`] and the trajectory metrics (ATE with
//! Umeyama alignment, RPE) are geometry ([`crate::geometry::rigid`],
//! [`crate::geometry::trajectory`]), re-exported here.
//!
//! Failed estimates are scored as an infinite error (a miss at every threshold).

pub mod homography_metrics;
pub mod hpatches;
pub mod kitti;
pub mod pairs;
pub mod pose_metrics;
mod text;

pub use crate::geometry::{
    absolute_trajectory_error, relative_pose_error, Alignment, Ate, Mat3, Point2, RigidTransform,
    Rpe,
};
pub use homography_metrics::{corner_error, HomographyAccuracy, MHA_THRESHOLDS_PX};
pub use hpatches::{read_hpatches, HomographyPair, Sequence, SequenceKind};
pub use kitti::{read_kitti_poses, write_kitti_poses};
pub use pairs::{read_pairs, PosePair};
pub use pose_metrics::{
    pose_auc, pose_error_deg, rotation_error_deg, translation_error_deg, AUC_THRESHOLDS_DEG,
};
