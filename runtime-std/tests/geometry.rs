//! Robust geometry against synthetic scenes with known answers: exact
//! recovery without noise, accuracy with noise and outliers, and clear
//! errors on degenerate input.
// Helpers outside #[test] functions fail the test by panicking, as tests do.
#![allow(clippy::unwrap_used, clippy::panic)]

mod geometry {
    pub mod scene;
}
#[path = "geometry/essential.rs"]
mod essential;
#[path = "geometry/fundamental.rs"]
mod fundamental;
#[path = "geometry/homography.rs"]
mod homography;
