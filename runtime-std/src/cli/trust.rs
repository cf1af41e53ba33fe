//! When a homography or pose is not to be trusted: too few inliers, or too
//! small a share of the matches. The estimate is still reported (exit
//! status 0), with a note saying so.

/// Fewest inliers of a trusted estimate: a homography needs 4 and an
/// essential matrix 5 for a minimal sample, so a few more than that can be
/// consistent by chance among hundreds of wrong matches.
pub const MIN_TRUSTED_INLIERS: usize = 15;
/// Smallest share of the matches that must be inliers of a trusted
/// estimate: below it the consensus is a small cluster of chance agreement
/// (random matches between unrelated images leave about 1 %).
pub const MIN_TRUSTED_INLIER_RATIO: f64 = 0.2;
/// Fractions are printed as percentages.
const PERCENT: f64 = 100.0;

/// `None` when `inliers` of `matches` pass both thresholds, else the note
/// that says why the estimate (`what`: "homography", "pose") is unreliable.
pub fn unreliable_note(what: &str, inliers: usize, matches: usize) -> Option<String> {
    let ratio = if matches == 0 {
        0.0
    } else {
        inliers as f64 / matches as f64
    };
    if inliers >= MIN_TRUSTED_INLIERS && ratio >= MIN_TRUSTED_INLIER_RATIO {
        return None;
    }
    Some(format!(
        "unreliable {what}: {inliers} inliers, {:.1} % of {matches} matches (trusted from \
         {MIN_TRUSTED_INLIERS} inliers and {:.0} %)",
        ratio * PERCENT,
        MIN_TRUSTED_INLIER_RATIO * PERCENT
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn few_inliers_or_a_small_share_are_unreliable() {
        assert_eq!(unreliable_note("homography", 100, 200), None);
        assert_eq!(
            unreliable_note("homography", MIN_TRUSTED_INLIERS, MIN_TRUSTED_INLIERS),
            None
        );
        let note = unreliable_note("homography", 7, 490).unwrap();
        assert!(
            note.starts_with("unreliable homography: 7 inliers, 1.4 % of 490"),
            "{note}"
        );
        assert!(unreliable_note("pose", MIN_TRUSTED_INLIERS - 1, 20).is_some());
        assert!(unreliable_note("pose", 30, 1000).is_some());
        assert!(unreliable_note("pose", 0, 0).is_some());
    }
}
