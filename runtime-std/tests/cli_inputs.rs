//! The `liftfeat` binary on inputs a new user gives it: absurd thread
//! counts and sizes, truncated files, large photos, unrelated pairs, bad
//! flag values, missing output folders, picture formats, PyTorch
//! checkpoints, flags of another subcommand and undecodable VO frames.
// Helpers outside #[test] functions fail the test by panicking, as tests do.
#![allow(clippy::unwrap_used, clippy::panic)]

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

mod common;
use common::{data, liftfeat};

/// A run that must end quickly: a hang would have been killed after a
/// minute, and refusals come before any work.
const QUICK: Duration = Duration::from_secs(30);
/// Bytes kept of the truncated JPEG.
const TRUNCATED_JPEG_BYTES: usize = 1000;

fn model() -> PathBuf {
    data().join("parity/seeded/liftfeat_seeded_128x160.onnx")
}

fn image(side: &str) -> PathBuf {
    data().join(format!("images/oakd_bedroom_chair_{side}_160x120.png"))
}

fn scratch(name: &str) -> PathBuf {
    common::scratch("cli-inputs", name)
}

/// Runs `liftfeat ARGS`: (exit status 0, stdout, stderr, wall time).
fn run(args: &[&OsStr]) -> (bool, String, String, Duration) {
    let t = Instant::now();
    let out = liftfeat(args);
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
        t.elapsed(),
    )
}

