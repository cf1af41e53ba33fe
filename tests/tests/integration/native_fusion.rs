//! The native stages 4-5 and fusion (`Model::native_fusion`): used between
//! the native stem and normal head when the graph has them in the
//! exporter's form, and then with tract's outputs; with the native heads
//! and lifting too, tract runs no part of the network.
// Helpers outside #[test] functions fail the test by panicking, as tests do.
#![allow(clippy::unwrap_used, clippy::panic)]

use liftfeat::Model;
use liftfeat_tests::Fixture;

use crate::support::native::{assert_close, config, kernel_here};
use crate::support::outputs::all_outputs;

#[test]
fn the_fusion_gives_tract_outputs_and_can_be_turned_off() {
    let f = Fixture::open("trained").unwrap();
    let input = f.f32("left/input").data;
    let mut tract = Model::from_path(f.model_path(), config(&f).with_native_fusion(false)).unwrap();
    assert!(!tract.native_fusion());
    let want = all_outputs(&mut tract, &input);
    for threads in [1, 2] {
        let c = config(&f).with_threads(threads);
        let mut native = Model::from_path(f.model_path(), c).unwrap();
        assert_eq!(native.native_fusion(), kernel_here());
        // Every part native: tract only parsed the graph.
        assert_eq!(native.native_lifting(), kernel_here());
        let got = all_outputs(&mut native, &input);
        assert_close(&got, &want, c, &format!("{threads} thread(s)"));
        let mut fork = native.fork().unwrap();
        assert_eq!(fork.native_fusion(), native.native_fusion());
        assert_eq!(all_outputs(&mut fork, &input), got);
        assert_eq!(all_outputs(&mut native, &input), got);
    }
}

#[test]
fn the_fusion_is_native_only_between_the_native_stem_and_normal_head() {
    let f = Fixture::open("trained").unwrap();
    for c in [
        config(&f).with_native_stem(false),
        config(&f).with_native_normals(false),
    ] {
        assert!(!Model::from_path(f.model_path(), c).unwrap().native_fusion());
    }
    // PyTorch's own export upsamples with Resize: left to tract.
    let seeded = Fixture::seeded();
    let model = Model::from_path(seeded.model_path(), config(&seeded)).unwrap();
    assert!(!model.native_fusion());
    assert_eq!(model.native_heads(), kernel_here());
}

#[test]
fn compiled_models_leave_the_fusion_to_tract() {
    let f = Fixture::open("trained").unwrap();
    let onnx = std::fs::read(f.model_path()).unwrap();
    let compiled = Model::compile(&onnx, config(&f)).unwrap();
    let model = Model::from_bytes(&compiled, config(&f)).unwrap();
    assert!(!model.native_fusion());
}
