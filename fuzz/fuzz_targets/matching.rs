//! Mutual nearest neighbour matching on arbitrary f32 and int8 descriptors,
//! dimensions, set sizes, filters and buffer lengths.
//!
//! Checks: no panic; on success the matches are ordered by `i`, use each `i`
//! and `j` once, lie in range and pass the filters; for int8 without
//! filters (exact integer arithmetic) they equal a brute-force MNN; the
//! same match cut into two row parts (`MatchPart`, `collect_parts`) gives
//! exactly the one-call matches.
#![no_main]

use arbitrary::{Result, Unstructured};
use libfuzzer_sys::fuzz_target;
use liftfeat_core::matching::{
    collect_parts, match_f32, match_i8, Match, MatchConfig, MatchPart, MatchWorkspace,
};
use liftfeat_core::quant::QUANT_SCALE;
use liftfeat_core::Error;
use liftfeat_core::DESCRIPTOR_DIM;

/// Largest set size drawn.
const MAX_SET: usize = 40;
/// Dimensions up to this are drawn (covers the 64-wide kernels).
const MAX_DIM: usize = DESCRIPTOR_DIM + 8;

fn float(u: &mut Unstructured<'_>) -> Result<f32> {
    Ok(if u.ratio(1, 5)? {
        f32::from_bits(u.arbitrary()?)
    } else {
        f32::from(u.int_in_range::<i8>(-100..=100)?) / 100.0
    })
}

fn config(u: &mut Unstructured<'_>) -> Result<MatchConfig> {
    let pick = |u: &mut Unstructured<'_>, off: f32| -> Result<f32> {
        Ok(match u.int_in_range(0..=3u8)? {
            0 => f32::from_bits(u.arbitrary()?),
            1 => u.int_in_range(0..=100u8)? as f32 / 100.0,
            _ => off,
        })
    };
    Ok(MatchConfig::new()
        .with_min_cossim(pick(u, 0.0)?)
        .with_ratio(pick(u, 1.0)?))
}

/// Structural checks valid for both kernels.
fn check(matches: &[Match], n: usize, m: usize, cfg: &MatchConfig) {
    let mut used = vec![false; m];
    for w in matches.windows(2) {
        assert!(w[0].i < w[1].i, "order {w:?}");
    }
    for p in matches {
        let (i, j) = (p.i as usize, p.j as usize);
        assert!(i < n && j < m, "{p:?} out of {n} x {m}");
        assert!(!used[j], "column {j} matched twice");
        used[j] = true;
        assert!(!p.similarity.is_nan(), "{p:?}");
        if cfg.min_cossim_on() {
            assert!(
                p.similarity > cfg.min_cossim || !cfg.min_cossim.is_finite(),
                "{p:?}"
            );
        }
    }
}

/// Brute-force MNN on int8 (exact dot products, ties to the lowest index).
fn brute_i8(a: &[i8], b: &[i8], dim: usize) -> Vec<(u32, u32)> {
    let dot = |i: usize, j: usize| -> i32 {
        a[i * dim..][..dim]
            .iter()
            .zip(&b[j * dim..][..dim])
            .map(|(&x, &y)| i32::from(x) * i32::from(y))
            .sum()
    };
    let (n, m) = (a.len() / dim, b.len() / dim);
    if n == 0 || m == 0 {
        return Vec::new();
    }
    let argmax = |len: usize, f: &dyn Fn(usize) -> i32| {
        (0..len).fold(0, |best, k| if f(k) > f(best) { k } else { best })
    };
    (0..n)
        .filter_map(|i| {
            let j = argmax(m, &|j| dot(i, j));
            (argmax(n, &|k| dot(k, j)) == i).then_some((i as u32, j as u32))
        })
        .collect()
}

