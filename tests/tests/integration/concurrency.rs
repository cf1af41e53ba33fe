//! Several threads, each with its own `Extractor`, give bit-for-bit the
//! features of a sequential run: models from `Model::fork` (shared plan) and
//! from a per-thread `Model::from_bytes`. Bounded in iterations, with a
//! generous hang guard that fails the test instead of blocking it.
// Helpers outside #[test] functions fail the test by panicking, as tests do.
#![allow(clippy::unwrap_used, clippy::panic)]

use std::sync::mpsc;
use std::thread;
use std::time::Duration;

use liftfeat::{ExtractConfig, Extractor, Features, Image, Model, ModelConfig, DEFAULT_MAX_PIXELS};
use liftfeat_tests::Fixture;

/// Threads per kind of model (forked, loaded per thread).
const THREADS_PER_KIND: usize = 2;
/// Passes over both test images per thread.
const ITERATIONS: usize = 2;
/// Hang guard: far above any debug-build run on a loaded machine. Not a
/// speed assertion, only a bound on how long a deadlock can block CI.
const HANG_GUARD: Duration = Duration::from_secs(900);
/// Keypoints kept (top-k also exercises the heap and the count pass).
const TOP_K: usize = 256;

/// Everything the extractor returns, as raw bits, so that `-0.0 != 0.0`
/// and NaN payloads would show.
fn bits(f: &Features) -> Vec<u32> {
    let kps = f.keypoints().iter().flat_map(|k| [k.x, k.y, k.score]);
    let floats = kps
        .chain(f.descriptors().iter().copied())
        .chain(f.normals().iter().copied());
    let mut out: Vec<u32> = floats.map(f32::to_bits).collect();
    out.extend(f.descriptors_i8().iter().map(|&v| v as u8 as u32));
    out.push(f.detected() as u32);
    out
}

fn run_all(ex: &mut Extractor, images: &[Image]) -> Vec<Vec<u32>> {
    images
        .iter()
        .map(|img| bits(&ex.extract(img).unwrap()))
        .collect()
}

#[test]
fn threads_match_a_sequential_run_bit_for_bit() {
    let f = Fixture::seeded();
    let p = f.manifest.padded_size;
    let config = ModelConfig::new(p.height, p.width);
    let cfg = ExtractConfig::reference().with_top_k(Some(TOP_K));
    let images: Vec<Image> = ["left", "right"]
        .iter()
        .map(|s| Image::open(f.image_path(s), DEFAULT_MAX_PIXELS).unwrap())
        .collect();
    let bytes = std::fs::read(f.model_path()).unwrap();
    let base = Model::from_bytes(&bytes, config).unwrap();
    let reference = run_all(
        &mut Extractor::new(base.fork().unwrap(), cfg).unwrap(),
        &images,
    );
    assert!(
        reference.iter().all(|r| r.len() > 1),
        "the fixture images have keypoints"
    );

    let (tx, rx) = mpsc::channel();
    for t in 0..2 * THREADS_PER_KIND {
        let forked = t < THREADS_PER_KIND;
        // A fork is made here and moved; a per-thread model is loaded in the thread.
        let model = forked.then(|| base.fork().unwrap());
        let (tx, images, bytes, reference) =
            (tx.clone(), images.clone(), bytes.clone(), reference.clone());
        thread::spawn(move || {
            let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(move || {
                let model = model.unwrap_or_else(|| Model::from_bytes(&bytes, config).unwrap());
                let mut ex = Extractor::new(model, cfg).unwrap();
                (0..ITERATIONS).all(|_| run_all(&mut ex, &images) == reference)
            }));
            let _ = tx.send((t, forked, result.unwrap_or(false)));
        });
    }
    drop(tx);
    for _ in 0..2 * THREADS_PER_KIND {
        match rx.recv_timeout(HANG_GUARD) {
            Ok((t, forked, same)) => assert!(
                same,
                "thread {t} (forked: {forked}) differs from the sequential run"
            ),
            Err(e) => panic!("a thread did not finish within {HANG_GUARD:?}: {e}"),
        }
    }
}
