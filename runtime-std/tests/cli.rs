//! The `liftfeat` binary end to end on the seeded fixture model.
// Helpers outside #[test] functions fail the test by panicking, as tests do.
#![allow(clippy::unwrap_used, clippy::panic)]

use std::ffi::OsStr;
use std::path::{Path, PathBuf};

mod common;
use common::{data, liftfeat};

fn model() -> PathBuf {
    data().join("parity/seeded/liftfeat_seeded_128x160.onnx")
}

fn image(side: &str) -> PathBuf {
    data().join(format!("images/oakd_bedroom_chair_{side}_160x120.png"))
}

fn scratch(name: &str) -> PathBuf {
    common::scratch("cli", name)
}

/// `liftfeat match` of the fixture pair with `extra` arguments.
fn match_pair(extra: &[&OsStr]) -> std::process::Output {
    let (left, right) = (image("left"), image("right"));
    let mut args: Vec<&OsStr> = vec!["match".as_ref(), left.as_os_str(), right.as_os_str()];
    args.extend_from_slice(extra);
    liftfeat(&args)
}

#[test]
fn match_prints_a_summary_and_writes_picture_and_json() {
    let dir = scratch("match");
    let (png, json) = (dir.join("m.png"), dir.join("m.json"));
    let model = model();
    let out = match_pair(&[
        "--model".as_ref(),
        model.as_os_str(),
        "--top-k".as_ref(),
        "0".as_ref(),
        "--out".as_ref(),
        png.as_os_str(),
        "--json".as_ref(),
        json.as_os_str(),
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // The parity fixture: 395 and 398 keypoints, 208 mutual nearest neighbours.
    assert!(
        stdout.contains("395 keypoints") && stdout.contains("398 keypoints"),
        "{stdout}"
    );
    assert!(
        stdout.contains("208 matches") && stdout.contains("network"),
        "{stdout}"
    );
    let picture = image::open(&png).unwrap();
    assert_eq!((picture.width(), picture.height()), (320, 120));
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(report["matches"].as_array().unwrap().len(), 208);
    assert_eq!(report["a"]["keypoints"].as_array().unwrap().len(), 395);
    assert!(
        report.get("homography").is_none(),
        "not asked for: {report}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn extract_writes_an_npz_archive() {
    let dir = scratch("extract");
    let npz = dir.join("f.npz");
    let out = liftfeat(&[
        "extract".as_ref(),
        image("left").as_os_str(),
        "--model".as_ref(),
        model().as_os_str(),
        "--npz".as_ref(),
        npz.as_os_str(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let bytes = std::fs::read(&npz).unwrap();
    assert_eq!(&bytes[..4], b"PK\x03\x04", "zip archive");
    for name in [
        "keypoints.npy",
        "scores.npy",
        "descriptors.npy",
        "descriptors_i8.npy",
        "normals.npy",
    ] {
        assert!(
            bytes.windows(name.len()).any(|w| w == name.as_bytes()),
            "{name} missing"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `liftfeat match` of the fixture pair with the embedded model (the seeded
/// fixture model has a fixed input size) and `extra` flags: its JSON report.
fn match_json(name: &str, extra: &[&str]) -> serde_json::Value {
    let dir = scratch(name);
    let json = dir.join("m.json");
    let mut args: Vec<&OsStr> = vec!["--json".as_ref(), json.as_os_str()];
    args.extend(extra.iter().map(OsStr::new));
    let out = match_pair(&args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    report
}

#[test]
fn min_side_runs_small_images_upscaled_and_reports_original_pixels() {
    const WIDTH: f64 = 160.0;
    const HEIGHT: f64 = 120.0;
    let native = match_json("min-side-native", &["--top-k", "0"]);
    // 160 x 120 is already at least 100 px: unchanged.
    let large_enough = match_json("min-side-noop", &["--top-k", "0", "--min-side", "100"]);
    assert_eq!(native["a"], large_enough["a"]);
    // Twice the size: a network pixel maps to x / 2 - 0.25 in the original.
    let up = match_json("min-side-up", &["--top-k", "0", "--min-side", "320"]);
    let kps = up["a"]["keypoints"].as_array().unwrap();
    assert!(kps.len() > native["a"]["keypoints"].as_array().unwrap().len());
    for k in kps {
        let (x, y) = (k[0].as_f64().unwrap(), k[1].as_f64().unwrap());
        assert!(
            (-0.5..WIDTH).contains(&x) && (-0.5..HEIGHT).contains(&y),
            "{k}"
        );
        let frac = (x + 0.25).rem_euclid(0.5);
        assert!(
            frac.abs() < 1e-4 || (frac - 0.5).abs() < 1e-4,
            "not a half-pixel step: {k}"
        );
    }
}

#[test]
fn min_side_above_the_pixel_limit_is_refused() {
    let out = match_pair(&["--min-side".as_ref(), "16384".as_ref()]);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("--min-side 16384 would scale 160x120") && stderr.contains("--max-pixels"),
        "{stderr}"
    );
    let out = match_pair(&["--min-side".as_ref(), "0".as_ref()]);
    assert!(!out.status.success());
}

#[test]
fn errors_are_reported_on_stderr_with_a_failure_status() {
    let out = liftfeat(&[
        "match".as_ref(),
        "/nonexistent/a.png".as_ref(),
        image("right").as_os_str(),
    ]);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("cannot read image /nonexistent/a.png"),
        "{stderr}"
    );
}

#[test]
fn bench_reports_median_stage_timings() {
    let out = liftfeat(&[
        "bench".as_ref(),
        "--size".as_ref(),
        "160x120".as_ref(),
        "--iters".as_ref(),
        "1".as_ref(),
        "--model".as_ref(),
        model().as_os_str(),
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for stage in ["preprocess", "network", "decode", "sampling", "matching"] {
        assert!(stdout.contains(stage), "{stage} missing: {stdout}");
    }
}

/// Runs `liftfeat ARGS` and returns (success, stdout, stderr).
fn run(args: &[&str]) -> (bool, String, String) {
    let args: Vec<&std::ffi::OsStr> = args.iter().map(|a| a.as_ref()).collect();
    let out = liftfeat(&args);
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn without_a_board_the_host_cpu_settings_are_installed_below_the_environment() {
    let model = model();
    let args = [
        "bench",
        "--size",
        "160x120",
        "--iters",
        "1",
        "--model",
        model.to_str().unwrap(),
    ];
    let expected = liftfeat::HostCpu::detect()
        .map(|cpu| cpu.tract_settings())
        .unwrap_or_default();
    let env_set = std::env::var_os("TRACT_CPU_ISA").is_some();
    let (ok, stdout, stderr) = run(&args);
    assert!(ok, "{stdout}{stderr}");
    for (knob, value) in &expected {
        let line = format!("host CPU: tract {knob}={value}");
        assert_eq!(stderr.contains(&line), !env_set, "{stderr}");
    }
    if expected.is_empty() {
        assert!(!stderr.contains("host CPU"), "{stderr}");
    }
    // A TRACT_CPU_ISA variable wins: nothing is installed or printed. (Only
    // natively: removing a feature is safe on every CPU.)
    if std::env::var_os("LIFTFEAT_CLI_RUNNER").is_none() {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_liftfeat"))
            .args(args)
            .env("TRACT_CPU_ISA", "-avx512f")
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{stderr}");
        assert!(!stderr.contains("host CPU"), "{stderr}");
    }
}

#[test]
fn board_sets_threads_and_top_k_and_flags_override_it() {
    let model = model();
    let model = model.to_str().unwrap();
    let bench = |extra: &[&str]| {
        let mut args = vec![
            "bench", "--size", "160x120", "--iters", "1", "--model", model,
        ];
        args.extend_from_slice(extra);
        run(&args)
    };
    // The Pi 4 profile: 4 threads, top-k 1024 (the fixture has fewer keypoints).
    let (ok, stdout, stderr) = bench(&["--board", "raspberry-pi-4"]);
    assert!(ok, "{stdout}{stderr}");
    assert!(stdout.contains("4 thread(s)"), "{stdout}");
    assert!(
        stderr.contains("board raspberry-pi-4") && stderr.contains("top-k 1024"),
        "{stderr}"
    );
    assert!(stderr.contains("TRACT_CPU_AARCH64_KIND=a72"), "{stderr}");
    // Explicit flags win over the profile.
    let (ok, stdout, stderr) = bench(&[
        "--board",
        "raspberry-pi-4",
        "--threads",
        "2",
        "--top-k",
        "50",
    ]);
    assert!(ok, "{stdout}{stderr}");
    assert!(
        stdout.contains("2 thread(s)") && stdout.contains(": 50 + 50 keypoints"),
        "{stdout}"
    );
    assert!(stderr.contains("top-k 50"), "{stderr}");
}

#[test]
fn match_with_a_board_runs_and_honours_the_top_k_flag() {
    let model = model();
    let (a, b) = (image("left"), image("right"));
    let args = [
        "match",
        a.to_str().unwrap(),
        b.to_str().unwrap(),
        "--model",
        model.to_str().unwrap(),
        "--board",
        "jetson-orin-nano",
        "--threads",
        "1",
        "--top-k",
        "100",
    ];
    let (ok, stdout, stderr) = run(&args);
    assert!(ok, "{stdout}{stderr}");
    assert!(
        stdout.contains("kept 100 of") && stdout.contains("matches"),
        "{stdout}"
    );
}

#[test]
fn unknown_board_or_unavailable_cores_fail_with_the_reason() {
    let (ok, _, stderr) = run(&["bench", "--board", "raspberry-pi-3"]);
    assert!(!ok);
    assert!(
        stderr.contains("unknown board `raspberry-pi-3`"),
        "{stderr}"
    );
    assert!(
        stderr.contains("rock-5b") && stderr.contains("jetson-xavier-nx"),
        "{stderr}"
    );
    // No machine running these tests has a core 1000 free for us.
    let (ok, _, stderr) = run(&["bench", "--board", "rock-5b", "--cores", "1000"]);
    assert!(!ok);
    assert!(stderr.contains("core 1000 is not available"), "{stderr}");
    let (ok, _, stderr) = run(&["bench", "--cores", "0"]);
    assert!(!ok, "--cores needs --board");
    assert!(stderr.contains("--board"), "{stderr}");
}

#[test]
fn compiled_model_matches_as_its_onnx_and_refuses_another_size() {
    let dir = scratch("compile");
    let compiled = dir.join("m.lfc");
    let (ok, stdout, stderr) = run(&[
        "compile",
        "--size",
        "160x120",
        "--model",
        model().to_str().unwrap(),
        "--out",
        compiled.to_str().unwrap(),
    ]);
    assert!(ok, "{stdout}{stderr}");
    assert!(stdout.contains("input 160x128"), "{stdout}");
    let (l, r) = (image("left"), image("right"));
    let paths = [l.to_str().unwrap(), r.to_str().unwrap()];
    let (ok, stdout, stderr) = run(&[
        "match",
        paths[0],
        paths[1],
        "--model",
        compiled.to_str().unwrap(),
        "--top-k",
        "0",
    ]);
    assert!(ok, "{stdout}{stderr}");
    // The same counts as the ONNX in match_prints_a_summary_and_writes_picture_and_json.
    assert!(
        stdout.contains("395 keypoints") && stdout.contains("208 matches"),
        "{stdout}"
    );
    let (ok, _, stderr) = run(&[
        "bench",
        "--size",
        "320x240",
        "--iters",
        "1",
        "--model",
        compiled.to_str().unwrap(),
    ]);
    assert!(!ok);
    assert!(
        stderr.contains("compiled model") && stderr.contains("160x128"),
        "{stderr}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The `stem N` line of a compiled model's header.
fn stem_section(path: &std::path::Path) -> usize {
    let bytes = std::fs::read(path).unwrap();
    let text = String::from_utf8_lossy(&bytes[..bytes.len().min(1024)]).into_owned();
    text.lines()
        .find_map(|l| l.strip_prefix("stem "))
        .unwrap_or_else(|| panic!("no stem line in {text}"))
        .parse()
        .unwrap()
}

#[test]
fn compile_keeps_the_stem_in_the_graph_with_no_native_stem() {
    let dir = scratch("compile-stem");
    let [with, without] = [dir.join("with.lfc"), dir.join("without.lfc")];
    for (out, flags) in [(&with, &[][..]), (&without, &["--no-native-stem"][..])] {
        let mut argv = vec!["compile", "--size", "160x120", "--model"];
        let model = model();
        argv.push(model.to_str().unwrap());
        argv.extend(["--out", out.to_str().unwrap()]);
        argv.extend(flags);
        let (ok, stdout, stderr) = run(&argv);
        assert!(ok, "{stdout}{stderr}");
    }
    assert!(stem_section(&with) > 0);
    assert_eq!(stem_section(&without), 0);
    // Both run, to the same matches as the ONNX.
    let (l, r) = (image("left"), image("right"));
    for compiled in [&with, &without] {
        let (ok, stdout, stderr) = run(&[
            "match",
            l.to_str().unwrap(),
            r.to_str().unwrap(),
            "--model",
            compiled.to_str().unwrap(),
            "--top-k",
            "0",
        ]);
        assert!(ok, "{stdout}{stderr}");
        assert!(stdout.contains("208 matches"), "{stdout}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Mean distance of the image corners under `h` and under `truth`.
fn corner_error(h: &serde_json::Value, truth: &common::views::Mat3, w: f64, ht: f64) -> f64 {
    let at = |m: &dyn Fn(usize, usize) -> f64, x: f64, y: f64| {
        let v: Vec<f64> = (0..3)
            .map(|r| m(r, 0) * x + m(r, 1) * y + m(r, 2))
            .collect();
        [v[0] / v[2], v[1] / v[2]]
    };
    let est = |r: usize, c: usize| h[r][c].as_f64().unwrap();
    let gt = |r: usize, c: usize| truth[r][c];
    let corners = [(0.0, 0.0), (w, 0.0), (w, ht), (0.0, ht)];
    corners
        .iter()
        .map(|&(x, y)| {
            let (a, b) = (at(&est, x, y), at(&gt, x, y));
            ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
        })
        .sum::<f64>()
        / corners.len() as f64
}

/// `liftfeat match A B --homography --json J` plus `extra`, with the
/// embedded (trained) model; the JSON.
fn match_homography(
    a: &std::path::Path,
    b: &std::path::Path,
    json: &std::path::Path,
    extra: &[&str],
) -> (String, serde_json::Value) {
    let mut args: Vec<&std::ffi::OsStr> = vec![
        "match".as_ref(),
        a.as_os_str(),
        b.as_os_str(),
        "--homography".as_ref(),
        "--json".as_ref(),
        json.as_os_str(),
    ];
    args.extend(extra.iter().map(std::ffi::OsStr::new));
    let stdout = common::check_ok(&liftfeat(&args));
    (
        stdout,
        serde_json::from_slice(&std::fs::read(json).unwrap()).unwrap(),
    )
}

#[test]
fn match_homography_align_sharpens_a_known_warp() {
    let dir = scratch("match-homography");
    let truth = [[0.97, -0.04, 6.0], [0.04, 0.97, 1.0], [1e-4, 0.0, 1.0]];
    let base = common::views::demo("left");
    let (a, b) = (dir.join("a.png"), dir.join("b.png"));
    base.save(&a).unwrap();
    common::views::warp(&base, &truth, 1.0).save(&b).unwrap();
    let (w, ht) = (f64::from(base.width()), f64::from(base.height()));

    let (plain_out, plain) = match_homography(&a, &b, &dir.join("plain.json"), &[]);
    let (aligned_out, aligned) = match_homography(&a, &b, &dir.join("aligned.json"), &["--align"]);
    assert!(plain_out.contains("matches are inliers"), "{plain_out}");
    assert!(
        aligned_out.contains("refined by guided patch alignment"),
        "{aligned_out}"
    );
    let (hp, ha) = (&plain["homography"], &aligned["homography"]);
    assert_eq!(
        (hp["aligned"].clone(), ha["aligned"].clone()),
        (false.into(), true.into())
    );
    assert_eq!(hp["reliable"], true, "{hp}");
    let matches = plain["matches"].as_array().unwrap().len();
    assert_eq!(hp["inliers"].as_array().unwrap().len(), matches);
    let (before, after) = (
        corner_error(&hp["h"], &truth, w, ht),
        corner_error(&ha["h"], &truth, w, ht),
    );
    eprintln!("corner error: {before} px, aligned {after} px");
    assert!(before < 8.0, "{before}");
    // Measured on x86_64 with the shipped weights and sub-pixel keypoints:
    // 1.21 px -> 0.73 px (whole-pixel keypoints: 3.24 -> 1.30). The 160 x 120
    // view keeps about 40 inliers in one part of the image, so the corners
    // extrapolate.
    assert!(after < 1.0 && after < 0.8 * before, "{before} -> {after}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn match_homography_without_matches_is_reported_not_fatal() {
    let dir = scratch("match-homography-flat");
    let flat = image::GrayImage::from_pixel(160, 120, image::Luma([128]));
    let a = dir.join("flat.png");
    flat.save(&a).unwrap();
    let json = dir.join("m.json");
    let (stdout, report) = match_homography(&a, &a, &json, &["--align"]);
    assert!(stdout.contains("homography: not estimated"), "{stdout}");
    let h = &report["homography"];
    assert!(
        h["h"].is_null() && h["aligned"] == false && h["note"].is_string(),
        "{h}"
    );
    assert_eq!(report["matches"].as_array().unwrap().len(), 0);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn match_align_needs_homography() {
    let out = liftfeat(&[
        "match".as_ref(),
        image("left").as_os_str(),
        image("right").as_os_str(),
        "--align".as_ref(),
    ]);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("--homography"), "{stderr}");
}

#[test]
fn bench_json_says_which_parts_ran_natively() {
    let seeded = model();
    let bench = |model: Option<&Path>, extra: &[&str]| -> serde_json::Value {
        let mut args: Vec<&OsStr> = ["bench", "--size", "160x120", "--iters", "1", "--json"]
            .map(OsStr::new)
            .to_vec();
        if let Some(m) = model {
            args.extend([OsStr::new("--model"), m.as_os_str()]);
        }
        args.extend(extra.iter().map(OsStr::new));
        let out = liftfeat(&args);
        let (stdout, stderr) = (
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr),
        );
        assert!(out.status.success(), "{stdout}{stderr}");
        serde_json::from_str(stdout.trim()).unwrap()
    };
    // The default model: every part has kernels on the same CPUs, for this
    // size.
    let native = bench(None, &[]);
    for part in [
        "native_fusion",
        "native_normals",
        "native_heads",
        "native_lifting",
    ] {
        assert_eq!(native[part], native["native_stem"], "{part}: {native}");
    }
    // Every part native: tract ran none of the network.
    let parts = &native["network_parts_ms"];
    let natives = ["stem", "fusion", "normal_head", "heads", "lifting"];
    if native["native_stem"] == true {
        assert_eq!(parts["tract"], 0.0, "{parts}");
        assert!(
            natives.iter().all(|p| parts[p].as_f64().unwrap() > 0.0),
            "{parts}"
        );
    }
    let fusion_in_tract = bench(None, &["--no-native-fusion"]);
    assert_eq!(fusion_in_tract["native_fusion"], false);
    assert_eq!(fusion_in_tract["native_lifting"], native["native_lifting"]);
    let lifting_in_tract = bench(None, &["--no-native-lifting"]);
    assert_eq!(lifting_in_tract["native_lifting"], false);
    assert_eq!(lifting_in_tract["native_heads"], native["native_heads"]);
    // PyTorch's own export fixes its size in the lifting's reshapes: that
    // part is left to tract, the others are not.
    let plain = bench(Some(&seeded), &[]);
    assert_eq!(plain["native_lifting"], false, "{plain}");
    assert_eq!(plain["native_heads"], native["native_heads"]);
    let normals_only = bench(Some(&seeded), &["--no-native-heads"]);
    assert_eq!(normals_only["native_heads"], false);
    assert_eq!(normals_only["native_normals"], native["native_normals"]);
    let stem_only = bench(Some(&seeded), &["--no-native-normals"]);
    assert_eq!(stem_only["native_normals"], false);
    assert_eq!(stem_only["native_heads"], false);
    assert_eq!(stem_only["native_stem"], native["native_stem"]);
    let tract = bench(Some(&seeded), &["--no-native-stem", "--no-native-normals"]);
    assert_eq!(tract["native_normals"], false);
    assert_eq!(tract["native_stem"], false);
    let parts = &tract["network_parts_ms"];
    assert!(parts["tract"].as_f64().unwrap() > 0.0, "{parts}");
    assert!(natives.iter().all(|p| parts[p] == 0.0), "{parts}");
}
