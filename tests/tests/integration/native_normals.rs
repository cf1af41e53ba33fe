//! The native normal head (`Model::native_normals`): used only when the
//! graph's head is in a known exported form that nothing else reads into,
//! and then with tract's outputs.
// Helpers outside #[test] functions fail the test by panicking, as tests do.
#![allow(clippy::unwrap_used, clippy::panic)]

use std::path::PathBuf;

use liftfeat::{Model, ModelConfig};
use liftfeat_tests::Fixture;

use crate::support::native::{assert_close, config, kernel_here};
use crate::support::outputs::{all_outputs, with_output};

/// Both parity fixtures: the default model (the exporter's direct form)
/// and the seeded one (PyTorch's plain form).
fn fixtures() -> [Fixture; 2] {
    [Fixture::open("trained").unwrap(), Fixture::seeded()]
}

#[test]
fn the_head_gives_tract_outputs_and_can_be_turned_off() {
    for f in fixtures() {
        let input = f.f32("left/input").data;
        let tract_config = config(&f).with_native_normals(false);
        let mut tract = Model::from_path(f.model_path(), tract_config).unwrap();
        assert!(!tract.native_normals());
        let want = all_outputs(&mut tract, &input);
        for stem in [true, false] {
            let c = config(&f).with_native_stem(stem);
            let mut native = Model::from_path(f.model_path(), c).unwrap();
            assert_eq!(native.native_normals(), kernel_here());
            let got = all_outputs(&mut native, &input);
            let what = format!("{:?}, stem {stem}", f.model_path());
            assert_close(&got, &want, c, &what);
            // A fork has its own buffers and run state, and gives the same
            // values; so does a second run.
            let mut fork = native.fork().unwrap();
            assert_eq!(fork.native_normals(), native.native_normals());
            assert_eq!(all_outputs(&mut fork, &input), got);
            assert_eq!(all_outputs(&mut native, &input), got);
        }
    }
}

#[test]
fn two_threads_give_the_one_thread_outputs() {
    let f = Fixture::open("trained").unwrap();
    let input = f.f32("right/input").data;
    let mut one = Model::from_path(f.model_path(), config(&f)).unwrap();
    let mut two = Model::from_path(f.model_path(), config(&f).with_threads(2)).unwrap();
    let (a, b) = (all_outputs(&mut one, &input), all_outputs(&mut two, &input));
    assert_close(&a, &b, config(&f), "two threads");
}

#[test]
fn a_head_tensor_read_outside_the_head_leaves_it_to_tract() {
    let f = Fixture::seeded();
    let input = f.f32("left/input").data;
    let tract_config = config(&f).with_native_normals(false);
    let mut tract = Model::from_path(f.model_path(), tract_config).unwrap();
    let want = all_outputs(&mut tract, &input);
    // The first step's output, inside the head.
    let bytes = with_output(&f.model_path(), "/depth_head/LeakyRelu_output_0");
    let mut model = Model::from_bytes(&bytes, config(&f)).unwrap();
    assert!(!model.native_normals());
    assert_close(&all_outputs(&mut model, &input), &want, config(&f), "read");
}

/// The int8 model shipped beside the default one.
fn int8_model() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../runtime-std/models/liftfeat-int8.onnx")
}

#[test]
fn int8_models_leave_the_head_to_tract() {
    // The int8 model is exported at VGA.
    let int8 = Model::from_path(int8_model(), ModelConfig::new(480, 640)).unwrap();
    assert!(!int8.native_normals(), "the int8 head is quantised");
}

#[test]
fn compiled_models_run_the_head_unless_compiled_without_it() {
    let f = Fixture::seeded();
    let onnx = std::fs::read(f.model_path()).unwrap();
    let input = f.f32("left/input").data;
    let mut want = Model::from_path(f.model_path(), config(&f)).unwrap();
    let want = all_outputs(&mut want, &input);
    for native in [true, false] {
        let c = config(&f).with_native_normals(native);
        let compiled = Model::compile(&onnx, c).unwrap();
        // The file decides, not the loading configuration.
        let mut model = Model::from_bytes(&compiled, config(&f)).unwrap();
        assert_eq!(model.native_normals(), native);
        assert_close(&all_outputs(&mut model, &input), &want, c, "compiled");
    }
}
