//! `--board NAME` and `--cores LIST`: a board profile's defaults, applied
//! before any model is loaded; explicit flags win.

use liftfeat::BoardProfile;

use super::{CliError, CommonArgs, ModelArgs, DEFAULT_TOP_K};

/// Keyword of `--cores` that turns the board's pinning off.
const NO_CORES: &str = "none";

/// The value of `--cores`: the cores to pin to (empty: no pinning).
#[derive(Clone, Debug, PartialEq, Eq)]
pub(super) struct CoreList(pub Vec<usize>);

/// Parses `--cores`: `none`, or cores and ranges such as `4-7` or `0,2,4-5`.
pub(super) fn parse_cores(s: &str) -> Result<CoreList, String> {
    if s == NO_CORES {
        return Ok(CoreList(Vec::new()));
    }
    let core = |v: &str| {
        v.trim()
            .parse::<usize>()
            .map_err(|_| format!("bad core `{v}` in `{s}` (expected e.g. 4-7, 0,2,4 or none)"))
    };
    let mut cores = Vec::new();
    for part in s.split(',') {
        match part.split_once('-') {
            Some((a, b)) => {
                let (a, b) = (core(a)?, core(b)?);
                if a > b {
                    return Err(format!("empty core range `{part}` in `{s}`"));
                }
                cores.extend(a..=b);
            }
            None => cores.push(core(part)?),
        }
    }
    Ok(CoreList(cores))
}

impl ModelArgs {
    /// Reads `--board`, applies the explicit flags (and `--top-k`, where the
    /// subcommand has it) over it, prints the
    /// settings in force on stderr and installs them (tract settings, pinned
    /// pool, calling thread). Without `--board`, installs the host CPU's
    /// tract settings ([`liftfeat::install_host_tract_settings`]).
    pub(super) fn apply_board(&mut self, top_k: Option<usize>) -> Result<(), CliError> {
        let Some(name) = &self.board else {
            for (knob, value) in liftfeat::install_host_tract_settings()? {
                eprintln!(
                    "host CPU: tract {knob}={value} (measured faster here; set {knob} to override)"
                );
            }
            return Ok(());
        };
        let mut profile = BoardProfile::by_name(name)?;
        if self.threads.is_some() {
            profile.threads = self.threads();
        }
        if let Some(CoreList(cores)) = &self.cores {
            profile.cores.clone_from(cores);
        }
        if let Some(top_k) = top_k.filter(|&k| k > 0) {
            profile.top_k = top_k;
        }
        eprintln!("{}", profile.summary());
        profile.install()?;
        self.profile = Some(profile);
        Ok(())
    }

    /// Threads of the network: `--threads` (at most the cores available),
    /// the board's, or 1.
    pub(super) fn threads(&self) -> usize {
        match (self.threads, &self.profile) {
            (Some(t), _) => t.clamp(1, available_cores()),
            (None, Some(p)) => p.threads,
            (None, None) => 1,
        }
    }

    /// Prints a note on stderr when `--threads` asks for more threads than
    /// there are cores (they are clamped to the cores, [`Self::threads`]).
    pub(super) fn note_thread_clamp(&self) {
        if let Some(asked) = self.threads.filter(|&t| t > available_cores()) {
            eprintln!(
                "note: --threads {asked} is more than the {} cores available; using {}",
                available_cores(),
                self.threads()
            );
        }
    }
}

impl CommonArgs {
    /// Keypoints kept per image: `--top-k`, the board's, or the default
    /// (`None`: every keypoint, the parity mode of `--top-k 0`).
    pub(super) fn top_k(&self) -> Option<usize> {
        match (self.top_k, &self.net.profile) {
            (Some(0), _) => None,
            (Some(k), _) => Some(k),
            (None, Some(p)) => Some(p.top_k),
            (None, None) => Some(DEFAULT_TOP_K),
        }
    }
}

/// Cores this process may run on (1 when unknown).
pub(super) fn available_cores() -> usize {
    std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cores_parse_as_lists_and_ranges() {
        let ok = |v: Vec<usize>| Ok(CoreList(v));
        assert_eq!(parse_cores("4-7"), ok(vec![4, 5, 6, 7]));
        assert_eq!(parse_cores("0,2,4-5"), ok(vec![0, 2, 4, 5]));
        assert_eq!(parse_cores("3"), ok(vec![3]));
        assert_eq!(parse_cores("none"), ok(vec![]));
        assert!(parse_cores("7-4").is_err());
        assert!(parse_cores("a").is_err());
        assert!(parse_cores("").is_err());
        assert!(parse_cores("1,,2").is_err());
    }
}
