//! Robust two-view geometry: homography, essential matrix with relative pose,
//! and fundamental matrix, each estimated from point matches with an
//! outliers-tolerant consensus (LO-RANSAC with truncated-quadratic scoring;
//! MAGSAC++ scoring as an option for the essential matrix, [`Scoring`]).
//!
//! The public API uses plain arrays ([`Point2`], [`Mat3`]); no linear
//! algebra types leak. The estimators are deterministic for a given
//! [`RobustConfig::seed`]. Camera poses and trajectories are
//! [`RigidTransform`]s; [`trajectory`] aligns and compares two of them. See `GEOMETRY.md` beside this file for the crates
//! that were evaluated and why the estimators are written here.
//!
//! ```
//! use liftfeat::geometry::{estimate_homography, RobustConfig};
//! # fn main() -> liftfeat::Result<()> {
//! // A shift by (5, -2) pixels.
//! let p0: Vec<[f64; 2]> = (0..20).map(|i| [(i % 5) as f64 * 10.0, (i / 5) as f64 * 7.0]).collect();
//! let p1: Vec<[f64; 2]> = p0.iter().map(|p| [p[0] + 5.0, p[1] - 2.0]).collect();
//! let est = estimate_homography(&p0, &p1, &RobustConfig::homography())?;
//! assert!((est.h[0][2] / est.h[2][2] - 5.0).abs() < 1e-6);
//! # Ok(()) }
//! ```

pub(crate) mod align;
pub(crate) mod align_matches;
mod config;
mod essential;
mod five_point;
mod fundamental;
mod homography;
mod intrinsics;
mod linalg;
mod magsac;
mod matched;
mod normalize;
mod points;
mod pose;
mod ransac;
mod refine_homography;
pub mod rigid;
pub mod trajectory;

pub use align::{align_points, refine_homography_by_alignment, AlignConfig, MAX_ALIGN_RADIUS};
pub use align_matches::{align_matches, aligned_pairs};
pub use config::{RobustConfig, Scoring, ESSENTIAL_THRESHOLD_PX, HOMOGRAPHY_THRESHOLD_PX};
pub use essential::{estimate_pose, PoseEstimate};
pub use fundamental::{estimate_fundamental, FundamentalEstimate};
pub use homography::{estimate_homography, HomographyEstimate};
pub use intrinsics::Intrinsics;
pub use matched::matched_points;
pub use rigid::RigidTransform;
pub use trajectory::{absolute_trajectory_error, relative_pose_error, Alignment, Ate, Rpe};

/// A pixel position `[x, y]` (column, row).
pub type Point2 = [f64; 2];

/// A 3x3 matrix, row-major: `m[row][col]`.
pub type Mat3 = [[f64; 3]; 3];
