//! `liftfeat extract DIR|FILES... --out-dir D`: one output per image, the
//! same bytes as a single extraction, bad files reported and skipped.
// Helpers outside #[test] functions fail the test by panicking, as tests do.
#![allow(clippy::unwrap_used)]

mod common;

use std::ffi::OsStr;
use std::path::{Path, PathBuf};

use common::{check_ok, liftfeat, scratch, slow_tests};

/// Scratch folder of this suite.
fn dir(name: &str) -> PathBuf {
    scratch("extract-batch", name)
}

/// A rendered frame of the test data.
fn frame(i: usize) -> PathBuf {
    common::data().join(format!("vo/rendered/{i:06}.png"))
}

/// Copies `from` to `to`, creating `to`'s folder.
fn copy(from: &Path, to: &Path) {
    std::fs::create_dir_all(to.parent().unwrap()).unwrap();
    std::fs::copy(from, to).unwrap();
}

/// Runs `liftfeat` on string arguments.
fn run(args: &[&OsStr]) -> (bool, String, String) {
    let out = liftfeat(args);
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn a_folder_gives_one_file_per_image_equal_to_single_runs_and_skips_bad_files() {
    if !slow_tests("a_folder_gives_one_file_per_image_equal_to_single_runs_and_skips_bad_files") {
        return;
    }
    let root = dir("folder");
    let input = root.join("in");
    copy(&frame(0), &input.join("a.png"));
    copy(&frame(1), &input.join("sub/b.png"));
    let whole = std::fs::read(frame(2)).unwrap();
    std::fs::write(input.join("truncated.png"), &whole[..whole.len() / 2]).unwrap();
    std::fs::write(input.join("noise.jpg"), b"not a jpeg").unwrap();
    std::fs::write(input.join("notes.txt"), b"not an image").unwrap();
    let out = root.join("out");
    let stdout = check_ok(&liftfeat(&[
        "extract".as_ref(),
        input.as_os_str(),
        "--out-dir".as_ref(),
        out.as_os_str(),
        "--jobs".as_ref(),
        "2".as_ref(),
    ]));
    assert!(
        stdout.contains("wrote the features of 2 of 4 images"),
        "{stdout}"
    );
    assert!(
        stdout.contains("2 image(s) skipped: noise.jpg, truncated.png"),
        "{stdout}"
    );
    let mut written: Vec<String> = walk(&out);
    written.sort();
    assert_eq!(written, ["a.png.npz", "sub/b.png.npz"]);

    // Each file holds what `extract IMAGE --npz` writes for that image.
    for (image, name) in [(frame(0), "a.png.npz"), (frame(1), "sub/b.png.npz")] {
        let single = root.join("single.npz");
        check_ok(&liftfeat(&[
            "extract".as_ref(),
            image.as_os_str(),
            "--npz".as_ref(),
            single.as_os_str(),
        ]));
        assert_eq!(
            std::fs::read(out.join(name)).unwrap(),
            std::fs::read(&single).unwrap(),
            "{name}"
        );
    }
}

#[test]
fn a_board_bounds_the_network_input_as_for_a_single_image() {
    if !slow_tests("a_board_bounds_the_network_input_as_for_a_single_image") {
        return;
    }
    // --min-side 640 asks for 640 x 480; the board's largest input is 320 x 240.
    let flags = ["--board", "raspberry-pi-4", "--min-side", "640"];
    let root = dir("board");
    let out = root.join("out");
    let image = frame(0);
    let mut args: Vec<&OsStr> = vec!["extract".as_ref(), image.as_os_str()];
    args.extend(["--out-dir".as_ref(), out.as_os_str()]);
    args.extend(flags.iter().map(OsStr::new));
    check_ok(&liftfeat(&args));
    let single = root.join("single.npz");
    let mut args: Vec<&OsStr> = vec![
        "extract".as_ref(),
        image.as_os_str(),
        "--npz".as_ref(),
        single.as_os_str(),
    ];
    args.extend(flags.iter().map(OsStr::new));
    check_ok(&liftfeat(&args));
    assert_eq!(
        std::fs::read(out.join("000000.png.npz")).unwrap(),
        std::fs::read(&single).unwrap()
    );
}

#[test]
fn listed_files_write_json_when_asked() {
    if !slow_tests("listed_files_write_json_when_asked") {
        return;
    }
    let out = dir("json").join("out");
    check_ok(&liftfeat(&[
        "extract".as_ref(),
        frame(0).as_os_str(),
        frame(1).as_os_str(),
        "--out-dir".as_ref(),
        out.as_os_str(),
        "--format".as_ref(),
        "json".as_ref(),
    ]));
    for name in ["000000.png.json", "000001.png.json"] {
        let json: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join(name)).unwrap()).unwrap();
        assert_eq!(json["width"], 320, "{name}");
        assert!(!json["keypoints"].as_array().unwrap().is_empty(), "{name}");
    }
}

#[test]
fn several_inputs_or_a_folder_need_out_dir() {
    let f = frame(0);
    let (ok, _, err) = run(&["extract".as_ref(), f.as_os_str(), f.as_os_str()]);
    assert!(!ok && err.contains("2 inputs: give --out-dir"), "{err}");
    let folder = common::data().join("vo/rendered");
    let (ok, _, err) = run(&["extract".as_ref(), folder.as_os_str()]);
    assert!(!ok && err.contains("is a folder: give --out-dir"), "{err}");
    let (ok, _, err) = run(&[
        "extract".as_ref(),
        f.as_os_str(),
        "--format".as_ref(),
        "json".as_ref(),
    ]);
    assert!(!ok && err.contains("--out-dir"), "{err}");
}

#[test]
fn colliding_names_and_all_bad_images_are_refused() {
    let root = dir("refused");
    let (a, b) = (root.join("x/a.png"), root.join("y/a.png"));
    copy(&frame(0), &a);
    copy(&frame(1), &b);
    let out = root.join("out");
    let (ok, _, err) = run(&[
        "extract".as_ref(),
        a.as_os_str(),
        b.as_os_str(),
        "--out-dir".as_ref(),
        out.as_os_str(),
    ]);
    assert!(!ok && err.contains("would both be named `a.png`"), "{err}");

    let bad = root.join("bad");
    std::fs::create_dir_all(&bad).unwrap();
    std::fs::write(bad.join("one.png"), b"no").unwrap();
    std::fs::write(bad.join("two.jpg"), b"no").unwrap();
    let (ok, stdout, err) = run(&[
        "extract".as_ref(),
        bad.as_os_str(),
        "--out-dir".as_ref(),
        out.as_os_str(),
    ]);
    assert!(!ok, "{stdout}");
    assert!(
        err.contains("none of the 2 images could be extracted"),
        "{err}"
    );
    assert!(err.contains("skipping") && err.contains("one.png"), "{err}");
}

#[test]
fn an_out_dir_that_is_a_file_is_refused_before_any_work() {
    let root = dir("out-file");
    let file = root.join("taken");
    std::fs::write(&file, b"x").unwrap();
    let f = frame(0);
    let (ok, _, err) = run(&[
        "extract".as_ref(),
        f.as_os_str(),
        "--out-dir".as_ref(),
        file.as_os_str(),
    ]);
    assert!(!ok && err.contains("cannot write"), "{err}");
}

/// The files below `root`, as `/`-separated relative names.
fn walk(root: &Path) -> Vec<String> {
    let mut out = Vec::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p.strip_prefix(root).unwrap();
                out.push(rel.to_string_lossy().replace('\\', "/"));
            }
        }
    }
    out
}
