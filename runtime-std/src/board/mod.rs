//! Board profiles: the runtime defaults of each supported board, read from
//! the `[liftfeat]` tables of `boards/*.toml` (compiled in, so the cargo
//! config fragment that builds for a board also says how to run there;
//! the crate's `boards/` links to the repository's, `files.rs`).
//!
//! ```no_run
//! use liftfeat::{BoardProfile, Extractor, Image, Model};
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let board = BoardProfile::by_name("rock-5b")?;
//! // Once per process, before the first model: tract settings, the pinned
//! // thread pool (RK3588: the A76 big cores 4-7), the calling thread.
//! board.install()?;
//! let image = Image::open("frame.png", liftfeat::DEFAULT_MAX_PIXELS)?;
//! let (model_config, resize) = board.input_for(image.width(), image.height());
//! let model = Model::from_bytes(&std::fs::read("liftfeat.onnx")?, model_config)?;
//! let mut extractor = Extractor::new(model, board.extract_config().with_resize(resize))?;
//! let features = extractor.extract(&image)?;
//! # Ok(()) }
//! ```

mod error;
mod files;
mod host;
mod parse;
mod pinning;

use std::sync::Arc;

use liftfeat_core::view::GridSize;
use tract_onnx::prelude::tract_data::knobs;
use tract_onnx::prelude::tract_linalg::multithread::{set_default_executor, Executor};

use crate::extract::ExtractConfig;
use crate::model::ModelConfig;
pub use crate::model::ModelPrecision;
use crate::preprocess::ResizeMode;

pub use error::BoardError;
pub use host::{install_host_tract_settings, HostCpu};
pub use pinning::{available_cores, pin_current_thread, pinned_pool};

use error::format_cores;
use files::BOARD_FILES;

/// The runtime defaults of one board (see `boards/README.md` for why each
/// board has its values). Fields are public: change one to override it.
#[derive(Clone, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub struct BoardProfile {
    /// Profile name, the file name in `boards/` (`rock-5b`).
    pub name: &'static str,
    /// The board in words (`Radxa ROCK 5B (RK3588)`).
    pub title: String,
    /// Oldest glibc among the board's usual OS images (`2.35`).
    pub glibc_floor: String,
    /// Threads of tract's matrix products.
    pub threads: usize,
    /// Cores the network threads are pinned to; empty: no pinning.
    pub cores: Vec<usize>,
    /// Largest image the network sees; larger ones are scaled down.
    pub input: GridSize,
    /// Keypoints kept per image.
    pub top_k: usize,
    /// The weights the board runs.
    pub model: ModelPrecision,
    /// tract kernel settings (knob name, value), installed by [`BoardProfile::install`].
    pub tract: Vec<(String, String)>,
}

impl BoardProfile {
    /// Names of every profile, in the order of `boards/README.md`.
    pub fn names() -> [&'static str; BOARD_FILES.len()] {
        BOARD_FILES.map(|(name, _)| name)
    }

    /// The profile called `name` (a file name in `boards/`, without `.toml`).
    ///
    /// # Errors
    /// [`BoardError::UnknownBoard`] listing the known names, or
    /// [`BoardError::Profile`] if the compiled-in file is invalid.
    pub fn by_name(name: &str) -> Result<Self, BoardError> {
        let (board, text) = BOARD_FILES
            .iter()
            .find(|(board, _)| *board == name)
            .ok_or_else(|| BoardError::UnknownBoard {
                name: name.to_string(),
                known: Self::names().to_vec(),
            })?;
        parse::parse(board, text)
    }

    /// Every profile.
    ///
    /// # Errors
    /// [`BoardError::Profile`] for the first invalid compiled-in file.
    pub fn all() -> Result<Vec<Self>, BoardError> {
        BOARD_FILES
            .iter()
            .map(|(board, text)| parse::parse(board, text))
            .collect()
    }

    /// The extractor settings: the reference ones with this board's top-k.
    pub fn extract_config(&self) -> ExtractConfig {
        ExtractConfig::new().with_top_k(Some(self.top_k))
    }

    /// Model input and resize mode for `width x height` images: the image
    /// padded to multiples of 32 when it fits [`BoardProfile::input`],
    /// otherwise scaled down (aspect ratio kept) until it fits, then padded.
    /// The model is single-threaded: after [`BoardProfile::install`], tract
    /// runs it on the board's pool.
    pub fn input_for(&self, width: usize, height: usize) -> (ModelConfig, ResizeMode) {
        let GridSize {
            height: max_h,
            width: max_w,
        } = self.input;
        if width <= max_w && height <= max_h {
            return (ModelConfig::for_image(width, height), ResizeMode::Pad);
        }
        let scale = f64::min(
            max_w as f64 / width.max(1) as f64,
            max_h as f64 / height.max(1) as f64,
        );
        let side = |s: usize, max: usize| ((s as f64 * scale).floor() as usize).clamp(1, max);
        let config = ModelConfig::for_image(side(width, max_w), side(height, max_h));
        (config, ResizeMode::Fit)
    }

