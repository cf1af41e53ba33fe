//! `LIFTFEAT_ISA` caps the native kernels: each name runs, anything else is
//! refused in the variable's own name.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::ffi::OsStr;
use std::path::Path;

mod common;

fn demo(side: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join(format!(
            "../tests/data/images/oakd_bedroom_chair_{side}_160x120.png"
        ))
        .to_str()
        .unwrap()
        .to_owned()
}

/// Runs `liftfeat ARGS` with `LIFTFEAT_ISA=isa` (through the CLI runner
/// under qemu).
fn run_with(isa: &str, args: &[&str]) -> std::process::Output {
    let args: Vec<&OsStr> = args.iter().map(OsStr::new).collect();
    common::liftfeat_with_env(&args, &[("LIFTFEAT_ISA", isa)])
}

/// Runs `liftfeat match` on the demo pair with `LIFTFEAT_ISA=isa`.
fn match_with(isa: &str) -> (bool, String, String) {
    let (a, b) = (demo("left"), demo("right"));
    let out = run_with(isa, &["match", &a, &b]);
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// The match count of a summary line such as "... 70 matches ...".
fn matches_in(stdout: &str) -> usize {
    let words: Vec<&str> = stdout.split_whitespace().collect();
    let at = words
        .iter()
        .position(|w| w.starts_with("matches"))
        .unwrap_or_else(|| panic!("no match count in {stdout}"));
    words[at - 1].parse().unwrap()
}

#[test]
fn every_isa_name_runs_and_finds_matches() {
    if !common::slow_tests("every_isa_name_runs_and_finds_matches") {
        return;
    }
    for isa in ["scalar", "avx2", "avx512", "neon"] {
        let (ok, stdout, stderr) = match_with(isa);
        assert!(ok, "{isa}: {stdout}{stderr}");
        assert!(matches_in(&stdout) > 0, "{isa}: {stdout}");
    }
}

#[test]
fn an_unknown_isa_is_refused_by_the_variables_name() {
    let (ok, stdout, stderr) = match_with("sse9");
    assert!(!ok, "{stdout}");
    assert!(
        stderr.contains("LIFTFEAT_ISA") && stderr.contains("avx512, avx2, neon, scalar"),
        "{stderr}"
    );
}

/// `liftfeat bench --json` on a small synthetic image with `LIFTFEAT_ISA=isa`.
fn bench_report(isa: &str) -> serde_json::Value {
    let out = run_with(isa, &["bench", "--size", "64x64", "--iters", "1", "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn bench_reports_the_kernels_each_part_ran_with_under_the_cap() {
    if !common::slow_tests("bench_reports_the_kernels_each_part_ran_with_under_the_cap") {
        return;
    }
    let scalar = bench_report("scalar");
    assert_eq!(scalar["max_isa"], "scalar");
    assert_eq!(scalar["matching_isa_i8"], "scalar");
    assert_eq!(scalar["matching_isa_f32"], "scalar");
    // No native kernel family is allowed: tract runs the whole network.
    assert!(scalar["native_isa"].is_null(), "{scalar}");
    assert_eq!(scalar["native_stem"], false);

    let avx2 = bench_report("avx2");
    assert_eq!(avx2["max_isa"], "avx2");
    for part in ["matching_isa_i8", "matching_isa_f32", "native_isa"] {
        assert_ne!(avx2[part], "avx512", "{part}: {avx2}");
    }
}
