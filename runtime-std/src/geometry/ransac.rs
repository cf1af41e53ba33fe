//! The consensus driver shared by the estimators: LO-RANSAC with MSAC
//! (truncated quadratic) or MAGSAC++ scoring and an adaptive iteration count.
//!
//! Each time a sample gives a better model, local optimisation refits the
//! model and keeps the refit while the score improves (Chum et al., "Locally
//! Optimized RANSAC", 2003): by least squares on its inliers under MSAC, by
//! least squares weighted with the MAGSAC++ weights (sigma-consensus++)
//! under MAGSAC++.

use super::config::RobustConfig;
use super::magsac::MagsacLoss;

/// Most least-squares refits in one local optimisation.
const LO_MAX_STEPS: usize = 10;

/// A model family the driver can fit.
pub(crate) trait Estimator {
    /// The fitted model.
    type Model: Clone;
    /// Points in a minimal sample.
    const SAMPLE_SIZE: usize;
    /// Points a least-squares refit needs.
    const MIN_REFIT: usize;

    /// Number of point pairs.
    fn len(&self) -> usize;
    /// Pushes every model through the sampled pairs onto `out` (none for a
    /// degenerate sample).
    fn fit_minimal(&self, sample: &[usize], out: &mut Vec<Self::Model>);
    /// Least-squares model through the pairs `inliers`, if any.
    fn fit_inliers(&self, inliers: &[usize]) -> Option<Self::Model>;
    /// Weighted least-squares model through the pairs `idx` (weight
    /// `weights[k]` for pair `idx[k]`), if any. Estimators without one
    /// return `None`, which ends the MAGSAC++ local optimisation.
    fn fit_weighted(&self, idx: &[usize], weights: &[f64]) -> Option<Self::Model> {
        let _ = (idx, weights);
        None
    }
    /// Squared residual of pair `i` under `model` (may be infinite).
    fn residual_sq(&self, model: &Self::Model, i: usize) -> f64;
}

/// How models are scored.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Loss {
    /// `min(r^2, threshold^2)` per pair.
    Msac,
    /// The MAGSAC++ loss per pair.
    Magsac(MagsacLoss),
}

/// The scoring of one estimation: the loss, and the threshold that decides
/// which pairs are counted as inliers (for the iteration count and the mask).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Consensus {
    /// Squared inlier threshold.
    pub threshold_sq: f64,
    /// The loss.
    pub loss: Loss,
}

impl Consensus {
    /// MSAC at `threshold_sq`.
    pub(crate) fn msac(threshold_sq: f64) -> Self {
        Self {
            threshold_sq,
            loss: Loss::Msac,
        }
    }

    /// The cost of one squared residual.
    fn cost_of(&self, r_sq: f64) -> f64 {
        match &self.loss {
            Loss::Msac => r_sq.min(self.threshold_sq),
            Loss::Magsac(m) => m.loss(r_sq),
        }
    }
}

/// A scored model.
#[derive(Clone)]
pub(crate) struct Scored<M> {
    /// The model.
    pub model: M,
    /// The sum over pairs of the loss (MSAC: `min(r^2, threshold^2)`); lower is better.
    pub cost: f64,
    /// Pairs with `r^2 <= threshold^2`.
    pub inliers: usize,
}

/// Scores `model`, giving up (`None`) as soon as its cost reaches `bound`:
/// the cost only grows, so such a model cannot beat the one that set `bound`.
fn score_below<E: Estimator>(
    est: &E,
    model: E::Model,
    consensus: &Consensus,
    bound: f64,
) -> Option<Scored<E::Model>> {
    let (mut cost, mut inliers) = (0.0, 0usize);
    for i in 0..est.len() {
        let r = est.residual_sq(&model, i);
        if r <= consensus.threshold_sq {
            inliers += 1;
        }
        cost += consensus.cost_of(r);
        if cost >= bound {
            return None;
        }
    }
    Some(Scored {
        model,
        cost,
        inliers,
    })
}

/// MSAC cost of `model`.
pub(crate) fn cost<E: Estimator>(est: &E, model: &E::Model, threshold_sq: f64) -> f64 {
    (0..est.len())
        .map(|i| est.residual_sq(model, i).min(threshold_sq))
        .sum()
}

/// Indices of the pairs with `r^2 <= threshold^2` under `model`.
pub(crate) fn inlier_indices<E: Estimator>(
    est: &E,
    model: &E::Model,
    threshold_sq: f64,
) -> Vec<usize> {
    (0..est.len())
        .filter(|&i| est.residual_sq(model, i) <= threshold_sq)
        .collect()
}

/// Inlier mask of `model`.
pub(crate) fn inlier_mask<E: Estimator>(est: &E, model: &E::Model, threshold_sq: f64) -> Vec<bool> {
    (0..est.len())
        .map(|i| est.residual_sq(model, i) <= threshold_sq)
        .collect()
}

/// Local optimisation of a new best model, by the scoring's own refit.
fn local_optimise<E: Estimator>(
    est: &E,
    best: Scored<E::Model>,
    consensus: &Consensus,
) -> Scored<E::Model> {
    match &consensus.loss {
        Loss::Msac => refit_inliers(est, best, consensus),
        Loss::Magsac(m) => refit_weighted(est, best, consensus, m),
    }
}

