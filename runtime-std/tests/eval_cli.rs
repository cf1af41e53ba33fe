//! `liftfeat eval hpatches` and `liftfeat eval pairs` end to end on tiny
//! sets written into a temporary folder from the committed demo images.
// Helpers outside #[test] functions fail the test by panicking, as tests do.
#![allow(clippy::unwrap_used, clippy::panic)]

use std::ffi::OsStr;
use std::path::{Path, PathBuf};

mod common;
use common::views::{demo, warp, Mat3};
use common::{check_ok, liftfeat};

fn scratch(name: &str) -> PathBuf {
    common::scratch("eval-cli", name)
}

fn write_h(path: &Path, h: &Mat3) {
    let text: String = h
        .iter()
        .map(|r| format!("{} {} {}\n", r[0], r[1], r[2]))
        .collect();
    std::fs::write(path, text).unwrap();
}

/// `i_chair`: images 2, 3 = image 1 with other gains (H = identity);
/// `v_chair`: images 2, 3 = image 1 under small known homographies.
fn tiny_hpatches(dir: &Path) {
    let base = demo("left");
    let id = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let views = [
        [[1.0, 0.0, 3.0], [0.0, 1.0, -2.0], [0.0, 0.0, 1.0]],
        [[0.97, -0.04, 6.0], [0.04, 0.97, 1.0], [1e-4, 0.0, 1.0]],
    ];
    for (name, hs, gains) in [
        ("i_chair", [id, id], [0.7, 1.25]),
        ("v_chair", views, [1.0, 1.0]),
    ] {
        let seq = dir.join(name);
        std::fs::create_dir_all(&seq).unwrap();
        base.save(seq.join("1.png")).unwrap();
        for (k, (h, gain)) in hs.iter().zip(gains).enumerate() {
            warp(&base, h, gain)
                .save(seq.join(format!("{}.png", k + 2)))
                .unwrap();
            write_h(&seq.join(format!("H_1_{}", k + 2)), h);
        }
    }
}

/// The JSON of a successful `--seeds` run whose table names `header` and
/// prints the range over the seeds.
fn seeded_report(
    out: &std::process::Output,
    header: &str,
    json: &Path,
    seeds: u64,
) -> serde_json::Value {
    let stdout = check_ok(out);
    assert!(
        stdout.contains(header) && stdout.contains("range over the seeds"),
        "{stdout}"
    );
    let report = read_json(json);
    assert_eq!(report["seeds"], seeds);
    report
}

/// Each `[t, mean]` of `means` lies inside the `[t, min, max]` of `ranges`.
fn assert_means_inside_ranges(means: &serde_json::Value, ranges: &serde_json::Value) {
    let (means, ranges) = (means.as_array().unwrap(), ranges.as_array().unwrap());
    assert_eq!(means.len(), ranges.len());
    for (mean, range) in means.iter().zip(ranges) {
        let m = mean[1].as_f64().unwrap();
        let (lo, hi) = (range[1].as_f64().unwrap(), range[2].as_f64().unwrap());
        assert!(lo <= m && m <= hi, "{mean} {range}");
    }
}

/// `liftfeat eval hpatches DIR` followed by `extra`.
fn eval_hpatches(dir: &Path, extra: &[&OsStr]) -> std::process::Output {
    let mut args: Vec<&OsStr> = vec!["eval".as_ref(), "hpatches".as_ref(), dir.as_os_str()];
    args.extend_from_slice(extra);
    liftfeat(&args)
}

