//! MNN matching against a brute-force similarity matrix and argmax.
#![allow(clippy::unwrap_used)] // Test helpers stop loudly on unexpected errors.

use liftfeat_core::error::{CapacityError, Error};
use liftfeat_core::matching::{
    match_f32, match_i8, Match, MatchConfig, MatchWorkspace, MAX_I8_DIM,
};
use liftfeat_core::quant::quantize;
use liftfeat_core::DESCRIPTOR_DIM;
use proptest::prelude::*;

mod matching_support;
use matching_support::{i8_sim, naive, sim_f32};

/// Denominator of the f32 test values: their products and sums are exact in
/// f32, so every summation order gives the same similarities (and ties).
const EXACT_STEP: f32 = 8.0;

fn run_f32(a: &[f32], b: &[f32], dim: usize, cfg: &MatchConfig) -> Vec<(u32, u32, f32)> {
    let (n, m) = (a.len() / dim, b.len() / dim);
    let mut words = vec![0; MatchWorkspace::required_len(n, m)];
    let mut ws = MatchWorkspace::new(&mut words);
    let mut out = vec![Match::default(); n.min(m)];
    let k = match_f32(a, b, dim, cfg, &mut ws, &mut out).unwrap();
    out[..k].iter().map(|p| (p.i, p.j, p.similarity)).collect()
}

fn run_i8(a: &[i8], b: &[i8], dim: usize, cfg: &MatchConfig) -> Vec<(u32, u32, f32)> {
    let (n, m) = (a.len() / dim, b.len() / dim);
    let mut words = vec![0; MatchWorkspace::required_len(n, m)];
    let mut ws = MatchWorkspace::new(&mut words);
    let mut out = vec![Match::default(); n.min(m)];
    let k = match_i8(a, b, dim, cfg, &mut ws, &mut out).unwrap();
    out[..k].iter().map(|p| (p.i, p.j, p.similarity)).collect()
}

fn cfg_strategy() -> impl Strategy<Value = MatchConfig> {
    (
        prop_oneof![Just(0.0f32), 0.0f32..0.9],
        prop_oneof![Just(1.0f32), 0.5f32..1.0],
    )
        .prop_map(|(c, r)| MatchConfig::new().with_min_cossim(c).with_ratio(r))
}

fn dim_strategy() -> impl Strategy<Value = usize> {
    prop_oneof![1usize..20, Just(DESCRIPTOR_DIM)]
}

/// Random rows of `dim` values from a small alphabet, so ties are common.
fn rows(dim: usize, max_rows: usize) -> impl Strategy<Value = Vec<i8>> {
    (0..=max_rows).prop_flat_map(move |r| proptest::collection::vec(-3i8..=3, r * dim))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn f32_matches_brute_force((dim, a, b) in dim_strategy().prop_flat_map(|d| (Just(d), rows(d, 40), rows(d, 40))),
                               cfg in cfg_strategy()) {
        let a: Vec<f32> = a.iter().map(|&v| f32::from(v) / EXACT_STEP).collect();
        let b: Vec<f32> = b.iter().map(|&v| f32::from(v) / EXACT_STEP).collect();
        prop_assert_eq!(run_f32(&a, &b, dim, &cfg), naive(&sim_f32(&a, &b, dim), &cfg));
    }

    #[test]
    fn i8_matches_brute_force((dim, a, b) in dim_strategy().prop_flat_map(|d| (Just(d), rows(d, 40), rows(d, 40))),
                              cfg in cfg_strategy()) {
        prop_assert_eq!(run_i8(&a, &b, dim, &cfg), naive(&i8_sim(&a, &b, dim), &cfg));
    }

    /// Every int8 value (the VNNI kernel biases rows by 128: -128 and 127
    /// are its edge cases) and every tiled dimension.
    #[test]
    fn i8_full_range_matches_brute_force(
        (dim, a, b) in (1usize..=128).prop_flat_map(|d| (
            Just(d),
            (0..=40usize).prop_flat_map(move |r| proptest::collection::vec(any::<i8>(), r * d)),
            (0..=70usize).prop_flat_map(move |r| proptest::collection::vec(any::<i8>(), r * d)),
        )),
        cfg in cfg_strategy()) {
        prop_assert_eq!(run_i8(&a, &b, dim, &cfg), naive(&i8_sim(&a, &b, dim), &cfg));
    }
}

