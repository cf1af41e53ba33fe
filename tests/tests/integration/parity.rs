//! Parity with the reference Python pipeline (MODEL.md §5) on two fixture
//! sets: `tests/data/parity/seeded` (seeded random weights, its own ONNX) and
//! `tests/data/parity/trained` (the shipped weights; its manifest points at
//! `runtime-std/models/liftfeat.onnx`). Keypoints identical, descriptors
//! within 1e-4, matches identical. Three levels: post-processing on the
//! PyTorch tensors, tract against PyTorch, and the whole Rust pipeline from
//! the PNGs.
// Helpers outside #[test] functions fail the test by panicking, as tests do.
#![allow(clippy::unwrap_used, clippy::panic)]

use liftfeat::{
    ExtractConfig, Extractor, Features, Image, MatchOptions, Matcher, Matches, Model, ModelConfig,
    ResizeMode, DEFAULT_MAX_PIXELS,
};
use liftfeat_core::backend::Backend;
use liftfeat_core::view::Logits;
use liftfeat_tests::{max_abs_diff, score_diff, Fixture, FixtureBackend};

use crate::support::native::kernel_here;

/// Largest accepted descriptor difference (MODEL.md §5).
const DESCRIPTOR_TOL: f32 = 1e-4;
/// Largest accepted difference of scores, normals and similarities computed
/// from the same tensors in another order of float operations.
const FLOAT_TOL: f32 = 1e-5;
/// Bound on score and normal differences when the tensors come from tract
/// instead of PyTorch (measured: scores 4e-5, normal maps 1.2e-4).
const NETWORK_TOL: f32 = 1e-3;
/// Sanity bound on tract's logit difference from PyTorch (measured about
/// 1e-3 with the seeded model: another convolution summation order on
/// logits of magnitude ~10); the keypoint-level effect is checked by (3).
const LOGIT_TOL: f32 = 1e-2;
/// Largest accepted difference of keypoints mapped back from a scaled
/// image, in original pixels (f32 against float64 arithmetic).
const FIT_TOL: f32 = 1e-4;
/// Sides of the fixture pair, matched left -> right.
const SIDES: [&str; 2] = ["left", "right"];

fn image(f: &Fixture, side: &str) -> Image {
    Image::open(f.image_path(side), DEFAULT_MAX_PIXELS).unwrap()
}

fn parity_config(f: &Fixture) -> ExtractConfig {
    assert_eq!(f.manifest.nms_window, 5, "fixture NMS window");
    ExtractConfig::reference().with_threshold(f.manifest.detection_threshold)
}

/// Reference keypoints of `side` as (x, y) pairs.
fn reference_xy(f: &Fixture, name: &str) -> Vec<(i32, i32)> {
    f.i32(name)
        .data
        .chunks_exact(2)
        .map(|c| (c[0], c[1]))
        .collect()
}

fn xy(feats: &Features) -> Vec<(i32, i32)> {
    feats
        .keypoints()
        .iter()
        .map(|k| {
            assert_eq!(k.x.fract(), 0.0, "detector keypoints are integer pixels");
            (k.x as i32, k.y as i32)
        })
        .collect()
}

/// Reference matches as (i, j) pairs.
fn reference_pairs(f: &Fixture) -> Vec<(u32, u32)> {
    f.i32("matches/pairs")
        .data
        .chunks_exact(2)
        .map(|c| (c[0] as u32, c[1] as u32))
        .collect()
}

fn pairs(m: &Matches) -> Vec<(u32, u32)> {
    m.as_slice().iter().map(|m| (m.i, m.j)).collect()
}

/// Compares one side's features with the reference (scores and normals
/// within `tol`), returns the descriptor max abs difference.
fn check_side(f: &Fixture, side: &str, feats: &Features, tol: f32) -> f32 {
    assert_eq!(
        xy(feats),
        reference_xy(f, &format!("{side}/keypoints")),
        "{side} keypoints"
    );
    let scores: Vec<f32> = feats.keypoints().iter().map(|k| k.score).collect();
    let ds = max_abs_diff(&scores, &f.f32(&format!("{side}/scores")).data);
    assert!(ds <= tol, "{side} scores differ by {ds:e}");
    let dn = max_abs_diff(
        feats.normals(),
        &f.f32(&format!("{side}/keypoint_normals")).data,
    );
    assert!(dn <= tol, "{side} normals differ by {dn:e}");
    let dd = max_abs_diff(
        feats.descriptors(),
        &f.f32(&format!("{side}/keypoint_descriptors")).data,
    );
    assert!(dd <= DESCRIPTOR_TOL, "{side} descriptors differ by {dd:e}");
    dd
}

