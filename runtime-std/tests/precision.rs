//! `--precision fp32|int8`: the embedded int8 model at any size, on the
//! commands that run the network, and the flags it cannot be mixed with.
// Helpers outside #[test] functions fail the test by panicking, as tests do.
#![allow(clippy::unwrap_used)]

mod common;

use std::ffi::OsStr;

use common::{check_ok, liftfeat, slow_tests};
use liftfeat::{ExtractConfig, Extractor, Image, Model, ModelConfig, ModelPrecision, PixelFormat};

/// The demo pair's left image (160 x 120).
fn left() -> std::path::PathBuf {
    common::data().join("images/oakd_bedroom_chair_left_160x120.png")
}

/// stderr of a run that must fail.
fn failure(args: &[&OsStr]) -> String {
    let out = liftfeat(args);
    assert!(
        !out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn the_int8_model_runs_at_any_size_from_the_library() {
    if !slow_tests("the_int8_model_runs_at_any_size_from_the_library") {
        return;
    }
    for (w, h) in [(160, 128), (224, 160)] {
        let model =
            Model::embedded_with_precision(ModelConfig::for_image(w, h), ModelPrecision::Int8)
                .unwrap();
        let mut ex = Extractor::new(model, ExtractConfig::new()).unwrap();
        let gray = blocks(w, h);
        let frame = Image::from_raw(gray, w, h, PixelFormat::Gray8).unwrap();
        let f = ex.extract(&frame).unwrap();
        assert!(f.len() > 10, "{w}x{h}: {} keypoints", f.len());
    }
}

/// A deterministic blocky gray texture: 4 x 4 px blocks of hashed levels.
fn blocks(w: usize, h: usize) -> Vec<u8> {
    (0..w * h)
        .map(|i| {
            let (x, y) = ((i % w) / 4, (i / w) / 4);
            let v = (x as u32).wrapping_mul(73_856_093) ^ (y as u32).wrapping_mul(19_349_663);
            (v.wrapping_mul(2_654_435_761) >> 24) as u8
        })
        .collect()
}

#[test]
fn extract_and_bench_run_the_int8_model() {
    if !slow_tests("extract_and_bench_run_the_int8_model") {
        return;
    }
    let img = left();
    let stdout = check_ok(&liftfeat(&[
        "extract".as_ref(),
        img.as_os_str(),
        "--precision".as_ref(),
        "int8".as_ref(),
    ]));
    assert!(stdout.contains("keypoints"), "{stdout}");
    let stdout = check_ok(&liftfeat(&[
        "bench".as_ref(),
        "--size".as_ref(),
        "160x128".as_ref(),
        "--iters".as_ref(),
        "1".as_ref(),
        "--json".as_ref(),
        "--precision".as_ref(),
        "int8".as_ref(),
    ]));
    let json: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(json["precision"], "int8", "{stdout}");
    assert_eq!(
        json["native_stem"], false,
        "the int8 graph runs on tract alone"
    );
}

#[test]
fn precision_conflicts_with_a_model_file_and_int8_descriptors_is_its_own_flag() {
    let img = left();
    let err = failure(&[
        "extract".as_ref(),
        img.as_os_str(),
        "--precision".as_ref(),
        "int8".as_ref(),
        "--model".as_ref(),
        "m.onnx".as_ref(),
    ]);
    assert!(
        err.contains("--precision") && err.contains("--model"),
        "{err}"
    );
    let err = failure(&[
        "match".as_ref(),
        img.as_os_str(),
        img.as_os_str(),
        "--int8".as_ref(),
    ]);
    assert!(err.contains("--int8-descriptors"), "{err}");
    let err = failure(&[
        "extract".as_ref(),
        img.as_os_str(),
        "--precision".as_ref(),
        "int4".as_ref(),
    ]);
    assert!(err.contains("fp32") && err.contains("int8"), "{err}");
}

#[test]
fn compile_refuses_the_int8_model_with_the_reason() {
    let err = failure(&[
        "compile".as_ref(),
        "--size".as_ref(),
        "160x128".as_ref(),
        "--out".as_ref(),
        std::env::temp_dir().join("liftfeat-int8.lfc").as_os_str(),
        "--precision".as_ref(),
        "int8".as_ref(),
    ]);
    assert!(err.contains("int8 model cannot be compiled"), "{err}");
}
