//! The demo figures the README quotes are what the binary prints for the
//! README's own command, so they cannot drift.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::ffi::OsStr;
use std::path::Path;

mod common;

/// The marker the README puts before the sentence with the figures.
const MARKER: &str = "<!-- demo figures -->";

/// The numbers of `text`, in order.
fn numbers(text: &str) -> Vec<usize> {
    text.split(|c: char| !c.is_ascii_digit())
        .filter(|w| !w.is_empty())
        .map(|w| w.parse().unwrap())
        .collect()
}

/// Keypoints of A and B, matches and inliers in the README's sentence.
fn quoted_figures() -> Vec<usize> {
    let readme =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../README.md"))
            .unwrap();
    let after = readme
        .split(MARKER)
        .nth(1)
        .expect("the README has the marker");
    let sentence: String = after
        .split("\n\n")
        .next()
        .unwrap()
        .split('(')
        .next()
        .unwrap()
        .to_owned();
    let n = numbers(&sentence);
    assert_eq!(n.len(), 4, "four figures in: {sentence}");
    n
}

#[test]
fn the_readme_demo_figures_are_the_binarys() {
    if !common::slow_tests("the_readme_demo_figures_are_the_binarys") {
        return;
    }
    let data = common::data().join("images");
    let (a, b) = (
        data.join("oakd_bedroom_chair_left_160x120.png"),
        data.join("oakd_bedroom_chair_right_160x120.png"),
    );
    let out = common::liftfeat(&[
        OsStr::new("match"),
        a.as_os_str(),
        b.as_os_str(),
        OsStr::new("--fundamental"),
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut lines = stdout.lines();
    let summary = lines.next().unwrap();
    let counts = |what: &str| -> usize {
        let words: Vec<&str> = summary.split_whitespace().collect();
        let at = words.iter().position(|w| w.starts_with(what)).unwrap();
        words[at - 1].parse().unwrap()
    };
    let keypoints: Vec<usize> = summary
        .split(" keypoints")
        .take(2)
        .map(|part| *numbers(part).last().unwrap())
        .collect();
    let fundamental = lines
        .find(|l| l.starts_with("fundamental matrix:"))
        .unwrap_or_else(|| panic!("no fundamental matrix line in {stdout}"));
    let inliers = numbers(fundamental)[0];
    let printed = vec![keypoints[0], keypoints[1], counts("matches"), inliers];
    assert_eq!(
        quoted_figures(),
        printed,
        "README figures against: {stdout}"
    );
}
