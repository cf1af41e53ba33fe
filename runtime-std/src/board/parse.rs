//! Reads the `[liftfeat]` table of a board profile into a [`BoardProfile`]
//! and checks every value.

use std::collections::BTreeMap;

use liftfeat_core::view::GridSize;
use serde::Deserialize;
use tract_onnx::prelude::tract_data::knobs;

use super::error::BoardError;
use super::{BoardProfile, ModelPrecision};

/// Most threads a profile may ask for.
pub(super) const MAX_THREADS: usize = 256;
/// Cores are numbered below this (the size of Linux's `cpu_set_t`).
pub(super) const MAX_CORES: usize = 1024;
/// Longest image side a profile may name, in pixels.
const MAX_SIDE: usize = 1 << 14;
/// Prefix of every tract knob.
const KNOB_PREFIX: &str = "TRACT_";

/// The parts of a profile file this crate reads; cargo's tables are ignored.
#[derive(Deserialize)]
struct ProfileFile {
    liftfeat: Table,
}

/// The `[liftfeat]` table, field for field (see `boards/README.md`).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Table {
    board: String,
    title: String,
    glibc_floor: String,
    threads: usize,
    cores: Vec<usize>,
    input_width: usize,
    input_height: usize,
    top_k: usize,
    model: String,
    #[serde(default)]
    tract: BTreeMap<String, String>,
}

/// Parses and checks the profile `text` of the board `name`.
pub(super) fn parse(name: &'static str, text: &str) -> Result<BoardProfile, BoardError> {
    let bad = |reason: String| BoardError::Profile {
        board: name,
        reason,
    };
    let file: ProfileFile = toml::from_str(text).map_err(|e| bad(e.to_string()))?;
    let t = file.liftfeat;
    if t.board != name {
        return Err(bad(format!("board = {:?}, expected {name:?}", t.board)));
    }
    let floor_ok = t.glibc_floor.split('.').count() == 2
        && t.glibc_floor
            .split('.')
            .all(|p| !p.is_empty() && p.bytes().all(|b| b.is_ascii_digit()));
    if !floor_ok {
        return Err(bad(format!(
            "glibc_floor = {:?}, expected MAJOR.MINOR",
            t.glibc_floor
        )));
    }
    if !(1..=MAX_THREADS).contains(&t.threads) {
        return Err(bad(format!(
            "threads = {}, expected 1..={MAX_THREADS}",
            t.threads
        )));
    }
    if let Some(core) = t.cores.iter().find(|&&c| c >= MAX_CORES) {
        return Err(bad(format!(
            "core {core} in cores, expected below {MAX_CORES}"
        )));
    }
    for (key, side) in [
        ("input_width", t.input_width),
        ("input_height", t.input_height),
    ] {
        if !(1..=MAX_SIDE).contains(&side) {
            return Err(bad(format!("{key} = {side}, expected 1..={MAX_SIDE}")));
        }
    }
    if t.top_k == 0 {
        return Err(bad("top_k = 0, expected at least 1".into()));
    }
    let model: ModelPrecision = t.model.parse().map_err(|_| {
        bad(format!(
            "model = {:?}, expected \"fp32\" or \"int8\"",
            t.model
        ))
    })?;
    for (knob, value) in &t.tract {
        check_knob(knob, value).map_err(bad)?;
    }
    Ok(BoardProfile {
        name,
        title: t.title,
        glibc_floor: t.glibc_floor,
        threads: t.threads,
        cores: t.cores,
        input: GridSize::new(t.input_height, t.input_width),
        top_k: t.top_k,
        model,
        tract: t.tract.into_iter().collect(),
    })
}

/// Checks that tract declares the knob `name` and that `value` parses as its type.
fn check_knob(name: &str, value: &str) -> Result<(), String> {
    if !name.starts_with(KNOB_PREFIX) {
        return Err(format!(
            "[liftfeat.tract] key {name} is not a tract knob ({KNOB_PREFIX}*)"
        ));
    }
    let info = knobs::all()
        .into_iter()
        .find(|k| k.name == name)
        .ok_or_else(|| format!("tract declares no knob {name}"))?;
    if (info.parses)(value) {
        Ok(())
    } else {
        Err(format!(
            "{value:?} is not a valid {} for tract knob {name}",
            info.type_name
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A valid `[liftfeat]` table with one line replaced by `line` (or added).
    fn table(replace: &str, line: &str) -> String {
        let base = [
            ("board", "board = \"test-board\""),
            ("title", "title = \"Test board\""),
            ("glibc_floor", "glibc_floor = \"2.31\""),
            ("threads", "threads = 4"),
            ("cores", "cores = [4, 5]"),
            ("input_width", "input_width = 640"),
            ("input_height", "input_height = 480"),
            ("top_k", "top_k = 2048"),
            ("model", "model = \"fp32\""),
        ];
        let mut s = String::from("[build]\ntarget = \"x\"\n[liftfeat]\n");
        for (key, l) in base {
            s.push_str(if key == replace { line } else { l });
            s.push('\n');
        }
        if !base.iter().any(|(k, _)| *k == replace) {
            s.push_str(line);
            s.push('\n');
        }
        s
    }

    fn reason(text: &str) -> String {
        match parse("test-board", text) {
            Err(BoardError::Profile { reason, .. }) => reason,
            other => panic!("expected a profile error, got {other:?}"),
        }
    }

    #[test]
    fn a_valid_table_reads_into_the_profile() {
        let p = parse("test-board", &table("", "")).unwrap();
        assert_eq!(p.name, "test-board");
        assert_eq!(p.title, "Test board");
        assert_eq!((p.threads, p.cores.as_slice()), (4, &[4, 5][..]));
        assert_eq!(p.input, GridSize::new(480, 640));
        assert_eq!((p.top_k, p.model), (2048, ModelPrecision::Fp32));
        assert!(p.tract.is_empty());
    }

    #[test]
    fn out_of_range_values_name_the_key() {
        assert!(reason(&table("board", "board = \"other\"")).contains("board"));
        assert!(reason(&table("threads", "threads = 0")).contains("threads"));
        assert!(reason(&table("cores", "cores = [4096]")).contains("core 4096"));
        assert!(reason(&table("input_width", "input_width = 0")).contains("input_width"));
        assert!(reason(&table("top_k", "top_k = 0")).contains("top_k"));
        assert!(reason(&table("model", "model = \"fp16\"")).contains("fp16"));
        assert!(reason(&table("glibc_floor", "glibc_floor = \"2\"")).contains("glibc_floor"));
        assert!(reason(&table("", "colour = \"red\"")).contains("colour"));
        assert!(reason(&table("threads", "threads = -1")).contains("threads"));
        assert!(reason(&table("title", "")).contains("title"));
    }

    #[test]
    fn tract_knobs_are_checked_against_tract() {
        let knob = |k: &str, v: &str| table("", &format!("[liftfeat.tract]\n{k} = \"{v}\""));
        let p = parse("test-board", &knob("TRACT_DOTPROD_DISABLE", "true")).unwrap();
        assert_eq!(
            p.tract,
            [("TRACT_DOTPROD_DISABLE".to_string(), "true".to_string())]
        );
        assert!(reason(&knob("TRACT_NO_SUCH_KNOB", "1")).contains("no knob"));
        assert!(reason(&knob("OMP_NUM_THREADS", "1")).contains("not a tract knob"));
        assert!(reason(&knob("TRACT_DOTPROD_DISABLE", "perhaps")).contains("perhaps"));
    }
}