/// Matches `a` against `b` in two row parts cut after row `cut`.
fn in_parts<T: Copy>(
    a: &[T],
    b: &[T],
    dim: usize,
    cut: usize,
    cfg: &MatchConfig,
    sweep: impl Fn(&mut MatchPart<'_>, &[T], &[T], usize) -> core::result::Result<(), Error>,
) -> Vec<Match> {
    let (n, m) = (a.len() / dim, b.len() / dim);
    let (top, bottom) = a.split_at(cut.min(n) * dim);
    let mut w0 = vec![0u32; MatchWorkspace::required_len(top.len() / dim, m)];
    let mut w1 = vec![0u32; MatchWorkspace::required_len(bottom.len() / dim, m)];
    let mut parts = [
        MatchPart::new(MatchWorkspace::new(&mut w0)),
        MatchPart::new(MatchWorkspace::new(&mut w1)),
    ];
    sweep(&mut parts[0], top, b, dim).expect("valid top part");
    sweep(&mut parts[1], bottom, b, dim).expect("valid bottom part");
    let mut out = vec![Match::default(); n.min(m)];
    let k = collect_parts(&mut parts, cfg, &mut out).expect("parts collect");
    out.truncate(k);
    out
}

fn run(u: &mut Unstructured<'_>) -> Result<()> {
    let dim = u.int_in_range(0..=MAX_DIM)?;
    let (n, m) = (u.int_in_range(0..=MAX_SET)?, u.int_in_range(0..=MAX_SET)?);
    // A length off by one now and then, to hit the shape checks.
    let skew = |u: &mut Unstructured<'_>| -> Result<usize> { Ok(usize::from(u.ratio(1, 16)?)) };
    let (la, lb) = (n * dim + skew(u)?, m * dim + skew(u)?);
    let cfg = config(u)?;
    let mut words =
        vec![0u32; MatchWorkspace::required_len(n, m).saturating_sub(usize::from(u.ratio(1, 16)?))];
    let mut out = vec![Match::default(); n.min(m).saturating_sub(usize::from(u.ratio(1, 8)?))];
    let mut ws = MatchWorkspace::new(&mut words);
    if u.arbitrary()? {
        let a: Vec<f32> = (0..la).map(|_| float(u)).collect::<Result<_>>()?;
        let b: Vec<f32> = (0..lb).map(|_| float(u)).collect::<Result<_>>()?;
        if let Ok(k) = match_f32(&a, &b, dim, &cfg, &mut ws, &mut out) {
            check(&out[..k], n, m, &cfg);
            let cut = u.int_in_range(0..=n)?;
            let parts = in_parts(&a, &b, dim, cut, &cfg, |p, x, y, d| p.sweep_f32(x, y, d));
            assert_eq!(parts, &out[..k], "f32 parts cut at {cut}");
        }
    } else {
        let a: Vec<i8> = (0..la).map(|_| u.arbitrary()).collect::<Result<_>>()?;
        let b: Vec<i8> = (0..lb).map(|_| u.arbitrary()).collect::<Result<_>>()?;
        if let Ok(k) = match_i8(&a, &b, dim, &cfg, &mut ws, &mut out) {
            check(&out[..k], n, m, &cfg);
            let cut = u.int_in_range(0..=n)?;
            let parts = in_parts(&a, &b, dim, cut, &cfg, |p, x, y, d| p.sweep_i8(x, y, d));
            assert_eq!(parts, &out[..k], "int8 parts cut at {cut}");
            if !cfg.min_cossim_on() && !cfg.ratio_on() {
                let got: Vec<(u32, u32)> = out[..k].iter().map(|p| (p.i, p.j)).collect();
                assert_eq!(got, brute_i8(&a, &b, dim), "dim {dim}, {n} x {m}");
                for p in &out[..k] {
                    let dot: i32 = a[p.i as usize * dim..][..dim]
                        .iter()
                        .zip(&b[p.j as usize * dim..][..dim])
                        .map(|(&x, &y)| i32::from(x) * i32::from(y))
                        .sum();
                    assert_eq!(
                        p.similarity,
                        dot as f32 / (QUANT_SCALE * QUANT_SCALE),
                        "{p:?}"
                    );
                }
            }
        }
    }
    Ok(())
}

fuzz_target!(|data: &[u8]| {
    let _ = run(&mut Unstructured::new(data));
});
