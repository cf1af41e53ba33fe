//! The native keypoint and descriptor heads (`Model::native_heads`): used
//! beside the native normal head when both heads are plain chains that
//! nothing else reads into, and then with tract's outputs.
// Helpers outside #[test] functions fail the test by panicking, as tests do.
#![allow(clippy::unwrap_used, clippy::panic)]

use liftfeat::Model;
use liftfeat_tests::Fixture;

use crate::support::native::{assert_close, config, kernel_here};
use crate::support::outputs::{all_outputs, with_output};

/// Both parity fixtures: the default model and the seeded one (PyTorch's
/// plain export).
fn fixtures() -> [Fixture; 2] {
    [Fixture::open("trained").unwrap(), Fixture::seeded()]
}

#[test]
fn the_heads_give_tract_outputs_and_can_be_turned_off() {
    for f in fixtures() {
        let input = f.f32("left/input").data;
        let tract_config = config(&f).with_native_heads(false);
        let mut tract = Model::from_path(f.model_path(), tract_config).unwrap();
        assert!(!tract.native_heads());
        let want = all_outputs(&mut tract, &input);
        for threads in [1, 2] {
            let c = config(&f).with_threads(threads);
            let mut native = Model::from_path(f.model_path(), c).unwrap();
            assert_eq!(native.native_heads(), kernel_here());
            let got = all_outputs(&mut native, &input);
            let what = format!("{:?}, {threads} thread(s)", f.model_path());
            assert_close(&got, &want, c, &what);
            // A fork has its own buffers and run state, and gives the same
            // values; so does a second run.
            let mut fork = native.fork().unwrap();
            assert_eq!(fork.native_heads(), native.native_heads());
            assert_eq!(all_outputs(&mut fork, &input), got);
            assert_eq!(all_outputs(&mut native, &input), got);
        }
    }
}

#[test]
fn the_heads_are_native_only_beside_the_native_normal_head() {
    let f = Fixture::open("trained").unwrap();
    let model = Model::from_path(f.model_path(), config(&f).with_native_normals(false)).unwrap();
    assert!(!model.native_heads());
}

#[test]
fn a_head_tensor_read_outside_the_heads_leaves_them_to_tract() {
    let f = Fixture::seeded();
    let input = f.f32("left/input").data;
    let mut tract = Model::from_path(f.model_path(), config(&f).with_native_heads(false)).unwrap();
    let want = all_outputs(&mut tract, &input);
    // The first ReLU of each head, inside it.
    for tensor in [
        "/keypoint_head/layer1/layer/layer.2/Relu_output_0",
        "/descriptor_head/layer/layer.0/layer/layer.2/Relu_output_0",
    ] {
        let bytes = with_output(&f.model_path(), tensor);
        let mut model = Model::from_bytes(&bytes, config(&f)).unwrap();
        assert!(!model.native_heads(), "{tensor}");
        assert_eq!(model.native_normals(), kernel_here());
        let got = all_outputs(&mut model, &input);
        assert_close(&got, &want, config(&f), tensor);
    }
}

#[test]
fn compiled_models_leave_the_heads_to_tract() {
    let f = Fixture::seeded();
    let onnx = std::fs::read(f.model_path()).unwrap();
    let compiled = Model::compile(&onnx, config(&f)).unwrap();
    let model = Model::from_bytes(&compiled, config(&f)).unwrap();
    assert!(!model.native_heads());
}

#[test]
fn the_lifting_gives_tract_outputs_and_can_be_turned_off() {
    // The default model's lifting is in the exporter's form (the seeded
    // fixture's, PyTorch's fixed-size export, is left to tract).
    let f = Fixture::open("trained").unwrap();
    let input = f.f32("left/input").data;
    let mut tract =
        Model::from_path(f.model_path(), config(&f).with_native_lifting(false)).unwrap();
    assert!(!tract.native_lifting());
    assert_eq!(tract.native_heads(), kernel_here());
    let want = all_outputs(&mut tract, &input);
    for threads in [1, 2] {
        let c = config(&f).with_threads(threads);
        let mut native = Model::from_path(f.model_path(), c).unwrap();
        assert_eq!(native.native_lifting(), kernel_here());
        let got = all_outputs(&mut native, &input);
        assert_close(&got, &want, c, &format!("{threads} thread(s)"));
        let mut fork = native.fork().unwrap();
        assert_eq!(fork.native_lifting(), native.native_lifting());
        assert_eq!(all_outputs(&mut fork, &input), got);
    }
    let seeded = Fixture::seeded();
    let model = Model::from_path(seeded.model_path(), config(&seeded)).unwrap();
    assert!(!model.native_lifting());
    let heads_off = config(&f).with_native_heads(false);
    assert!(!Model::from_path(f.model_path(), heads_off)
        .unwrap()
        .native_lifting());
}
