//! The integration tests of the workspace in one binary: each test binary
//! links tract, so one binary instead of fourteen keeps a clean test build to
//! a few hundred megabytes. Tests that need a process of their own
//! (`alloc.rs`: a counting global allocator; `board.rs`: a global executor
//! and thread affinity) stay separate binaries beside this folder.
//!
//! Run one module with a filter: `cargo test -p liftfeat-tests --test
//! integration parity::`.

mod support;

mod compiled;
mod concurrency;
mod degenerate;
mod errors;
mod eval_hpatches;
mod eval_pairs;
mod eval_trajectory;
mod extract;
mod integrity;
mod limits;
mod matcher_threads;
mod model;
mod native_fusion;
mod native_heads;
mod native_normals;
mod native_stem;
mod parity;
mod vo;
