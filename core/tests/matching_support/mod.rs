//! Shared by the matching tests: the brute-force reference (the whole
//! similarity matrix, first argmax of rows and columns, mutual check,
//! filters) and the exact similarity matrices it runs on.
#![allow(dead_code)]

use liftfeat_core::matching::MatchConfig;
use liftfeat_core::quant::QUANT_SCALE;

/// Brute force: S, first argmax of rows and columns, mutual check, filters.
pub fn naive(s: &[Vec<f32>], cfg: &MatchConfig) -> Vec<(u32, u32, f32)> {
    let n = s.len();
    let m = s.first().map_or(0, Vec::len);
    let argmax = |vals: &mut dyn Iterator<Item = f32>| -> Option<usize> {
        let mut best: Option<(usize, f32)> = None;
        for (k, v) in vals.enumerate() {
            if v.is_nan() || v == f32::NEG_INFINITY {
                continue;
            }
            if best.is_none_or(|(_, b)| v > b) {
                best = Some((k, v));
            }
        }
        best.map(|(k, _)| k)
    };
    let mut out = Vec::new();
    for i in 0..n {
        let Some(j) = argmax(&mut s[i].iter().copied()) else {
            continue;
        };
        if argmax(&mut (0..n).map(|r| s[r][j])) != Some(i) {
            continue;
        }
        let best = s[i][j];
        if cfg.min_cossim > 0.0 && best <= cfg.min_cossim {
            continue;
        }
        if cfg.ratio < 1.0 && m > 1 {
            let mut sorted: Vec<f32> = s[i].iter().copied().filter(|v| !v.is_nan()).collect();
            sorted.sort_by(|a, b| b.total_cmp(a));
            let second = sorted.get(1).copied().unwrap_or(f32::NEG_INFINITY);
            // The documented form of d(best) < ratio * d(second), d(s) = sqrt(2 - 2 s).
            if second != f32::NEG_INFINITY && 1.0 - best >= cfg.ratio * cfg.ratio * (1.0 - second) {
                continue;
            }
        }
        out.push((i as u32, j as u32, best));
    }
    out
}

pub fn sim_f32(a: &[f32], b: &[f32], dim: usize) -> Vec<Vec<f32>> {
    a.chunks_exact(dim)
        .map(|x| {
            b.chunks_exact(dim)
                .map(|y| x.iter().zip(y).map(|(p, q)| p * q).sum())
                .collect()
        })
        .collect()
}

/// Exact int8 similarities `dot / 127^2`.
pub fn i8_sim(a: &[i8], b: &[i8], dim: usize) -> Vec<Vec<f32>> {
    let unit = QUANT_SCALE * QUANT_SCALE;
    a.chunks_exact(dim)
        .map(|x| {
            b.chunks_exact(dim)
                .map(|y| {
                    x.iter()
                        .zip(y)
                        .map(|(&p, &q)| i32::from(p) * i32::from(q))
                        .sum::<i32>() as f32
                        / unit
                })
                .collect()
        })
        .collect()
}
