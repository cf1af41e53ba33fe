//! The C API called as a C program calls it: statuses, messages, capacity
//! negotiation, null handling, and a real pair end to end.
#![allow(unsafe_code, clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::ffi::{CStr, CString};
use std::path::PathBuf;
use std::ptr;

use liftfeat_c::*;

fn demo(name: &str) -> CString {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/data/images")
        .join(name);
    CString::new(p.to_str().unwrap()).unwrap()
}

fn last_error() -> String {
    // SAFETY: the library returns a NUL-terminated string.
    unsafe { CStr::from_ptr(liftfeat_last_error()) }
        .to_str()
        .unwrap()
        .to_owned()
}

struct Pair {
    ex: *mut LiftfeatExtractor,
    a: *mut LiftfeatFeatures,
    b: *mut LiftfeatFeatures,
}

impl Drop for Pair {
    fn drop(&mut self) {
        // SAFETY: live handles from the library (or null).
        unsafe {
            liftfeat_features_free(self.a);
            liftfeat_features_free(self.b);
            liftfeat_extractor_free(self.ex);
        }
    }
}

fn extract_demo() -> Pair {
    let mut p = Pair {
        ex: ptr::null_mut(),
        a: ptr::null_mut(),
        b: ptr::null_mut(),
    };
    // SAFETY: valid pointers throughout.
    unsafe {
        assert_eq!(
            liftfeat_extractor_new(ptr::null(), &mut p.ex),
            LiftfeatStatus::Ok
        );
        let (left, right) = (
            demo("oakd_bedroom_chair_left_160x120.png"),
            demo("oakd_bedroom_chair_right_160x120.png"),
        );
        assert_eq!(
            liftfeat_extract_file(p.ex, left.as_ptr(), &mut p.a),
            LiftfeatStatus::Ok
        );
        assert_eq!(
            liftfeat_extract_file(p.ex, right.as_ptr(), &mut p.b),
            LiftfeatStatus::Ok
        );
    }
    p
}

#[test]
fn the_demo_pair_matches_as_the_library_does() {
    let p = extract_demo();
    let (mut na, mut nb) = (0, 0);
    // SAFETY: live handles and writable outputs.
    unsafe {
        assert_eq!(liftfeat_features_len(p.a, &mut na), LiftfeatStatus::Ok);
        assert_eq!(liftfeat_features_len(p.b, &mut nb), LiftfeatStatus::Ok);
    }
    assert!(na > 0 && nb > 0);
    let mut matches = vec![LiftfeatMatch::default(); na.min(nb)];
    let mut count = 0;
    // SAFETY: the buffer holds `matches.len()` elements.
    let s = unsafe {
        liftfeat_match(
            p.a,
            p.b,
            ptr::null(),
            matches.as_mut_ptr(),
            matches.len(),
            &mut count,
        )
    };
    assert_eq!(s, LiftfeatStatus::Ok);
    assert!(count > 0 && count <= na.min(nb));

    // The same pair through the Rust library.
    let la = liftfeat::Image::open(
        demo("oakd_bedroom_chair_left_160x120.png")
            .to_str()
            .unwrap(),
        liftfeat::DEFAULT_MAX_PIXELS,
    )
    .unwrap();
    let lb = liftfeat::Image::open(
        demo("oakd_bedroom_chair_right_160x120.png")
            .to_str()
            .unwrap(),
        liftfeat::DEFAULT_MAX_PIXELS,
    )
    .unwrap();
    let model =
        liftfeat::Model::embedded(liftfeat::ModelConfig::for_image(la.width(), la.height()))
            .unwrap();
    let config = liftfeat::ExtractConfig::new().with_top_k(Some(4096));
    let mut ex = liftfeat::Extractor::new(model, config).unwrap();
    let (fa, fb) = (ex.extract(&la).unwrap(), ex.extract(&lb).unwrap());
    assert_eq!((fa.len(), fb.len()), (na, nb));
    let expected = liftfeat::Matcher::new(liftfeat::MatchOptions::new())
        .unwrap()
        .match_features(&fa, &fb)
        .unwrap();
    assert_eq!(count, expected.len());
    for (got, want) in matches[..count].iter().zip(expected.as_slice()) {
        assert_eq!((got.a, got.b), (want.i, want.j));
    }

    let mut kps = vec![LiftfeatKeypoint::default(); na];
    let mut written = 0;
    // SAFETY: the buffer holds `na` keypoints.
    let s = unsafe { liftfeat_features_keypoints(p.a, kps.as_mut_ptr(), na, &mut written) };
    assert_eq!((s, written), (LiftfeatStatus::Ok, na));
    assert_eq!(
        (kps[0].x, kps[0].y),
        (fa.keypoints()[0].x, fa.keypoints()[0].y)
    );

    let mut h = [0.0f64; 9];
    let mut mask = vec![0u8; count];
    let mut inliers = 0;
    // SAFETY: buffers of the documented sizes.
    let s = unsafe {
        liftfeat_estimate_homography(
            p.a,
            p.b,
            matches.as_ptr(),
            count,
            h.as_mut_ptr(),
            mask.as_mut_ptr(),
            &mut inliers,
        )
    };
    assert_eq!(s, LiftfeatStatus::Ok, "{}", last_error());
    assert_eq!(inliers, mask.iter().filter(|&&m| m == 1).count());
    assert!(inliers > 0);
}