/// Compares matches with the reference (similarities within `tol`).
fn check_matches(f: &Fixture, m: &Matches, tol: f32) {
    assert!(
        f.manifest.min_cossim <= 0.0,
        "fixture matches have no similarity floor"
    );
    assert_eq!(pairs(m), reference_pairs(f), "matches");
    let sims: Vec<f32> = m.as_slice().iter().map(|m| m.similarity).collect();
    let d = max_abs_diff(&sims, &f.f32("matches/similarity").data);
    assert!(d <= tol, "similarities differ by {d:e}");
}

/// Fixture set of the shipped weights.
fn trained() -> Fixture {
    Fixture::open("trained").unwrap()
}

fn postprocessing_on_pytorch_tensors(f: &Fixture) {
    let mut feats = Vec::new();
    for side in SIDES {
        let mut ex = Extractor::new(FixtureBackend::new(f, side), parity_config(f)).unwrap();
        let out = ex.extract(&image(f, side)).unwrap();
        let input_diff = ex.backend().input_diff;
        assert_eq!(
            input_diff, 0.0,
            "{side}: preprocessing differs from the reference input"
        );
        let dd = check_side(f, side, &out, FLOAT_TOL);
        eprintln!(
            "(1) {side}: {} keypoints identical, descriptor max abs diff {dd:e}",
            out.len()
        );
        feats.push(out);
    }
    let m = Matcher::new(MatchOptions::new())
        .unwrap()
        .match_features(&feats[0], &feats[1])
        .unwrap();
    check_matches(f, &m, FLOAT_TOL);
    eprintln!("(1) {} matches identical", m.len());
}

/// Reference top-k of `side` as ((x, y), score), sorted by descending score.
///
/// With fewer keypoints than k the Python reference applies no top-k and
/// leaves them in row-major order; a stable sort by descending score gives
/// the order top-k defines (ties keep row-major order), which is a no-op on
/// an already sorted list.
fn reference_top_k(f: &Fixture, side: &str) -> Vec<((i32, i32), f32)> {
    let xy = reference_xy(f, &format!("{side}/topk_keypoints"));
    let scores = f.f32(&format!("{side}/topk_scores")).data;
    assert_eq!(xy.len(), scores.len(), "{side}: top-k arrays");
    let mut out: Vec<_> = xy.into_iter().zip(scores).collect();
    out.sort_by(|a, b| b.1.total_cmp(&a.1));
    out
}

fn top_k_on_pytorch_tensors(f: &Fixture) {
    for side in SIDES {
        let cfg = parity_config(f).with_top_k(Some(f.manifest.top_k));
        let mut ex = Extractor::new(FixtureBackend::new(f, side), cfg).unwrap();
        let out = ex.extract(&image(f, side)).unwrap();
        let (want_xy, want_scores): (Vec<_>, Vec<_>) = reference_top_k(f, side).into_iter().unzip();
        assert_eq!(xy(&out), want_xy, "{side} top-k");
        let scores: Vec<f32> = out.keypoints().iter().map(|k| k.score).collect();
        let d = max_abs_diff(&scores, &want_scores);
        assert!(d <= FLOAT_TOL, "{side} top-k scores differ by {d:e}");
    }
}

/// Which layers run natively: the stem, the normal head.
type Native = (bool, bool);
/// Every path the parity tests run: all native, the stem only, tract alone.
const PATHS: [Native; 3] = [(true, true), (true, false), (false, false)];

/// Loads the fixture's model at its padded size, with the native stem and
/// normal head or with tract alone.
fn fixture_model(f: &Fixture, (stem, normals): Native) -> Model {
    let p = f.manifest.padded_size;
    let config = ModelConfig::new(p.height, p.width)
        .with_native_stem(stem)
        .with_native_normals(normals);
    let model = Model::from_path(f.model_path(), config).unwrap();
    assert_eq!(model.native_stem(), stem && kernel_here());
    assert_eq!(model.native_normals(), normals && kernel_here());
    model
}

fn tract_pipeline_from_the_pngs(f: &Fixture) {
    for native in PATHS {
        eprintln!("(3) native stem, normal head: {native:?}");
        pipeline_from_the_pngs(f, native);
    }
}

fn pipeline_from_the_pngs(f: &Fixture, native: Native) {
    let mut ex = Extractor::new(fixture_model(f, native), parity_config(f)).unwrap();
    let mut feats = Vec::new();
    for side in SIDES {
        let out = ex.extract(&image(f, side)).unwrap();
        let reference = reference_xy(f, &format!("{side}/keypoints"));
        let got = xy(&out);
        let missing = reference.iter().filter(|k| !got.contains(k)).count();
        let extra = got.iter().filter(|k| !reference.contains(k)).count();
        eprintln!(
            "(3) {side}: {} keypoints (reference {}), {missing} missing, {extra} extra",
            got.len(),
            reference.len()
        );
        let dd = check_side(f, side, &out, NETWORK_TOL);
        eprintln!("(3) {side}: keypoints identical, descriptor max abs diff {dd:e}");
        feats.push(out);
    }
    let m = Matcher::new(MatchOptions::new())
        .unwrap()
        .match_features(&feats[0], &feats[1])
        .unwrap();
    check_matches(f, &m, DESCRIPTOR_TOL);
    eprintln!("(3) {} matches identical", m.len());
}

