//! The extractor's inputs, resize mode and threading.
// Helpers outside #[test] functions fail the test by panicking, as tests do.
#![allow(clippy::unwrap_used, clippy::panic)]

use liftfeat::{
    ExtractConfig, Extractor, Features, Image, ImageView, Model, ModelConfig, PixelFormat,
    ResizeMode, DEFAULT_MAX_PIXELS,
};
use liftfeat_tests::{max_abs_diff, Fixture, FixtureBackend};

/// Upscaling factor of the resize-mode test.
const UPSCALE: usize = 2;
/// Descriptor tolerance of MODEL.md §5.
const DESCRIPTOR_TOL: f32 = 1e-4;

fn left(f: &Fixture) -> Image {
    Image::open(f.image_path("left"), DEFAULT_MAX_PIXELS).unwrap()
}

fn extract(f: &Fixture, cfg: ExtractConfig, view: &ImageView<'_>) -> Features {
    let mut ex = Extractor::new(FixtureBackend::new(f, "left"), cfg).unwrap();
    let mut out = Features::new();
    ex.extract_into(view, &mut out).unwrap();
    out
}

#[test]
fn every_input_type_gives_the_same_features() {
    let f = Fixture::seeded();
    let img = left(&f);
    assert_eq!(img.format(), PixelFormat::Rgb8);
    let reference = extract(&f, ExtractConfig::reference(), &img.view());
    assert!(!reference.is_empty());
    let (w, h) = (img.width(), img.height());

    let rgb = image::RgbImage::from_raw(w as u32, h as u32, img.as_bytes().to_vec()).unwrap();
    let dynamic = image::DynamicImage::ImageRgb8(rgb.clone());
    let rgba = image::DynamicImage::ImageRgb8(rgb.clone()).to_rgba8();
    let mut ex =
        Extractor::new(FixtureBackend::new(&f, "left"), ExtractConfig::reference()).unwrap();
    assert_eq!(ex.extract(&rgb).unwrap().keypoints(), reference.keypoints());
    assert_eq!(
        ex.extract(&dynamic).unwrap().descriptors(),
        reference.descriptors()
    );
    assert_eq!(
        ex.extract(&rgba).unwrap().descriptors(),
        reference.descriptors()
    );

    // A raw buffer whose rows are padded to a larger stride.
    let stride = w * 3 + 5;
    let mut padded = vec![0xAB; stride * h];
    for y in 0..h {
        padded[y * stride..y * stride + w * 3]
            .copy_from_slice(&img.as_bytes()[y * w * 3..(y + 1) * w * 3]);
    }
    let view = ImageView::new(&padded, w, h, stride, PixelFormat::Rgb8).unwrap();
    assert_eq!(
        extract(&f, ExtractConfig::reference(), &view).descriptors(),
        reference.descriptors()
    );
}

#[test]
fn resize_mode_maps_keypoints_back_to_the_original_image() {
    let f = Fixture::seeded();
    let img = left(&f);
    let (w, h) = (img.width(), img.height());
    // Every pixel repeated UPSCALE x UPSCALE times: halving it back with
    // bilinear sampling at pixel centres gives the original exactly.
    let mut big = Vec::with_capacity(w * h * 3 * UPSCALE * UPSCALE);
    for y in 0..h * UPSCALE {
        for x in 0..w * UPSCALE {
            let i = ((y / UPSCALE) * w + x / UPSCALE) * 3;
            big.extend_from_slice(&img.as_bytes()[i..i + 3]);
        }
    }
    let big = Image::from_raw(big, w * UPSCALE, h * UPSCALE, PixelFormat::Rgb8).unwrap();
    let cfg = ExtractConfig::reference().with_resize(ResizeMode::Fit);
    let mut ex = Extractor::new(FixtureBackend::new(&f, "left"), cfg).unwrap();
    let scaled = ex.extract(&big).unwrap();
    assert_eq!(
        ex.backend().input_diff,
        0.0,
        "downscaled input equals the reference input"
    );
    let reference = extract(&f, ExtractConfig::reference(), &img.view());
    assert_eq!(scaled.len(), reference.len());
    let s = UPSCALE as f32;
    for (a, b) in scaled.keypoints().iter().zip(reference.keypoints()) {
        assert_eq!((a.x, a.y), ((b.x + 0.5) * s - 0.5, (b.y + 0.5) * s - 0.5));
        assert_eq!(a.score, b.score);
    }
    assert_eq!(scaled.descriptors(), reference.descriptors());
    assert_eq!(scaled.image_size().width, w * UPSCALE);
}

fn assert_send<T: Send>() {}

#[test]
fn one_extractor_per_thread_over_forked_models() {
    assert_send::<Model>();
    assert_send::<Extractor<Model>>();
    let f = Fixture::seeded();
    let p = f.manifest.padded_size;
    let model = Model::from_path(
        f.model_path(),
        ModelConfig::new(p.height, p.width).with_threads(2),
    )
    .unwrap();
    let models = [model.fork().unwrap(), model];
    let handles: Vec<_> = ["left", "right"]
        .into_iter()
        .zip(models)
        .map(|(side, model)| {
            let f = f.clone();
            std::thread::spawn(move || {
                let img = Image::open(f.image_path(side), DEFAULT_MAX_PIXELS).unwrap();
                let mut ex = Extractor::new(model, ExtractConfig::reference()).unwrap();
                (side, ex.extract(&img).unwrap())
            })
        })
        .collect();
    for h in handles {
        let (side, feats) = h.join().unwrap();
        let reference = f.i32(&format!("{side}/keypoints")).data;
        let got: Vec<i32> = feats
            .keypoints()
            .iter()
            .flat_map(|k| [k.x as i32, k.y as i32])
            .collect();
        assert_eq!(got, reference, "{side} keypoints");
        let d = max_abs_diff(
            feats.descriptors(),
            &f.f32(&format!("{side}/keypoint_descriptors")).data,
        );
        assert!(d <= DESCRIPTOR_TOL, "{side}: descriptors differ by {d:e}");
    }
}

#[test]
fn a_top_k_larger_than_the_image_keeps_every_keypoint_by_score() {
    let f = Fixture::seeded();
    let img = left(&f);
    let all = extract(&f, ExtractConfig::reference(), &img.view());
    let huge = extract(
        &f,
        ExtractConfig::reference().with_top_k(Some(usize::MAX)),
        &img.view(),
    );
    assert_eq!(huge.len(), all.len());
    assert!(
        huge.keypoints()
            .windows(2)
            .all(|w| w[0].score >= w[1].score),
        "sorted by score"
    );
    let mut a: Vec<_> = all
        .keypoints()
        .iter()
        .map(|k| (k.x as i32, k.y as i32))
        .collect();
    let mut b: Vec<_> = huge
        .keypoints()
        .iter()
        .map(|k| (k.x as i32, k.y as i32))
        .collect();
    a.sort_unstable();
    b.sort_unstable();
    assert_eq!(a, b);
}