#[test]
fn top_k_zero_runs_the_reference_pipeline() {
    let mut o = liftfeat_extractor_options_default();
    o.top_k = 0;
    let mut ex = ptr::null_mut();
    let path = demo("oakd_bedroom_chair_left_160x120.png");
    let mut f = ptr::null_mut();
    let mut n = 0;
    // SAFETY: valid pointers; the handles are freed at the end.
    let kps = unsafe {
        assert_eq!(liftfeat_extractor_new(&o, &mut ex), LiftfeatStatus::Ok);
        assert_eq!(
            liftfeat_extract_file(ex, path.as_ptr(), &mut f),
            LiftfeatStatus::Ok
        );
        assert_eq!(liftfeat_features_len(f, &mut n), LiftfeatStatus::Ok);
        let mut kps = vec![LiftfeatKeypoint::default(); n];
        let mut written = 0;
        assert_eq!(
            liftfeat_features_keypoints(f, kps.as_mut_ptr(), n, &mut written),
            LiftfeatStatus::Ok
        );
        liftfeat_features_free(f);
        liftfeat_extractor_free(ex);
        kps
    };
    let image =
        liftfeat::Image::open(path.to_str().unwrap(), liftfeat::DEFAULT_MAX_PIXELS).unwrap();
    let model = liftfeat::Model::embedded(liftfeat::ModelConfig::for_image(
        image.width(),
        image.height(),
    ))
    .unwrap();
    let mut reference =
        liftfeat::Extractor::new(model, liftfeat::ExtractConfig::reference()).unwrap();
    let want = reference.extract(&image).unwrap();
    assert_eq!(kps.len(), want.len());
    for (got, want) in kps.iter().zip(want.keypoints()) {
        assert_eq!((got.x, got.y), (want.x, want.y));
        assert_eq!(got.x.fract(), 0.0, "whole pixels");
    }
}

#[test]
fn the_embedded_int8_model_extracts() {
    let mut o = liftfeat_extractor_options_default();
    o.precision = LIFTFEAT_PRECISION_INT8;
    let mut ex = ptr::null_mut();
    let path = demo("oakd_bedroom_chair_left_160x120.png");
    let mut f = ptr::null_mut();
    // SAFETY: valid pointers; the handles are freed at the end.
    unsafe {
        assert_eq!(liftfeat_extractor_new(&o, &mut ex), LiftfeatStatus::Ok);
        assert_eq!(
            liftfeat_extract_file(ex, path.as_ptr(), &mut f),
            LiftfeatStatus::Ok
        );
        let mut n = 0;
        assert_eq!(liftfeat_features_len(f, &mut n), LiftfeatStatus::Ok);
        assert!(n > 10, "{n} keypoints");
        liftfeat_features_free(f);
        liftfeat_extractor_free(ex);
    }
}

