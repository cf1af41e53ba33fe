//! `BoardProfile::install` in a process of its own (it sets tract's default
//! executor and this thread's affinity): the pool's threads are pinned, the
//! network runs on them and still matches the reference keypoints.
// Helpers outside #[test] functions fail the test by panicking, as tests do.
#![allow(clippy::unwrap_used, clippy::panic)]

use liftfeat::board::available_cores;
use liftfeat::{BoardProfile, ExtractConfig, Extractor, Image, Model, DEFAULT_MAX_PIXELS};
use liftfeat_tests::{slow_tests, Fixture};

/// Threads of the pool under test.
const THREADS: usize = 2;
/// Thread name prefix of the board's pool (`liftfeat-pin-0`, ...).
const POOL_THREAD: &str = "liftfeat-pin-";

/// `(name, Cpus_allowed_list)` of every thread of this process (Linux /proc).
fn threads() -> Vec<(String, String)> {
    let mut out = Vec::new();
    for task in std::fs::read_dir("/proc/self/task").unwrap() {
        let dir = task.unwrap().path();
        let name = std::fs::read_to_string(dir.join("comm")).unwrap();
        let status = std::fs::read_to_string(dir.join("status")).unwrap();
        let cpus = status
            .lines()
            .find_map(|l| l.strip_prefix("Cpus_allowed_list:"))
            .unwrap();
        out.push((name.trim().to_string(), cpus.trim().to_string()));
    }
    out
}

#[test]
fn installed_board_pins_its_pool_and_runs_the_network_on_it() {
    // Tract settings: a second install that disagrees is refused, not ignored.
    let mut pi4 = BoardProfile::by_name("raspberry-pi-4").unwrap();
    pi4.threads = 1;
    pi4.install().unwrap();
    let mut other = pi4.clone();
    other.tract = vec![("TRACT_CPU_AARCH64_KIND".into(), "a55".into())];
    assert!(
        other.install().is_err(),
        "conflicting TRACT_CPU_AARCH64_KIND"
    );

    // The RK3588 profile, pinned to a core every machine has: our last one.
    let core = *available_cores().unwrap().last().unwrap();
    let mut board = BoardProfile::by_name("rock-5b").unwrap();
    board.cores = vec![core];
    board.threads = THREADS;
    board.install().unwrap();
    let pool: Vec<_> = threads()
        .into_iter()
        .filter(|(name, _)| name.starts_with(POOL_THREAD))
        .collect();
    assert_eq!(pool.len(), THREADS, "{pool:?}");
    for (name, cpus) in &pool {
        assert_eq!(*cpus, core.to_string(), "{name}");
    }
    assert_eq!(available_cores().unwrap(), [core], "calling thread");

    if !slow_tests("installed_board_pins_its_pool_and_runs_the_network_on_it (network part)") {
        return;
    }
    let f = Fixture::seeded();
    let image = Image::open(f.image_path("left"), DEFAULT_MAX_PIXELS).unwrap();
    let (config, resize) = board.input_for(image.width(), image.height());
    assert_eq!(config.threads, 1, "the model uses the installed pool");
    let model = Model::from_path(f.model_path(), config).unwrap();
    let extract = ExtractConfig::reference()
        .with_threshold(f.manifest.detection_threshold)
        .with_resize(resize);
    let got = Extractor::new(model, extract)
        .unwrap()
        .extract(&image)
        .unwrap();
    let reference = f.i32("left/keypoints").data.len() / 2;
    assert_eq!(got.len(), reference, "parity keypoints on the pinned pool");
}