/// `run` of plain string arguments.
fn run_str(args: &[&str]) -> (bool, String, String, Duration) {
    let args: Vec<&OsStr> = args.iter().map(OsStr::new).collect();
    run(&args)
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Deterministic noise (xorshift32), unrelated to any photo.
fn noise(width: u32, height: u32) -> image::GrayImage {
    let mut state = 0x2545_f491_u32;
    image::GrayImage::from_fn(width, height, |_, _| {
        state ^= state << 13;
        state ^= state >> 17;
        state ^= state << 5;
        image::Luma([(state >> 24) as u8])
    })
}

#[test]
fn threads_above_the_cores_are_clamped_with_a_note() {
    let (ok, stdout, stderr, took) = run_str(&[
        "extract",
        s(&image("left")),
        "--model",
        s(&model()),
        "--threads",
        "99999",
    ]);
    assert!(ok, "{stdout}{stderr}");
    assert!(
        stderr.contains("note: --threads 99999 is more than the") && stderr.contains("using"),
        "{stderr}"
    );
    assert!(stdout.contains("keypoints"), "{stdout}");
    assert!(took < QUICK, "{took:?}");
}

#[test]
fn bench_refuses_a_huge_size_before_building_the_image() {
    let (ok, _, stderr, took) = run_str(&["bench", "--size", "100000x100000", "--iters", "1"]);
    assert!(!ok);
    assert!(
        stderr.contains("--size 100000x100000 is above the limit of")
            && stderr.contains("raise --max-pixels"),
        "{stderr}"
    );
    assert!(took < QUICK, "{took:?}");
}

#[test]
fn compile_refuses_a_huge_size_and_detection_flags() {
    let dir = scratch("compile");
    let out = dir.join("m.nnef");
    let (ok, _, stderr, took) = run_str(&["compile", "--size", "100000x100000", "--out", s(&out)]);
    assert!(!ok);
    assert!(
        stderr.contains("--size 100000x100000 is above the limit of"),
        "{stderr}"
    );
    assert!(took < QUICK, "{took:?}");
    for flag in [
        ["--top-k", "5"],
        ["--threshold", "0.9"],
        ["--min-side", "5000"],
    ] {
        let (ok, _, stderr, _) = run_str(&[
            "compile",
            "--size",
            "160x128",
            "--out",
            s(&out),
            flag[0],
            flag[1],
        ]);
        assert!(!ok, "{flag:?} accepted");
        assert!(
            stderr.contains(&format!("unexpected argument '{}'", flag[0])),
            "{stderr}"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The left fixture as JPEG bytes.
fn fixture_jpeg() -> Vec<u8> {
    let img = image::open(image("left")).unwrap();
    let mut bytes = Vec::new();
    img.write_to(
        &mut std::io::Cursor::new(&mut bytes),
        image::ImageFormat::Jpeg,
    )
    .unwrap();
    bytes
}

#[test]
fn a_truncated_jpeg_is_an_error() {
    let dir = scratch("jpeg");
    let bytes = fixture_jpeg();
    assert!(bytes.len() > TRUNCATED_JPEG_BYTES, "{}", bytes.len());
    let (whole, cut) = (dir.join("whole.jpg"), dir.join("cut.jpg"));
    std::fs::write(&whole, &bytes).unwrap();
    std::fs::write(&cut, &bytes[..TRUNCATED_JPEG_BYTES]).unwrap();
    let (ok, stdout, stderr, _) = run_str(&["extract", s(&whole), "--model", s(&model())]);
    assert!(ok, "the whole file: {stdout}{stderr}");
    for args in [
        vec!["extract", s(&cut), "--model", s(&model())],
        vec!["match", s(&cut), s(&image("right")), "--model", s(&model())],
    ] {
        let (ok, stdout, stderr, _) = run_str(&args);
        assert!(!ok, "{stdout}");
        assert!(
            stderr.contains("cut.jpg") && stderr.contains("end-of-image marker (FF D9)"),
            "{stderr}"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_truncated_png_is_an_error() {
    let dir = scratch("png");
    let bytes = std::fs::read(image("left")).unwrap();
    // Half the file (inside the image data), and all but the IEND chunk.
    for (name, keep) in [
        ("half.png", bytes.len() / 2),
        ("no-iend.png", bytes.len() - 12),
    ] {
        let path = dir.join(name);
        std::fs::write(&path, &bytes[..keep]).unwrap();
        let (ok, stdout, stderr, _) = run_str(&["extract", s(&path), "--model", s(&model())]);
        assert!(!ok, "{name}: {stdout}");
        assert!(
            stderr.contains(name) && stderr.contains("IEND chunk"),
            "{name}: {stderr}"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Writes a binary PGM of `width x height`: the left fixture, scaled up by
/// nearest neighbour (fast to write and to decode).
fn large_pgm(path: &Path, width: u32, height: u32) {
    let base = image::open(image("left")).unwrap().to_luma8();
    let (bw, bh) = base.dimensions();
    let mut bytes = format!("P5\n{width} {height}\n255\n").into_bytes();
    bytes.reserve((width * height) as usize);
    for y in 0..height {
        let row = base.rows().nth((y * bh / height) as usize).unwrap();
        let row: Vec<u8> = row.map(|p| p.0[0]).collect();
        bytes.extend((0..width).map(|x| row[(x * bw / width) as usize]));
    }
    std::fs::write(path, bytes).unwrap();
}

#[test]
fn a_photo_above_16_megapixels_is_accepted_and_scaled_down() {
    const WIDTH: u32 = 5200;
    const HEIGHT: u32 = 3300;
    let dir = scratch("large");
    let (pgm, json) = (dir.join("large.pgm"), dir.join("f.json"));
    large_pgm(&pgm, WIDTH, HEIGHT);
    // A small --max-side keeps the debug-build network fast; the default
    // (1600) takes the same path.
    let (ok, stdout, stderr, _) =
        run_str(&["extract", s(&pgm), "--max-side", "320", "--json", s(&json)]);
    assert!(ok, "{stdout}{stderr}");
    assert!(
        stdout.contains("(run at 320x203, reported in original pixels)"),
        "{stdout}"
    );
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(report["width"], WIDTH);
    let kps = report["keypoints"].as_array().unwrap();
    assert!(!kps.is_empty());
    let max_x = kps
        .iter()
        .map(|k| k[0].as_f64().unwrap())
        .fold(0.0, f64::max);
    assert!(
        max_x > f64::from(WIDTH) / 2.0 && max_x < f64::from(WIDTH),
        "{max_x}"
    );
    // The decoding limit still holds, and says which flag raises it.
    let (ok, _, stderr, _) = run_str(&["extract", s(&pgm), "--max-pixels", "1000000"]);
    assert!(!ok);
    assert!(
        stderr.contains("is 5200x3300, more than --max-pixels 1000000"),
        "{stderr}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn noise_against_a_photo_gives_an_unreliable_homography_with_status_0() {
    let dir = scratch("noise");
    let (a, json) = (dir.join("noise.png"), dir.join("m.json"));
    noise(160, 120).save(&a).unwrap();
    let (ok, stdout, stderr, _) = run_str(&[
        "match",
        s(&a),
        s(&image("left")),
        "--homography",
        "--json",
        s(&json),
    ]);
    assert!(ok, "{stdout}{stderr}");
    assert!(stdout.contains("unreliable homography"), "{stdout}");
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let h = &report["homography"];
    assert_eq!(h["reliable"], false, "{h}");
    assert!(
        h["note"]
            .as_str()
            .unwrap()
            .contains("unreliable homography"),
        "{h}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn ratio_and_min_similarity_filter_the_matches() {
    let (left, right) = (image("left"), image("right"));
    let count = |extra: &[&str]| -> usize {
        let mut args = vec!["match", s(&left), s(&right)];
        args.extend_from_slice(extra);
        let (ok, stdout, stderr, _) = run_str(&args);
        assert!(ok, "{stdout}{stderr}");
        let before = stdout.split(" matches").next().unwrap();
        before.rsplit(' ').next().unwrap().parse().unwrap()
    };
    let plain = count(&[]);
    assert!(plain > 0);
    assert!(count(&["--ratio", "0.8"]) < plain);
    assert!(count(&["--min-similarity", "0.9"]) < plain);
    assert_eq!(count(&["--ratio", "1"]), plain);
    for (flag, value, range) in [
        ("--ratio", "NaN", "(0, 1]"),
        ("--ratio", "0", "(0, 1]"),
        ("--min-similarity", "2", "[-1, 1]"),
    ] {
        let (ok, _, stderr, _) =
            run_str(&["match", s(&image("left")), s(&image("right")), flag, value]);
        assert!(!ok);
        assert!(stderr.contains(flag) && stderr.contains(range), "{stderr}");
    }
}

#[test]
fn bad_threshold_and_pixel_limit_name_the_flag() {
    for (flag, value, words) in [
        ("--threshold", "NaN", "[0, 1)"),
        ("--threshold", "1.5", "[0, 1)"),
        ("--max-pixels", "0", "at least 1"),
    ] {
        let (ok, _, stderr, took) = run_str(&["extract", s(&image("left")), flag, value]);
        assert!(!ok);
        assert!(
            stderr.contains(flag) && stderr.contains(words) && !stderr.contains("Config::"),
            "{stderr}"
        );
        assert!(took < QUICK, "{took:?}");
    }
}

#[test]
fn output_in_a_missing_folder_is_refused_before_the_work() {
    let missing = Path::new("/nonexistent-liftfeat-folder");
    let (left, right) = (image("left"), image("right"));
    for (args, flag) in [
        (vec!["--out", "/nonexistent-liftfeat-folder/m.png"], "--out"),
        (
            vec!["--json", "/nonexistent-liftfeat-folder/m.json"],
            "--json",
        ),
    ] {
        let mut all = vec!["match", s(&left), s(&right)];
        all.extend_from_slice(&args);
        let (ok, stdout, stderr, _) = run_str(&all);
        assert!(!ok);
        // No summary: nothing was extracted.
        assert!(stdout.is_empty(), "{stdout}");
        assert!(
            stderr.contains(flag)
                && stderr.contains(&format!("the folder {} does not exist", missing.display())),
            "{stderr}"
        );
    }
    let (ok, stdout, stderr, _) = run_str(&[
        "extract",
        s(&image("left")),
        "--npz",
        "/nonexistent-liftfeat-folder/f.npz",
    ]);
    assert!(!ok && stdout.is_empty());
    assert!(stderr.contains("--npz"), "{stderr}");
}

#[test]
fn the_picture_format_follows_the_extension() {
    let dir = scratch("picture-format");
    let (jpg, png, gif) = (dir.join("m.jpg"), dir.join("m.png"), dir.join("m.gif"));
    for path in [&jpg, &png] {
        let (ok, stdout, stderr, _) = run_str(&[
            "match",
            s(&image("left")),
            s(&image("right")),
            "--out",
            s(path),
        ]);
        assert!(ok, "{stdout}{stderr}");
    }
    assert_eq!(&std::fs::read(&jpg).unwrap()[..2], &[0xFF, 0xD8]);
    assert_eq!(&std::fs::read(&png).unwrap()[..4], b"\x89PNG");
    let (ok, stdout, stderr, _) = run_str(&[
        "match",
        s(&image("left")),
        s(&image("right")),
        "--out",
        s(&gif),
    ]);
    assert!(!ok && stdout.is_empty());
    assert!(stderr.contains(".png, .jpg, .jpeg"), "{stderr}");
    assert!(!gif.exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_pytorch_checkpoint_gets_the_export_command() {
    let dir = scratch("pth");
    let (zip, pickle) = (dir.join("LiftFeat.pth"), dir.join("old.pth"));
    std::fs::write(&zip, b"PK\x03\x04archive/data.pkl").unwrap();
    std::fs::write(&pickle, [0x80, 0x02, b'}', b'q']).unwrap();
    for path in [&zip, &pickle] {
        let (ok, _, stderr, _) = run_str(&["extract", s(&image("left")), "--model", s(path)]);
        assert!(!ok);
        assert!(
            stderr.contains("PyTorch checkpoint")
                && stderr.contains("python -m tools.liftfeat.export --checkpoint")
                && !stderr.contains("Protobuf"),
            "{stderr}"
        );
        assert_eq!(
            stderr
                .trim()
                .lines()
                .filter(|l| l.starts_with("error"))
                .count(),
            1
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Counts pixels of the picture near `rgb`.
fn count_color(picture: &image::RgbImage, rgb: [u8; 3]) -> usize {
    picture.pixels().filter(|p| p.0 == rgb).count()
}

#[test]
fn the_match_picture_colours_inliers_and_outliers_and_thins_the_lines() {
    const INLIER: [u8; 3] = [0, 230, 0];
    const OUTLIER: [u8; 3] = [230, 0, 0];
    let dir = scratch("picture");
    let (plain, geo, few) = (
        dir.join("plain.png"),
        dir.join("geo.png"),
        dir.join("few.png"),
    );
    let (left, right) = (image("left"), image("right"));
    let pair = [s(&left), s(&right)];
    for (path, extra) in [
        (&plain, vec![]),
        (&geo, vec!["--homography"]),
        (&few, vec!["--homography", "--max-lines", "3"]),
    ] {
        let mut args = vec!["match", pair[0], pair[1], "--out", s(path)];
        args.extend_from_slice(&extra);
        let (ok, stdout, stderr, _) = run_str(&args);
        assert!(ok, "{stdout}{stderr}");
    }
    let read = |p: &Path| image::open(p).unwrap().to_rgb8();
    let (plain, geo, few) = (read(&plain), read(&geo), read(&few));
    assert_eq!(
        count_color(&plain, INLIER) + count_color(&plain, OUTLIER),
        0
    );
    assert!(count_color(&geo, INLIER) > 0 && count_color(&geo, OUTLIER) > 0);
    assert!(
        count_color(&few, INLIER) + count_color(&few, OUTLIER)
            < count_color(&geo, INLIER) + count_color(&geo, OUTLIER)
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn vo_skips_an_undecodable_frame_and_reports_it() {
    let dir = scratch("vo-skip");
    let base = image::open(image("left")).unwrap().to_luma8();
    let (w, h) = base.dimensions();
    let mut poses = String::new();
    for i in 0..4u32 {
        let shift = 2 * i;
        let frame =
            image::GrayImage::from_fn(w, h, |x, y| *base.get_pixel((x + shift).min(w - 1), y));
        frame.save(dir.join(format!("{i:06}.png"))).unwrap();
        poses += &format!("1 0 0 {} 0 1 0 0 0 0 1 0\n", 0.1 * f64::from(i));
    }
    let bad = dir.join("000002.png");
    let bytes = std::fs::read(&bad).unwrap();
    std::fs::write(&bad, &bytes[..bytes.len() / 2]).unwrap();
    std::fs::write(dir.join("poses.txt"), poses).unwrap();
    std::fs::write(dir.join("intrinsics.txt"), "120 120 80 60\n").unwrap();
    let json = dir.join("t.json");
    let gt = dir.join("poses.txt");
    let (ok, stdout, stderr, _) = run_str(&["vo", s(&dir), "--gt", s(&gt), "--json", s(&json)]);
    assert!(ok, "{stdout}{stderr}");
    assert!(
        stderr.contains("skipping frame") && stderr.contains("000002.png"),
        "{stderr}"
    );
    assert!(
        stdout.contains("3 frames 160x120") && stdout.contains("1 frame(s) skipped"),
        "{stdout}"
    );
    assert!(stdout.contains("ATE RMSE"), "{stdout}");
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(report["frames"].as_array().unwrap().len(), 3);
    let skipped = report["skipped"].as_array().unwrap();
    assert_eq!(skipped.len(), 1);
    assert!(skipped[0]["frame"]
        .as_str()
        .unwrap()
        .ends_with("000002.png"));
    assert!(skipped[0]["reason"].as_str().unwrap().contains("IEND"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_piped_extraction_prints_no_progress_line() {
    let (ok, stdout, stderr, _) = run_str(&["extract", s(&image("left")), "--model", s(&model())]);
    assert!(ok, "{stdout}{stderr}");
    assert!(!stderr.contains("extracting"), "{stderr}");
}