#[test]
fn a_short_buffer_reports_the_needed_count() {
    let p = extract_demo();
    let mut n = 0;
    // SAFETY: live handle, writable output.
    unsafe { liftfeat_features_len(p.a, &mut n) };
    let mut small = vec![0.0f32; 10];
    let mut written = 0;
    // SAFETY: the buffer holds 10 floats.
    let s = unsafe { liftfeat_features_descriptors(p.a, small.as_mut_ptr(), 10, &mut written) };
    assert_eq!(s, LiftfeatStatus::Capacity);
    assert_eq!(written, n * LIFTFEAT_DESCRIPTOR_DIM);
    assert!(last_error().contains("descriptors"), "{}", last_error());
    let mut matches = [LiftfeatMatch::default(); 1];
    let mut count = 0;
    // SAFETY: the buffer holds 1 match.
    let s = unsafe { liftfeat_match(p.a, p.b, ptr::null(), matches.as_mut_ptr(), 1, &mut count) };
    assert_eq!(s, LiftfeatStatus::Capacity);
    assert!(count > 1);
}

#[test]
fn null_arguments_are_errors_with_a_message() {
    let mut ex = ptr::null_mut();
    let mut f = ptr::null_mut();
    // SAFETY: null is what is being tested; no pointer is dereferenced.
    unsafe {
        assert_eq!(
            liftfeat_extractor_new(ptr::null(), ptr::null_mut()),
            LiftfeatStatus::InvalidArgument
        );
        assert_eq!(last_error(), "out is null");
        assert_eq!(
            liftfeat_extract_file(ptr::null_mut(), ptr::null(), &mut f),
            LiftfeatStatus::InvalidArgument
        );
        assert_eq!(last_error(), "extractor is null");
        assert_eq!(
            liftfeat_extractor_new(ptr::null(), &mut ex),
            LiftfeatStatus::Ok
        );
        assert_eq!(
            liftfeat_extract_gray(ex, ptr::null(), 8, 8, 8, &mut f),
            LiftfeatStatus::InvalidArgument
        );
        assert_eq!(last_error(), "pixels is null");
        let px = [0u8; 64];
        assert_eq!(
            liftfeat_extract_gray(ex, px.as_ptr(), 8, 8, 4, &mut f),
            LiftfeatStatus::InvalidArgument
        );
        assert!(last_error().contains("stride 4"), "{}", last_error());
        liftfeat_features_free(ptr::null_mut());
        liftfeat_extractor_free(ex);
        liftfeat_extractor_free(ptr::null_mut());
    }
}

#[test]
fn bad_options_and_files_are_errors_in_the_libraries_words() {
    let mut ex = ptr::null_mut();
    let mut o = liftfeat_extractor_options_default();
    o.threshold = f32::NAN;
    // SAFETY: valid pointers.
    unsafe {
        assert_eq!(
            liftfeat_extractor_new(&o, &mut ex),
            LiftfeatStatus::InvalidArgument
        );
        assert!(last_error().contains("threshold"), "{}", last_error());
        let missing = CString::new("/nonexistent/model.onnx").unwrap();
        let mut o = liftfeat_extractor_options_default();
        o.model_path = missing.as_ptr();
        assert_eq!(liftfeat_extractor_new(&o, &mut ex), LiftfeatStatus::Model);
        assert!(
            last_error().contains("/nonexistent/model.onnx"),
            "{}",
            last_error()
        );

        let mut o = liftfeat_extractor_options_default();
        o.precision = 7;
        assert_eq!(
            liftfeat_extractor_new(&o, &mut ex),
            LiftfeatStatus::InvalidArgument
        );
        assert!(last_error().contains("precision 7"), "{}", last_error());
        o.precision = LIFTFEAT_PRECISION_INT8;
        o.model_path = missing.as_ptr();
        assert_eq!(
            liftfeat_extractor_new(&o, &mut ex),
            LiftfeatStatus::InvalidArgument
        );
        assert!(last_error().contains("embedded models"), "{}", last_error());

        assert_eq!(
            liftfeat_extractor_new(ptr::null(), &mut ex),
            LiftfeatStatus::Ok
        );
        let dir = std::env::temp_dir().join(format!("liftfeat-c-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let not_an_image = dir.join("not_an_image.png");
        std::fs::write(&not_an_image, b"this is not a PNG").unwrap();
        let path = CString::new(not_an_image.to_str().unwrap()).unwrap();
        let mut f = ptr::null_mut();
        assert_eq!(
            liftfeat_extract_file(ex, path.as_ptr(), &mut f),
            LiftfeatStatus::Image
        );
        assert!(f.is_null());
        assert!(!last_error().is_empty());
        liftfeat_extractor_free(ex);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
