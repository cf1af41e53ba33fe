//! The native stem (`Model::native_stem`): used only when the graph's first
//! two or three stages are exactly LiftFeat's, and then with tract's outputs.
// Helpers outside #[test] functions fail the test by panicking, as tests do.
#![allow(clippy::unwrap_used, clippy::panic)]

use liftfeat::Model;
use liftfeat_tests::Fixture;

use crate::support::native::{config, kernel_here, max_diff};
use crate::support::outputs::{all_outputs, with_output};

/// Largest difference allowed between the stem and tract alone, per output
/// value (both are within 1e-3 of PyTorch: `parity.rs`).
const TOLERANCE: f32 = 1e-3;

#[test]
fn the_stem_gives_tract_outputs_and_can_be_turned_off() {
    let f = Fixture::seeded();
    let input = f.f32("left/input").data;
    let mut native = Model::from_path(f.model_path(), config(&f)).unwrap();
    let mut tract = Model::from_path(f.model_path(), config(&f).with_native_stem(false)).unwrap();
    assert_eq!(native.native_stem(), kernel_here());
    assert!(!tract.native_stem());
    let d = max_diff(
        &all_outputs(&mut native, &input),
        &all_outputs(&mut tract, &input),
    );
    assert!(d <= TOLERANCE, "stem and tract differ by {d}");
    // A fork has its own stem buffers and gives the same values.
    let mut fork = native.fork().unwrap();
    assert_eq!(fork.native_stem(), native.native_stem());
    assert_eq!(
        all_outputs(&mut fork, &input),
        all_outputs(&mut native, &input)
    );
}

#[test]
fn a_stem_tensor_read_outside_the_stem_leaves_the_graph_to_tract() {
    let f = Fixture::seeded();
    let input = f.f32("left/input").data;
    let mut tract = Model::from_path(f.model_path(), config(&f).with_native_stem(false)).unwrap();
    let want = all_outputs(&mut tract, &input);
    // conv1a's ReLU inside the stem, and the second stage's output (which
    // the stem needs): tract alone. conv3a's ReLU, and the third stage's
    // output: a two-stage stem.
    let cases = [
        ("/Relu_output_0", false),
        ("/MaxPool_1_output_0", false),
        ("/Relu_4_output_0", true),
        ("/MaxPool_2_output_0", true),
    ];
    for (tensor, native) in cases {
        let bytes = with_output(&f.model_path(), tensor);
        let mut model = Model::from_bytes(&bytes, config(&f)).unwrap();
        assert_eq!(model.native_stem(), native && kernel_here(), "{tensor}");
        let d = max_diff(&all_outputs(&mut model, &input), &want);
        assert!(d <= TOLERANCE, "{tensor}: {d}");
    }
}
