//! [`BoardError`]: what can go wrong when looking up or installing a board profile.

/// Errors of [`BoardProfile`](super::BoardProfile) look-up and installation.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum BoardError {
    /// No profile has this name.
    #[error("unknown board `{name}`; known boards: {}", .known.join(", "))]
    UnknownBoard {
        /// The name asked for.
        name: String,
        /// Every profile's name.
        known: Vec<&'static str>,
    },
    /// A compiled-in profile does not parse or holds a value out of range.
    #[error("board profile boards/{board}.toml: {reason}")]
    Profile {
        /// The board.
        board: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// tract refused a kernel setting (knob) of the profile.
    #[error("tract setting {name} = {value:?}: {reason}")]
    TractSetting {
        /// The knob, e.g. `TRACT_DOTPROD_DISABLE`.
        name: String,
        /// The value.
        value: String,
        /// tract's reason.
        reason: String,
    },
    /// A core to pin to is not one this process may run on.
    #[error(
        "core {core} is not available to this process (available: {available}); \
         change BoardProfile::cores (CLI: --cores LIST or --cores none)"
    )]
    CoreUnavailable {
        /// The core.
        core: usize,
        /// The cores this process may run on, e.g. `0-3`.
        available: String,
    },
    /// The operating system refused to pin a thread.
    #[error("cannot pin a thread to cores {cores}: {reason}")]
    Pinning {
        /// The cores, e.g. `4-7`.
        cores: String,
        /// The operating system's reason.
        reason: String,
    },
    /// Core pinning is implemented for Linux and Android only.
    #[error("core pinning is not supported on this operating system (cores {cores} requested)")]
    PinningUnsupported {
        /// The cores, e.g. `4-7`.
        cores: String,
    },
    /// The thread pool could not be created.
    #[error("cannot create a pool of {threads} threads: {reason}")]
    ThreadPool {
        /// Requested thread count.
        threads: usize,
        /// The reason.
        reason: String,
    },
}

/// `cores` as ranges, e.g. `[0, 1, 2, 5]` -> `0-2,5` (`none` when empty).
pub(crate) fn format_cores(cores: &[usize]) -> String {
    let mut sorted = cores.to_vec();
    sorted.sort_unstable();
    sorted.dedup();
    let mut parts = Vec::new();
    let mut i = 0;
    while i < sorted.len() {
        let start = sorted[i];
        let mut end = start;
        while i + 1 < sorted.len() && sorted[i + 1] == end + 1 {
            i += 1;
            end = sorted[i];
        }
        parts.push(if start == end {
            start.to_string()
        } else {
            format!("{start}-{end}")
        });
        i += 1;
    }
    if parts.is_empty() {
        "none".to_string()
    } else {
        parts.join(",")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cores_print_as_ranges() {
        assert_eq!(format_cores(&[5, 0, 1, 2]), "0-2,5");
        assert_eq!(format_cores(&[4, 5, 6, 7]), "4-7");
        assert_eq!(format_cores(&[3]), "3");
        assert_eq!(format_cores(&[]), "none");
    }
}