fn tract_outputs_close_to_pytorch(f: &Fixture) {
    for native in PATHS {
        eprintln!("(2) native stem, normal head: {native:?}");
        outputs_close_to_pytorch(f, native);
    }
}

fn outputs_close_to_pytorch(f: &Fixture, native: Native) {
    let mut model = fixture_model(f, native);
    for side in SIDES {
        let out = model.infer(&f.f32(&format!("{side}/input")).data).unwrap();
        let Logits::F32(logits) = out.logits else {
            panic!("f32 logits expected")
        };
        let normals: Vec<f32> = (0..3)
            .flat_map(|c| out.normals.channel(c).to_vec())
            .collect();
        let d = max_abs_diff(
            out.descriptors.as_slice(),
            &f.f32(&format!("{side}/descriptors")).data,
        );
        let k = max_abs_diff(logits.as_slice(), &f.f32(&format!("{side}/logits")).data);
        let n = max_abs_diff(&normals, &f.f32(&format!("{side}/normals")).data);
        let s = score_diff(logits.as_slice(), &f.f32(&format!("{side}/logits")).data);
        eprintln!(
            "(2) {side}: tract vs PyTorch max abs diff: descriptors {d:e}, logits {k:e}, scores {s:e}, normals {n:e}"
        );
        if let Some(m) = f.manifest.score_decision_margins.get(side) {
            eprintln!(
                "(2) {side}: reference decision margins: threshold {:e}, nms {:e}",
                m.threshold, m.nms
            );
        }
        assert!(d <= DESCRIPTOR_TOL, "{side}: descriptor map {d:e}");
        assert!(n <= NETWORK_TOL, "{side}: normal map {n:e}");
        assert!(k <= LOGIT_TOL, "{side}: logits {k:e}");
    }
}

#[test]
fn seeded_postprocessing_on_pytorch_tensors_matches_the_reference() {
    postprocessing_on_pytorch_tensors(&Fixture::seeded());
}

#[test]
fn seeded_top_k_on_pytorch_tensors_matches_the_reference() {
    top_k_on_pytorch_tensors(&Fixture::seeded());
}

#[test]
fn seeded_tract_pipeline_from_the_pngs_matches_the_reference() {
    tract_pipeline_from_the_pngs(&Fixture::seeded());
}

#[test]
fn seeded_tract_outputs_are_close_to_pytorch() {
    tract_outputs_close_to_pytorch(&Fixture::seeded());
}

#[test]
fn trained_postprocessing_on_pytorch_tensors_matches_the_reference() {
    postprocessing_on_pytorch_tensors(&trained());
}

#[test]
fn trained_top_k_on_pytorch_tensors_matches_the_reference() {
    top_k_on_pytorch_tensors(&trained());
}

#[test]
fn trained_tract_pipeline_from_the_pngs_matches_the_reference() {
    tract_pipeline_from_the_pngs(&trained());
}

/// (4) `ResizeMode::Fit` (the CLI's `--min-side`): the whole pipeline on the
/// PNGs scaled up to the fixture's `fit/size` keeps the reference's
/// keypoints, in original pixels. Only the trained fixture has them: its
/// model is the shipped dynamic one.
#[test]
fn trained_fit_mode_from_the_pngs_matches_the_reference() {
    let f = trained();
    let size = f.i32("fit/size").data;
    let (w, h) = (size[0] as usize, size[1] as usize);
    let model = Model::from_path(f.model_path(), ModelConfig::for_image(w, h)).unwrap();
    let config = parity_config(&f).with_resize(ResizeMode::Fit);
    let mut ex = Extractor::new(model, config).unwrap();
    for side in SIDES {
        let out = ex.extract(&image(&f, side)).unwrap();
        let want = f.f32(&format!("{side}/fit_keypoints")).data;
        let got: Vec<f32> = out.keypoints().iter().flat_map(|k| [k.x, k.y]).collect();
        assert_eq!(got.len(), want.len(), "{side}: keypoint count");
        let d = max_abs_diff(&got, &want);
        eprintln!(
            "(4) {side}: {} keypoints at {w}x{h}, max abs diff {d:e} px",
            out.len()
        );
        assert!(d <= FIT_TOL, "{side}: keypoints differ by {d:e} px");
    }
}

#[test]
fn trained_tract_outputs_are_close_to_pytorch() {
    tract_outputs_close_to_pytorch(&trained());
}