#[test]
fn eval_hpatches_prints_the_table_and_writes_json_and_plot() {
    let dir = scratch("hpatches");
    tiny_hpatches(&dir);
    let (json, png) = (dir.join("r.json"), dir.join("r.png"));
    // The embedded (trained) model: an identity homography under a gain change
    // must be found to within 3 px.
    let extra = [
        "--json".as_ref(),
        json.as_os_str(),
        "--plot".as_ref(),
        png.as_os_str(),
    ];
    let stdout = check_ok(&eval_hpatches(&dir, &extra));
    assert!(
        stdout.contains("2 sequences, 4 pairs") && stdout.contains("MHA@3"),
        "{stdout}"
    );
    let report = read_json(&json);
    assert_eq!(report["pairs"].as_array().unwrap().len(), 4);
    assert_eq!(report["illumination"]["pairs"], 2);
    assert_eq!(report["illumination"]["mha"][0][1], 1.0, "{report}");
    assert_eq!(report["overall"]["curve"].as_array().unwrap().len(), 10);
    let matches = report["pairs"][0]["matches"].as_u64().unwrap();
    assert!(matches >= 20, "{report}");
    let plot = image::open(&png).unwrap();
    assert_eq!((plot.width(), plot.height()), (640, 480));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn eval_hpatches_reports_the_mha_over_sampler_seeds() {
    let dir = scratch("hpatches-seeds");
    tiny_hpatches(&dir);
    let json = dir.join("r.json");
    let extra = [
        "--json".as_ref(),
        json.as_os_str(),
        "--seeds".as_ref(),
        "8".as_ref(),
    ];
    let report = seeded_report(&eval_hpatches(&dir, &extra), "4 pairs, 8 seeds", &json, 8);
    let pairs = report["pairs"].as_array().unwrap();
    for pair in pairs {
        let errs = pair["seed_corner_errors"].as_array().unwrap();
        assert_eq!(errs.len(), 8, "{pair}");
        assert_eq!(errs[0], pair["corner_error"], "{pair}");
    }
    // The perspective pair's estimate moves with the sampler (2.3-3.9 px
    // over seeds 0-3 on x86_64): all-equal errors mean the seed is ignored.
    let varies = |p: &serde_json::Value| {
        let e = p["seed_corner_errors"].as_array().unwrap();
        e.iter().any(|v| *v != e[0])
    };
    assert!(pairs.iter().any(varies), "{report}");
    for split in ["illumination", "viewpoint", "overall"] {
        assert_means_inside_ranges(&report[split]["mha"], &report[split]["mha_range"]);
    }
    assert!(!eval_hpatches(&dir, &["--seeds=0".as_ref()])
        .status
        .success());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The worst corner error of the viewpoint pairs over every seed.
fn worst_viewpoint_error(report: &serde_json::Value) -> f64 {
    report["pairs"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|p| p["kind"] == "viewpoint")
        .flat_map(|p| p["seed_corner_errors"].as_array().unwrap().clone())
        .map(|e| e.as_f64().unwrap_or(f64::INFINITY))
        .fold(0.0, f64::max)
}

#[test]
fn eval_hpatches_align_sharpens_the_homographies() {
    let dir = scratch("hpatches-align");
    tiny_hpatches(&dir);
    let (plain, aligned) = (dir.join("plain.json"), dir.join("aligned.json"));
    let run = |json: &Path, align: bool| {
        let mut extra = vec![
            "--json".as_ref(),
            json.as_os_str(),
            "--seeds".as_ref(),
            "4".as_ref(),
        ];
        if align {
            extra.push("--align".as_ref());
        }
        check_ok(&eval_hpatches(&dir, &extra))
    };
    assert!(!run(&plain, false).contains("--align"));
    assert!(run(&aligned, true).contains("guided patch alignment (--align)"));
    let (plain, aligned) = (read_json(&plain), read_json(&aligned));
    assert_eq!(
        (plain["align"].clone(), aligned["align"].clone()),
        (false.into(), true.into())
    );
    let (before, after) = (
        worst_viewpoint_error(&plain),
        worst_viewpoint_error(&aligned),
    );
    eprintln!("worst viewpoint corner error: {before} px, aligned {after} px");
    // Measured on x86_64 with the shipped weights: 3.24 px -> 1.41 px.
    assert!(after < 2.0 && after < before / 2.0, "{before} -> {after}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `liftfeat eval pairs FILE` followed by `extra`.
fn eval_pairs(file: &Path, extra: &[&str]) -> std::process::Output {
    let mut args: Vec<&OsStr> = vec!["eval".as_ref(), "pairs".as_ref(), file.as_os_str()];
    args.extend(extra.iter().map(OsStr::new));
    liftfeat(&args)
}

fn read_json(path: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

/// A pairs file of the demo stereo pair (R = I, t along -x, any K shared by
/// both views) with the given EXIF rotation of image 0.
fn write_stereo_pairs(dir: &Path, rot0: u32) -> PathBuf {
    demo("left").save(dir.join("l.png")).unwrap();
    demo("right").save(dir.join("r.png")).unwrap();
    let k = "120 0 80 0 120 60 0 0 1";
    let t = "1 0 0 -0.075 0 1 0 0 0 0 1 0 0 0 0 1";
    let file = dir.join("pairs.txt");
    std::fs::write(
        &file,
        format!("# stereo\nl.png r.png {rot0} 0 {k} {k} {t}\n"),
    )
    .unwrap();
    file
}

/// A scratch folder `name` with the stereo pairs file (no rotation) and the
/// path for its JSON report: (folder, pairs file, JSON path).
fn stereo_set(name: &str) -> (PathBuf, PathBuf, PathBuf) {
    let dir = scratch(name);
    let file = write_stereo_pairs(&dir, 0);
    let json = dir.join("p.json");
    (dir, file, json)
}

#[test]
fn eval_pairs_runs_on_the_stereo_pair_and_refuses_rotations() {
    let (dir, file, json) = stereo_set("pairs");
    let json_arg = json.to_str().unwrap();
    let out = eval_pairs(
        &file,
        &[
            "--json",
            json_arg,
            "--max-side",
            "100",
            "--epipolar-px",
            "1.5",
        ],
    );
    let stdout = check_ok(&out);
    assert!(
        stdout.contains("1 pairs") && stdout.contains("AUC@20"),
        "{stdout}"
    );
    let report = read_json(&json);
    assert_eq!(report["pairs"].as_array().unwrap().len(), 1);
    assert_eq!(report["auc"].as_array().unwrap().len(), 3);
    assert_eq!(report["max_side"], 100);
    assert_eq!(report["epipolar_px"], 1.5);
    assert_eq!(report["scoring"], "msac");
    assert_eq!(report["seeds"], 1);
    let errs = report["pairs"][0]["seed_pose_errors"].as_array().unwrap();
    assert_eq!(errs.len(), 1);

    let out = eval_pairs(&file, &["--json", json_arg, "--min-side", "240"]);
    check_ok(&out);
    assert_eq!(read_json(&json)["min_side"], 240);
    let out = eval_pairs(&file, &["--min-side", "200", "--max-side", "100"]);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("--min-side 200 is above --max-side 100"),
        "{stderr}"
    );

    let out = eval_pairs(&file, &["--epipolar-px=0"]);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("positive number of pixels"), "{stderr}");

    let file = write_stereo_pairs(&dir, 1);
    let out = eval_pairs(&file, &[]);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("EXIF rotations"), "{stderr}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn eval_pairs_averages_the_auc_over_sampler_seeds() {
    let (dir, file, json) = stereo_set("pairs-seeds");
    // At 3 px this pair's pose depends on the sampler (22-59 degrees apart
    // between seeds 0-2 on x86_64). Over 8 seeds it varies on any platform,
    // so all-equal errors mean the seed does not reach the sampler.
    let json_arg = json.to_str().unwrap();
    let args = ["--json", json_arg, "--epipolar-px", "3", "--seeds", "8"];
    let report = seeded_report(&eval_pairs(&file, &args), "1 pairs, 8 seeds", &json, 8);
    let errs = report["pairs"][0]["seed_pose_errors"].as_array().unwrap();
    assert_eq!(errs.len(), 8);
    assert!(errs.iter().any(|e| *e != errs[0]), "{errs:?}");
    // Seed 0 is the single-seed field; the mean AUC lies inside its range.
    assert_eq!(errs[0], report["pairs"][0]["pose_error"]);
    assert_means_inside_ranges(&report["auc"], &report["auc_range"]);
    assert!(!eval_pairs(&file, &["--seeds=0"]).status.success());
    std::fs::remove_dir_all(&dir).unwrap();
}