/// Several column blocks and partial tiles, extreme values: 300 x 250 at
/// dims 64 and 127.
#[test]
fn i8_many_blocks_match_brute_force() {
    let mut state = 0x1357_9bdfu32;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 17;
        state ^= state << 5;
        (state >> 24) as u8 as i8
    };
    for dim in [DESCRIPTOR_DIM, 127] {
        let a: Vec<i8> = (0..300 * dim).map(|_| next()).collect();
        let b: Vec<i8> = (0..250 * dim).map(|_| next()).collect();
        let cfg = MatchConfig::default();
        let got = run_i8(&a, &b, dim, &cfg);
        assert!(!got.is_empty(), "no matches at dim {dim}");
        assert_eq!(got, naive(&i8_sim(&a, &b, dim), &cfg), "dim {dim}");
    }
}

#[test]
fn ties_go_to_the_lowest_index() {
    // Every pair has similarity 1: row 0 and column 0 win.
    let a = [1.0, 0.0, 1.0, 0.0];
    let b = [1.0, 0.0, 1.0, 0.0, 1.0, 0.0];
    assert_eq!(
        run_f32(&a, &b, 2, &MatchConfig::default()),
        vec![(0, 0, 1.0)]
    );
    assert_eq!(
        run_i8(
            &[127, 0, 127, 0],
            &[127, 0, 127, 0],
            2,
            &MatchConfig::default()
        ),
        vec![(0, 0, 1.0)]
    );
}

#[test]
fn nan_never_wins() {
    let a = [f32::NAN, 0.0, 1.0, 0.0, 0.0, 1.0];
    let b = [1.0, 0.0, f32::NAN, f32::NAN, 0.0, 1.0];
    // Row 0 is all NaN, column 1 is all NaN: neither matches.
    assert_eq!(
        run_f32(&a, &b, 2, &MatchConfig::default()),
        vec![(1, 0, 1.0), (2, 2, 1.0)]
    );
}

#[test]
fn nan_rows_at_tile_starts_do_not_hide_the_rows_after_them() {
    // 12 rows, 32 columns: rows 0, 4 and 8 (the first row of each 4-row
    // register tile) are NaN; the rows after them must still win columns.
    let (n, m, dim) = (12, 32, 2);
    let mut state = 0x2468_ace1u32;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 17;
        state ^= state << 5;
        f32::from((state % 7) as u8) - 3.0
    };
    let mut a: Vec<f32> = (0..n * dim).map(|_| next()).collect();
    for r in [0, 4, 8] {
        a[r * dim] = f32::NAN;
    }
    let b: Vec<f32> = (0..m * dim).map(|_| next()).collect();
    let cfg = MatchConfig::default();
    let got = run_f32(&a, &b, dim, &cfg);
    assert!(!got.is_empty());
    assert_eq!(got, naive(&sim_f32(&a, &b, dim), &cfg));
}

#[test]
fn empty_sides_and_unequal_sizes() {
    let cfg = MatchConfig::default();
    assert!(run_f32(&[], &[1.0, 0.0], 2, &cfg).is_empty());
    assert!(run_f32(&[1.0, 0.0], &[], 2, &cfg).is_empty());
    assert!(run_i8(&[], &[], 2, &cfg).is_empty());
    let a = [1.0, 0.0, 0.0, 1.0, 0.6, 0.8];
    assert_eq!(run_f32(&a, &[0.0, 1.0], 2, &cfg), vec![(1, 0, 1.0)]);
}

