//! Which image pairs are matched: every pair, each image with the next few
//! in name order, or the pairs of a list file (COLMAP's and hloc's format).

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};
use std::str::FromStr;

use super::database::ImageId;
use crate::error::{Error, Result};

/// Image ids are below this, and the pair of images `a < b` has the id
/// `a * MAX_IMAGE_ID + b` (COLMAP's `ImagePairToPairId`).
pub const MAX_IMAGE_ID: u64 = 2_147_483_647;
/// The prefix of the sequential selection, `sequential:N`.
const SEQUENTIAL_PREFIX: &str = "sequential:";
/// The keyword of the exhaustive selection.
const EXHAUSTIVE: &str = "exhaustive";
/// Lines of a pair list starting with this are comments.
const COMMENT: char = '#';

/// How the pairs to match are chosen.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum PairSelection {
    /// Every pair of images.
    Exhaustive,
    /// Each image with the next `N` in name order (`N >= 1`).
    Sequential(usize),
    /// The pairs of a file: one `name1 name2` per line, names relative to
    /// the image folder; blank lines and lines starting with `#` are
    /// skipped, a pair given twice (either way round) is matched once.
    List(PathBuf),
}

impl FromStr for PairSelection {
    type Err = String;

    /// `exhaustive`, `sequential:N` or the path of a pair list (a file
    /// named like a keyword is given as `./exhaustive`).
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        if s == EXHAUSTIVE {
            return Ok(Self::Exhaustive);
        }
        if let Some(n) = s.strip_prefix(SEQUENTIAL_PREFIX) {
            return match n.trim().parse::<usize>() {
                Ok(n) if n >= 1 => Ok(Self::Sequential(n)),
                Ok(_) => Err("sequential:N needs N of at least 1".into()),
                Err(e) => Err(format!("sequential:N: `{n}` is not a whole number ({e})")),
            };
        }
        if s.is_empty() {
            return Err("expected exhaustive, sequential:N or a pair-list file".into());
        }
        Ok(Self::List(PathBuf::from(s)))
    }
}

impl PairSelection {
    /// The pairs `(i, j)`, `i != j`, of indices into `names` (the images in
    /// name order), each unordered pair once.
    ///
    /// # Errors
    /// For a pair list: [`Error::EvalData`] if it cannot be read,
    /// [`Error::PairList`] naming the line of a malformed pair, a name not
    /// among `names`, or an image paired with itself.
    pub fn pairs(&self, names: &[String]) -> Result<Vec<(usize, usize)>> {
        let n = names.len();
        match self {
            Self::Exhaustive => Ok((0..n)
                .flat_map(|i| (i + 1..n).map(move |j| (i, j)))
                .collect()),
            Self::Sequential(window) => Ok((0..n)
                .flat_map(|i| {
                    (i + 1..n.min(i.saturating_add(*window).saturating_add(1))).map(move |j| (i, j))
                })
                .collect()),
            Self::List(path) => {
                let text = std::fs::read_to_string(path).map_err(|e| Error::EvalData {
                    path: path.clone(),
                    reason: format!("cannot read the pair list: {e}"),
                })?;
                parse_pair_list(path, &text, names)
            }
        }
    }
}

/// The pairs of a pair list's `text` (see [`PairSelection::List`]).
fn parse_pair_list(path: &Path, text: &str, names: &[String]) -> Result<Vec<(usize, usize)>> {
    let index: HashMap<&str, usize> = names
        .iter()
        .enumerate()
        .map(|(i, n)| (n.as_str(), i))
        .collect();
    let mut seen = HashSet::new();
    let mut out = Vec::new();
    for (k, line) in text.lines().enumerate() {
        let error = |reason: String| Error::PairList {
            path: path.to_path_buf(),
            line: k + 1,
            reason,
        };
        let line = line.trim();
        if line.is_empty() || line.starts_with(COMMENT) {
            continue;
        }
        let words: Vec<&str> = line.split_whitespace().collect();
        let [a, b] = words[..] else {
            return Err(error(format!(
                "expected two image names separated by a space, found {} words",
                words.len()
            )));
        };
        let find = |name: &str| {
            let key = name.strip_prefix("./").unwrap_or(name);
            index.get(key).copied().ok_or_else(|| {
                error(format!(
                    "no image named `{name}` in the image folder (names are relative to it)"
                ))
            })
        };
        let (i, j) = (find(a)?, find(b)?);
        if i == j {
            return Err(error(format!("`{a}` is paired with itself")));
        }
        if seen.insert((i.min(j), i.max(j))) {
            out.push((i, j));
        }
    }
    Ok(out)
}

/// COLMAP's id of the pair of images `a` and `b` (in either order), and
/// whether they were swapped to put the smaller id first.
pub fn pair_id(a: ImageId, b: ImageId) -> (u64, bool) {
    let (a, b) = (u64::from(a.0), u64::from(b.0));
    if a <= b {
        (a * MAX_IMAGE_ID + b, false)
    } else {
        (b * MAX_IMAGE_ID + a, true)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(n: usize) -> Vec<String> {
        (0..n).map(|i| format!("{i:02}.png")).collect()
    }

    #[test]
    fn selections_parse_from_their_flag_values() {
        assert_eq!("exhaustive".parse(), Ok(PairSelection::Exhaustive));
        assert_eq!("sequential:3".parse(), Ok(PairSelection::Sequential(3)));
        assert!("sequential:0".parse::<PairSelection>().is_err());
        assert!("sequential:x".parse::<PairSelection>().is_err());
        assert_eq!(
            "pairs.txt".parse(),
            Ok(PairSelection::List(PathBuf::from("pairs.txt")))
        );
    }

    #[test]
    fn exhaustive_and_sequential_pairs() {
        let all = PairSelection::Exhaustive.pairs(&names(4)).unwrap();
        assert_eq!(all, vec![(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)]);
        let seq = PairSelection::Sequential(2).pairs(&names(4)).unwrap();
        assert_eq!(seq, vec![(0, 1), (0, 2), (1, 2), (1, 3), (2, 3)]);
        let wide = PairSelection::Sequential(usize::MAX)
            .pairs(&names(3))
            .unwrap();
        assert_eq!(wide, vec![(0, 1), (0, 2), (1, 2)]);
    }

    #[test]
    fn a_pair_list_names_the_bad_line() {
        let p = Path::new("pairs.txt");
        let text = "# comment\n00.png 01.png\n\n01.png ./00.png\n02.png 00.png\n";
        assert_eq!(
            parse_pair_list(p, text, &names(3)).unwrap(),
            vec![(0, 1), (2, 0)]
        );
        let err = parse_pair_list(p, "00.png 01.png\n00.png 09.png\n", &names(3))
            .unwrap_err()
            .to_string();
        assert!(err.contains("line 2") && err.contains("`09.png`"), "{err}");
        let err = parse_pair_list(p, "00.png\n", &names(3))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("line 1") && err.contains("two image names"),
            "{err}"
        );
        assert!(parse_pair_list(p, "00.png 00.png\n", &names(3)).is_err());
    }

    #[test]
    fn pair_ids_put_the_smaller_image_first() {
        assert_eq!(pair_id(ImageId(1), ImageId(2)), (2_147_483_649, false));
        assert_eq!(pair_id(ImageId(2), ImageId(1)), (2_147_483_649, true));
    }
}