/// Refits `best` to its inliers while that lowers the cost.
fn refit_inliers<E: Estimator>(
    est: &E,
    mut best: Scored<E::Model>,
    consensus: &Consensus,
) -> Scored<E::Model> {
    for _ in 0..LO_MAX_STEPS {
        let inliers = inlier_indices(est, &best.model, consensus.threshold_sq);
        if inliers.len() < E::MIN_REFIT {
            break;
        }
        let Some(model) = est.fit_inliers(&inliers) else {
            break;
        };
        match score_below(est, model, consensus, best.cost) {
            Some(refit) => best = refit,
            None => break,
        }
    }
    best
}

/// Refits `best` by least squares weighted with the MAGSAC++ weights of its
/// residuals (sigma-consensus++), while that lowers the cost.
fn refit_weighted<E: Estimator>(
    est: &E,
    mut best: Scored<E::Model>,
    consensus: &Consensus,
    loss: &MagsacLoss,
) -> Scored<E::Model> {
    let (mut idx, mut weights) = (Vec::new(), Vec::new());
    for _ in 0..LO_MAX_STEPS {
        idx.clear();
        weights.clear();
        for i in 0..est.len() {
            let w = loss.weight(est.residual_sq(&best.model, i));
            if w > 0.0 {
                idx.push(i);
                weights.push(w);
            }
        }
        if idx.len() < E::MIN_REFIT {
            break;
        }
        let Some(model) = est.fit_weighted(&idx, &weights) else {
            break;
        };
        match score_below(est, model, consensus, best.cost) {
            Some(refit) => best = refit,
            None => break,
        }
    }
    best
}

/// Samples needed to draw one all-inlier sample of `sample_size` with
/// probability `confidence` when a fraction `inlier_ratio` are inliers.
fn needed_iterations(inlier_ratio: f64, sample_size: usize, confidence: f64, cap: usize) -> usize {
    let all_inliers = inlier_ratio.powi(i32::try_from(sample_size).unwrap_or(i32::MAX));
    if all_inliers >= 1.0 {
        return 0;
    }
    let denom = (1.0 - all_inliers).ln();
    if denom.is_nan() || denom >= 0.0 {
        return cap;
    }
    let k = ((1.0 - confidence).ln() / denom).ceil();
    if k.is_finite() && k >= 0.0 && k < cap as f64 {
        k as usize
    } else {
        cap
    }
}

/// Draws `k` distinct indices below `n` into `out` (`k <= n`).
fn sample_distinct(rng: &mut fastrand::Rng, n: usize, k: usize, out: &mut Vec<usize>) {
    out.clear();
    while out.len() < k {
        let i = rng.usize(0..n);
        if !out.contains(&i) {
            out.push(i);
        }
    }
}

/// [`run_with`] under MSAC at `threshold_sq`.
pub(crate) fn run<E: Estimator>(
    est: &E,
    cfg: &RobustConfig,
    threshold_sq: f64,
) -> Option<Scored<E::Model>> {
    run_with(est, cfg, &Consensus::msac(threshold_sq))
}

/// Runs the consensus and returns the best model, or `None` if no sample
/// gave a model. The caller has checked `cfg` and that `est.len() >= SAMPLE_SIZE`.
pub(crate) fn run_with<E: Estimator>(
    est: &E,
    cfg: &RobustConfig,
    consensus: &Consensus,
) -> Option<Scored<E::Model>> {
    let n = est.len();
    if n < E::SAMPLE_SIZE || E::SAMPLE_SIZE == 0 {
        return None;
    }
    let mut rng = fastrand::Rng::with_seed(cfg.seed);
    let mut sample = Vec::with_capacity(E::SAMPLE_SIZE);
    let mut candidates = Vec::new();
    let mut best: Option<Scored<E::Model>> = None;
    let mut needed = cfg.max_iterations;
    let mut iteration = 0;
    while iteration < needed.min(cfg.max_iterations) {
        iteration += 1;
        sample_distinct(&mut rng, n, E::SAMPLE_SIZE, &mut sample);
        candidates.clear();
        est.fit_minimal(&sample, &mut candidates);
        for model in candidates.drain(..) {
            let bound = best.as_ref().map_or(f64::INFINITY, |b| b.cost);
            let Some(scored) = score_below(est, model, consensus, bound) else {
                continue;
            };
            let improved = local_optimise(est, scored, consensus);
            needed = needed_iterations(
                improved.inliers as f64 / n as f64,
                E::SAMPLE_SIZE,
                cfg.confidence,
                cfg.max_iterations,
            );
            best = Some(improved);
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn iteration_count_follows_the_formula() {
        // 50 % inliers, 4-point samples, 99 %: log(0.01) / log(1 - 1/16) = 71.4 -> 72.
        assert_eq!(needed_iterations(0.5, 4, 0.99, 10_000), 72);
        assert_eq!(needed_iterations(1.0, 4, 0.99, 10_000), 0);
        assert_eq!(needed_iterations(0.0, 4, 0.99, 10_000), 10_000);
        assert_eq!(needed_iterations(0.01, 8, 0.99, 500), 500);
    }

    #[test]
    fn samples_are_distinct_and_in_range() {
        let mut rng = fastrand::Rng::with_seed(1);
        let mut s = Vec::new();
        for _ in 0..100 {
            sample_distinct(&mut rng, 6, 5, &mut s);
            let mut sorted = s.clone();
            sorted.sort_unstable();
            sorted.dedup();
            assert_eq!(sorted.len(), 5);
            assert!(s.iter().all(|&i| i < 6));
        }
    }
}
