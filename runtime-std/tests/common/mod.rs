//! Helpers shared by the end-to-end tests of the `liftfeat` binary.
// Each test file uses its own subset of these helpers.
#![allow(dead_code)]

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

pub mod views;

/// The workspace's test data, `tests/data`.
pub fn data() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data")
}

/// Runs the `liftfeat` binary, through `LIFTFEAT_CLI_RUNNER` when set: a
/// command prefix such as `qemu-aarch64-static -L /usr/aarch64-linux-gnu`
/// for a cross-built binary (CI's aarch64 step; no binfmt_misc there).
pub fn liftfeat(args: &[&OsStr]) -> Output {
    liftfeat_with_env(args, &[])
}

/// [`liftfeat`] with extra environment variables for the binary.
pub fn liftfeat_with_env(args: &[&OsStr], env: &[(&str, &str)]) -> Output {
    let bin = env!("CARGO_BIN_EXE_liftfeat");
    let runner = std::env::var("LIFTFEAT_CLI_RUNNER").unwrap_or_default();
    let mut words = runner.split_whitespace();
    let mut cmd = match words.next() {
        Some(program) => {
            let mut c = Command::new(program);
            c.args(words).arg(bin);
            c
        }
        None => Command::new(bin),
    };
    cmd.args(args).envs(env.iter().copied()).output().unwrap()
}

/// An empty folder of this process for test `name` of suite `suite`.
pub fn scratch(suite: &str, name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("liftfeat-{suite}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The stdout of a run that must have succeeded (stdout and stderr shown if not).
pub fn check_ok(out: &Output) -> String {
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}

/// Environment variable that turns the network-heavy cases off (`0`), as
/// CI does under qemu, where each network run takes far longer.
pub const SLOW_TESTS_ENV: &str = "LIFTFEAT_SLOW_TESTS";

/// Whether the network-heavy test `test` runs (unless `LIFTFEAT_SLOW_TESTS=0`);
/// says so on stderr when it is skipped.
pub fn slow_tests(test: &str) -> bool {
    let run = std::env::var(SLOW_TESTS_ENV).map_or(true, |v| v != "0");
    if !run {
        eprintln!("{test}: skipped ({SLOW_TESTS_ENV}=0)");
    }
    run
}