    /// Prepares this process for the board; call once, before loading a model:
    /// - the tract kernel settings ([`BoardProfile::tract`]), below the
    ///   environment (a `TRACT_*` variable still wins);
    /// - for `threads > 1`, a pool of that many threads, pinned one per core
    ///   round robin over [`BoardProfile::cores`], becomes tract's default
    ///   executor (models whose [`ModelConfig::threads`] is 1 use it);
    /// - the calling thread is restricted to [`BoardProfile::cores`].
    ///
    /// # Errors
    /// [`BoardError::TractSetting`] if tract refuses a setting (also when an
    /// earlier install set it to another value), otherwise as
    /// [`pinned_pool`] and [`pin_current_thread`].
    pub fn install(&self) -> Result<(), BoardError> {
        for (name, value) in &self.tract {
            knobs::set_config_global(name, value).map_err(|e| BoardError::TractSetting {
                name: name.clone(),
                value: value.clone(),
                reason: format!("{e:#}"),
            })?;
        }
        if self.threads > 1 {
            let pool = pinned_pool(self.threads, &self.cores)?;
            set_default_executor(Executor::MultiThread(Arc::new(pool)));
        }
        pin_current_thread(&self.cores)
    }

    /// One line for logs: the settings in force.
    pub fn summary(&self) -> String {
        let tract = if self.tract.is_empty() {
            String::new()
        } else {
            let knobs: Vec<String> = self.tract.iter().map(|(k, v)| format!("{k}={v}")).collect();
            format!(", tract {}", knobs.join(" "))
        };
        format!(
            "board {} ({}): {} thread(s), cores {}, input up to {}x{}, top-k {}, {:?} model{tract}",
            self.name,
            self.title,
            self.threads,
            format_cores(&self.cores),
            self.input.width,
            self.input.height,
            self.top_k,
            self.model,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Names of the `*.toml` files in `dir`, sorted.
    fn toml_names(dir: &std::path::Path) -> Vec<String> {
        let mut names: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "toml"))
            .map(|p| p.file_stem().unwrap().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }

    /// The crate's `boards/`, the files that `files.rs` compiles in.
    fn crate_boards() -> std::path::PathBuf {
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("boards")
    }

    #[test]
    fn every_file_in_boards_is_compiled_in_and_parses() {
        let on_disk = toml_names(&crate_boards());
        let mut listed: Vec<String> = BoardProfile::names().map(String::from).to_vec();
        listed.sort();
        assert_eq!(
            listed, on_disk,
            "BOARD_FILES and runtime-std/boards/*.toml differ"
        );
        let all = BoardProfile::all().unwrap();
        assert_eq!(all.len(), on_disk.len());
        for p in &all {
            assert_eq!(BoardProfile::by_name(p.name).unwrap(), *p);
        }
    }

    /// In the repository, the crate's `boards/` holds every profile of the
    /// root `boards/` with the same text (links to them); the packaged
    /// crate has no root `boards/` and skips the comparison.
    #[test]
    fn crate_boards_mirror_the_repository_boards() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../boards");
        if !root.is_dir() {
            return;
        }
        let names = toml_names(&root);
        assert_eq!(
            toml_names(&crate_boards()),
            names,
            "runtime-std/boards/ must link every boards/*.toml: \
             cd runtime-std/boards && ln -s ../../boards/<board>.toml ."
        );
        for name in &names {
            let file = format!("{name}.toml");
            let text = |dir: &std::path::Path| std::fs::read_to_string(dir.join(&file)).unwrap();
            assert_eq!(text(&crate_boards()), text(&root), "{file} differs");
        }
    }

    #[test]
    fn board_facts_are_as_documented() {
        let rock = BoardProfile::by_name("rock-5b").unwrap();
        assert_eq!(rock.cores, [4, 5, 6, 7], "RK3588: the Cortex-A76 big cores");
        assert_eq!(rock.threads, rock.cores.len());
        let xavier = BoardProfile::by_name("jetson-xavier-nx").unwrap();
        assert_eq!(xavier.glibc_floor, "2.31");
        assert!(xavier
            .tract
            .contains(&("TRACT_DOTPROD_DISABLE".into(), "true".into())));
        for p in BoardProfile::all().unwrap() {
            assert_eq!(p.model, ModelPrecision::Fp32, "{}", p.name);
            if p.name != "rock-5b" {
                assert!(
                    p.cores.is_empty(),
                    "{}: one kind of core, no pinning",
                    p.name
                );
            }
        }
    }

    #[test]
    fn unknown_board_lists_the_known_names() {
        let e = BoardProfile::by_name("raspberry-pi-3").unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("unknown board `raspberry-pi-3`"), "{msg}");
        for name in BoardProfile::names() {
            assert!(msg.contains(name), "{name} missing from: {msg}");
        }
    }

    #[test]
    fn small_images_are_padded_large_ones_scaled_to_fit() {
        let pi4 = BoardProfile::by_name("raspberry-pi-4").unwrap();
        assert_eq!(pi4.input, GridSize::new(240, 320));
        let (small, mode) = pi4.input_for(160, 120);
        assert_eq!(
            (small, mode),
            (ModelConfig::for_image(160, 120), ResizeMode::Pad)
        );
        // 1280x720 -> 320x180 (the width limits), padded to 320x192.
        let (large, mode) = pi4.input_for(1280, 720);
        assert_eq!(
            (large.input, mode),
            (GridSize::new(192, 320), ResizeMode::Fit)
        );
        // Portrait: the height limits, 960x1280 -> 180x240 -> 192x256.
        let (tall, _) = pi4.input_for(960, 1280);
        assert_eq!(tall.input, GridSize::new(256, 192));
        // Degenerate sizes stay valid model inputs.
        let (thin, _) = pi4.input_for(100_000, 1);
        assert!(thin.validate().is_ok());
        assert_eq!(pi4.extract_config().top_k, Some(pi4.top_k));
    }

    #[test]
    fn summary_names_the_settings() {
        let s = BoardProfile::by_name("rock-5b").unwrap().summary();
        assert!(s.contains("4 thread(s)") && s.contains("cores 4-7"), "{s}");
        assert!(s.contains("top-k 4096") && s.contains("640x480"), "{s}");
    }
}