#[test]
fn filters() {
    let a = [1.0, 0.0, 0.0, 1.0];
    let b = [0.8, 0.6, 0.0, 1.0];
    let all = run_f32(&a, &b, 2, &MatchConfig::default());
    assert_eq!(all, vec![(0, 0, 0.8), (1, 1, 1.0)]);
    assert_eq!(
        run_f32(&a, &b, 2, &MatchConfig::new().with_min_cossim(0.8)),
        vec![(1, 1, 1.0)]
    );
    // Row 1: best 1.0 (d = 0), second 0.6 (d = 0.894): passes any ratio.
    // Row 0: best 0.8 (d = 0.632), second 0.0 (d = 1.414): passes 0.5, fails 0.4.
    assert_eq!(run_f32(&a, &b, 2, &MatchConfig::new().with_ratio(0.5)), all);
    assert_eq!(
        run_f32(&a, &b, 2, &MatchConfig::new().with_ratio(0.4)),
        vec![(1, 1, 1.0)]
    );
}

#[test]
fn errors() {
    let cfg = MatchConfig::default();
    let mut words = [0u32; MatchWorkspace::required_len(2, 2)];
    let mut out = [Match::default(); 2];
    let a = [1.0, 0.0, 0.0, 1.0];
    let mut ws = MatchWorkspace::new(&mut words[..5]);
    assert_eq!(
        match_f32(&a, &a, 2, &cfg, &mut ws, &mut out),
        Err(Error::Capacity(CapacityError {
            what: "match workspace words",
            needed: 10,
            capacity: 5
        }))
    );
    let mut ws = MatchWorkspace::new(&mut words);
    assert_eq!(
        match_f32(&a, &a, 2, &cfg, &mut ws, &mut out[..1]),
        Err(Error::Capacity(CapacityError {
            what: "matches",
            needed: 2,
            capacity: 1
        }))
    );
    assert!(matches!(
        match_f32(&a, &a, 0, &cfg, &mut ws, &mut out),
        Err(Error::Shape(_))
    ));
    assert!(matches!(
        match_f32(&a, &a[..3], 2, &cfg, &mut ws, &mut out),
        Err(Error::Shape(_))
    ));
    assert!(matches!(
        match_i8(&[], &[], MAX_I8_DIM + 1, &cfg, &mut ws, &mut out),
        Err(Error::Shape(_))
    ));
    let bad = MatchConfig::new().with_ratio(0.0);
    assert!(matches!(
        match_f32(&a, &a, 2, &bad, &mut ws, &mut out),
        Err(Error::Config(_))
    ));
    let bad = MatchConfig::new().with_min_cossim(f32::NAN);
    assert!(matches!(
        match_i8(&[1, 0], &[1, 0], 2, &bad, &mut ws, &mut out),
        Err(Error::Config(_))
    ));
}

/// Deterministic pseudo-random unit vectors (xorshift32).
fn unit_vectors(count: usize, dim: usize, mut state: u32) -> Vec<f32> {
    let mut v: Vec<f32> = (0..count * dim)
        .map(|_| {
            state ^= state << 13;
            state ^= state >> 17;
            state ^= state << 5;
            state as f32 / u32::MAX as f32 - 0.5
        })
        .collect();
    for row in v.chunks_exact_mut(dim) {
        let norm = row.iter().map(|x| x * x).sum::<f32>().sqrt();
        row.iter_mut().for_each(|x| *x /= norm);
    }
    v
}

/// Fraction of f32 matches that int8 matching also finds.
fn agreement(a: &[f32], b: &[f32]) -> (usize, usize, f64, f32) {
    let (mut qa, mut qb) = (vec![0i8; a.len()], vec![0i8; b.len()]);
    quantize(a, &mut qa).unwrap();
    quantize(b, &mut qb).unwrap();
    let cfg = MatchConfig::default();
    let f = run_f32(a, b, DESCRIPTOR_DIM, &cfg);
    let q = run_i8(&qa, &qb, DESCRIPTOR_DIM, &cfg);
    let both: Vec<(f32, f32)> = f
        .iter()
        .filter_map(|m| {
            q.iter()
                .find(|p| (p.0, p.1) == (m.0, m.1))
                .map(|p| (m.2, p.2))
        })
        .collect();
    let max_sim_err = both
        .iter()
        .map(|(x, y)| (x - y).abs())
        .fold(0.0f32, f32::max);
    (
        f.len(),
        q.len(),
        both.len() as f64 / f.len() as f64,
        max_sim_err,
    )
}

/// int8 vs f32 on 1000 x 1000 random unit descriptors (dim 64): independent
/// sets (hard: many near-ties) and perturbed copies (true matches). The
/// measured numbers are stated in MATCHING.md; this asserts floors below them.
#[test]
fn int8_agrees_with_f32() {
    const COUNT: usize = 1000;
    const RANDOM_FLOOR: f64 = 0.93;
    const PERTURBED_FLOOR: f64 = 0.99;
    const NOISE: f32 = 0.6;
    let a = unit_vectors(COUNT, DESCRIPTOR_DIM, 0x2545_f491);
    let noise = unit_vectors(COUNT, DESCRIPTOR_DIM, 0x9e37_79b9);
    let random = agreement(&a, &noise);
    let mut b: Vec<f32> = a.iter().zip(&noise).map(|(x, n)| x + NOISE * n).collect();
    for row in b.chunks_exact_mut(DESCRIPTOR_DIM) {
        let norm = row.iter().map(|x| x * x).sum::<f32>().sqrt();
        row.iter_mut().for_each(|x| *x /= norm);
    }
    let perturbed = agreement(&a, &b);
    println!("random (f32 matches, int8 matches, agreement, max |sim diff|): {random:?}");
    println!("perturbed (f32 matches, int8 matches, agreement, max |sim diff|): {perturbed:?}");
    assert!(random.2 >= RANDOM_FLOOR, "random agreement {random:?}");
    assert!(
        perturbed.2 >= PERTURBED_FLOOR,
        "perturbed agreement {perturbed:?}"
    );
}

/// Quantized unit descriptors (the x86 16-bit tile's domain) over several
/// column blocks, partial tiles and odd dimensions.
#[test]
fn i8_quantized_units_match_brute_force() {
    for (dim, seed) in [
        (DESCRIPTOR_DIM, 0x2468_ace1u32),
        (37, 0x1111_2223),
        (128, 0x5555_0001),
    ] {
        let mut qa = vec![0i8; 301 * dim];
        let mut qb = vec![0i8; 259 * dim];
        quantize(&unit_vectors(301, dim, seed), &mut qa).unwrap();
        quantize(&unit_vectors(259, dim, seed ^ 0xffff), &mut qb).unwrap();
        let cfg = MatchConfig::default();
        let got = run_i8(&qa, &qb, dim, &cfg);
        assert!(!got.is_empty(), "no matches at dim {dim}");
        assert_eq!(got, naive(&i8_sim(&qa, &qb, dim), &cfg), "dim {dim}");
    }
}

/// Norms at and past the limit of 16-bit partial sums (`|a| |b| <= 32767`),
/// and `-128` in `b`: a kernel that took these without its guard would wrap
/// the sums and pick other matches.
#[test]
fn i8_norms_past_the_16_bit_limit_match_brute_force() {
    let dim = DESCRIPTOR_DIM;
    let spike = |width: usize, v: i8, at: usize| -> Vec<i8> {
        let mut x = vec![0i8; dim];
        for k in 0..width {
            x[(at + k) % dim] = v;
        }
        x
    };
    // Two 127s: dot 32258, just inside; three: 48387, past it; -128 spikes.
    for (width, v) in [
        (2usize, 127i8),
        (3, 127),
        (4, 127),
        (2, -128),
        (64, 127),
        (64, -128),
    ] {
        let mut a = Vec::new();
        let mut b = Vec::new();
        for r in 0..40 {
            a.extend(spike(width, v, r));
            a.extend(spike(1, 1 + r as i8, r + 7));
            b.extend(spike(width, if r % 2 == 0 { v } else { -v.max(-127) }, r));
            b.extend(spike(width, 3, r + 1));
        }
        let cfg = MatchConfig::new().with_min_cossim(0.0).with_ratio(1.0);
        let got = run_i8(&a, &b, dim, &cfg);
        assert_eq!(
            got,
            naive(&i8_sim(&a, &b, dim), &cfg),
            "width {width}, value {v}"
        );
    }
}
