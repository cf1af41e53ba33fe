//! The instruction-set cap: every level this CPU has, forced, gives exactly
//! the brute-force matches; the cap is reported and parsed as documented.
#![allow(clippy::unwrap_used)] // Test helpers stop loudly on unexpected errors.

use std::sync::{Mutex, MutexGuard};

use liftfeat_core::matching::{
    active_isa_f32, active_isa_i8, collect_parts, host_supports, match_f32, match_i8, max_isa,
    set_max_isa, Isa, Match, MatchConfig, MatchPart, MatchWorkspace,
};
use liftfeat_core::quant::quantize;
use liftfeat_core::DESCRIPTOR_DIM;
use proptest::prelude::*;

mod matching_support;
use matching_support::{i8_sim, naive, sim_f32};

/// Denominator of the f32 test values: products and sums exact in f32.
const EXACT_STEP: f32 = 8.0;
/// Largest int8 dimension of the register-tiled kernels.
const MAX_TILED_I8_DIM: usize = 128;
/// Largest f32 dimension of the register-tiled kernels.
const MAX_TILED_F32_DIM: usize = 64;

/// The cap is process-wide: tests that set it take turns.
static CAP: Mutex<()> = Mutex::new(());

/// Holds the cap for one test; lifts it when dropped.
struct Capped(#[allow(dead_code)] MutexGuard<'static, ()>);

impl Capped {
    fn take() -> Self {
        Capped(
            CAP.lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner),
        )
    }
}

impl Drop for Capped {
    fn drop(&mut self) {
        set_max_isa(Isa::Avx512);
    }
}

/// Every level this CPU has, highest first (always ends with `Scalar`).
fn host_levels() -> Vec<Isa> {
    Isa::ALL.into_iter().filter(|&i| host_supports(i)).collect()
}

fn run_i8(a: &[i8], b: &[i8], dim: usize, cfg: &MatchConfig) -> Vec<(u32, u32, f32)> {
    let (n, m) = (a.len() / dim, b.len() / dim);
    let mut words = vec![0; MatchWorkspace::required_len(n, m)];
    let mut ws = MatchWorkspace::new(&mut words);
    let mut out = vec![Match::default(); n.min(m)];
    let k = match_i8(a, b, dim, cfg, &mut ws, &mut out).unwrap();
    out[..k].iter().map(|p| (p.i, p.j, p.similarity)).collect()
}

fn run_f32(a: &[f32], b: &[f32], dim: usize, cfg: &MatchConfig) -> Vec<(u32, u32, f32)> {
    let (n, m) = (a.len() / dim, b.len() / dim);
    let mut words = vec![0; MatchWorkspace::required_len(n, m)];
    let mut ws = MatchWorkspace::new(&mut words);
    let mut out = vec![Match::default(); n.min(m)];
    let k = match_f32(a, b, dim, cfg, &mut ws, &mut out).unwrap();
    out[..k].iter().map(|p| (p.i, p.j, p.similarity)).collect()
}

/// int8 matching in two row parts (the threaded path).
fn run_i8_parts(a: &[i8], b: &[i8], dim: usize, cfg: &MatchConfig) -> Vec<(u32, u32, f32)> {
    let (n, m) = (a.len() / dim, b.len() / dim);
    let (a0, a1) = a.split_at(n / 2 * dim);
    let mut w0 = vec![0; MatchWorkspace::required_len(n / 2, m)];
    let mut w1 = vec![0; MatchWorkspace::required_len(n - n / 2, m)];
    let mut parts = [
        MatchPart::new(MatchWorkspace::new(&mut w0)),
        MatchPart::new(MatchWorkspace::new(&mut w1)),
    ];
    parts[0].sweep_i8(a0, b, dim).unwrap();
    parts[1].sweep_i8(a1, b, dim).unwrap();
    let mut out = vec![Match::default(); n.min(m)];
    let k = collect_parts(&mut parts, cfg, &mut out).unwrap();
    out[..k].iter().map(|p| (p.i, p.j, p.similarity)).collect()
}

fn cfg_strategy() -> impl Strategy<Value = MatchConfig> {
    (
        prop_oneof![Just(0.0f32), 0.0f32..0.9],
        prop_oneof![Just(1.0f32), 0.5f32..1.0],
    )
        .prop_map(|(c, r)| MatchConfig::new().with_min_cossim(c).with_ratio(r))
}

/// `dim`-long rows, up to `max_rows`, from a small alphabet (many ties; the
/// 16-bit AVX2 tile's domain) or from the whole int8 range (past it).
fn i8_rows(dim: usize, max_rows: usize) -> impl Strategy<Value = Vec<i8>> {
    (0..=max_rows, any::<bool>()).prop_flat_map(move |(r, small)| {
        if small {
            proptest::collection::vec(-3i8..=3, r * dim).boxed()
        } else {
            proptest::collection::vec(any::<i8>(), r * dim).boxed()
        }
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Every int8 kernel this CPU has, forced by the cap, in one call and
    /// in row parts, over tiled and column-blocked dimensions.
    #[test]
    fn every_host_isa_matches_i8_brute_force(
        (dim, a, b) in prop_oneof![1usize..=MAX_TILED_I8_DIM, Just(DESCRIPTOR_DIM), Just(MAX_TILED_I8_DIM + 3)]
            .prop_flat_map(|d| (Just(d), i8_rows(d, 40), i8_rows(d, 70))),
        cfg in cfg_strategy(),
    ) {
        let want = naive(&i8_sim(&a, &b, dim), &cfg);
        let _cap = Capped::take();
        for isa in host_levels() {
            set_max_isa(isa);
            prop_assert_eq!(&run_i8(&a, &b, dim, &cfg), &want, "{} dim {}", isa, dim);
            prop_assert_eq!(&run_i8_parts(&a, &b, dim, &cfg), &want, "{} parts dim {}", isa, dim);
        }
    }

    /// Every f32 kernel this CPU has, forced by the cap.
    #[test]
    fn every_host_isa_matches_f32_brute_force(
        (dim, a, b) in prop_oneof![1usize..=MAX_TILED_F32_DIM, Just(MAX_TILED_F32_DIM + 5)]
            .prop_flat_map(|d| (Just(d), i8_rows(d, 40), i8_rows(d, 40))),
        cfg in cfg_strategy(),
    ) {
        let a: Vec<f32> = a.iter().map(|&v| f32::from(v % 4) / EXACT_STEP).collect();
        let b: Vec<f32> = b.iter().map(|&v| f32::from(v % 4) / EXACT_STEP).collect();
        let want = naive(&sim_f32(&a, &b, dim), &cfg);
        let _cap = Capped::take();
        for isa in host_levels() {
            set_max_isa(isa);
            prop_assert_eq!(&run_f32(&a, &b, dim, &cfg), &want, "{} dim {}", isa, dim);
        }
    }
}

/// Deterministic pseudo-random unit vectors (xorshift32).
fn unit_vectors(count: usize, dim: usize, mut state: u32) -> Vec<f32> {
    let mut v = Vec::with_capacity(count * dim);
    for _ in 0..count * dim {
        state ^= state << 13;
        state ^= state >> 17;
        state ^= state << 5;
        v.push(state as f32 / u32::MAX as f32 - 0.5);
    }
    for row in v.chunks_exact_mut(dim) {
        let norm = row.iter().map(|x| x * x).sum::<f32>().sqrt();
        row.iter_mut().for_each(|x| *x /= norm);
    }
    v
}

/// Quantized unit descriptors, the production input, over many panels and
/// row tiles and partial ones, at every level this CPU has.
#[test]
fn every_host_isa_matches_quantized_units() {
    let (n, m, dim) = (517, 1031, DESCRIPTOR_DIM);
    let mut qa = vec![0i8; n * dim];
    let mut qb = vec![0i8; m * dim];
    quantize(&unit_vectors(n, dim, 0x1357_9bdf), &mut qa).unwrap();
    quantize(&unit_vectors(m, dim, 0x2468_ace0), &mut qb).unwrap();
    let cfg = MatchConfig::default();
    let want = naive(&i8_sim(&qa, &qb, dim), &cfg);
    assert!(!want.is_empty());
    let _cap = Capped::take();
    for isa in host_levels() {
        set_max_isa(isa);
        assert_eq!(run_i8(&qa, &qb, dim, &cfg), want, "{isa}");
        assert_eq!(run_i8_parts(&qa, &qb, dim, &cfg), want, "{isa} parts");
    }
}

/// Deterministic int8 rows from the small alphabet `-3..=3` (many ties),
/// every `spike_every`-th row with one component of `spike` (xorshift32).
fn spiky_rows(count: usize, dim: usize, spike_every: usize, spike: i8, mut state: u32) -> Vec<i8> {
    let mut v = Vec::with_capacity(count * dim);
    for _ in 0..count * dim {
        state ^= state << 13;
        state ^= state >> 17;
        state ^= state << 5;
        v.push((state % 7) as i8 - 3);
    }
    for (r, row) in v.chunks_exact_mut(dim).enumerate() {
        if r % spike_every == 0 {
            row[r % dim] = if r % 2 == 0 { spike } else { -spike };
        }
    }
    v
}

/// Many column blocks, partial panels and row tiles, ties everywhere, and
/// rows of `a` inside and outside the range of the AVX2 tile's biased form
/// (`-64..64`), so register tiles of both forms meet the same columns; at
/// every level this CPU has, in one call and in row parts.
#[test]
fn every_host_isa_matches_ties_and_wide_components() {
    for (n, m, dim, every) in [
        (301, 1100, DESCRIPTOR_DIM, 7),
        (133, 700, 61, 3),
        (90, 530, 124, 11),
    ] {
        for spike in [64i8, -64, 100, 127] {
            let a = spiky_rows(n, dim, every, spike, 0x1357_9bdf ^ dim as u32);
            let b = spiky_rows(m, dim, every + 2, spike, 0x2468_ace0 ^ n as u32);
            for cfg in [
                MatchConfig::default(),
                MatchConfig::new().with_min_cossim(0.0).with_ratio(1.0),
            ] {
                let want = naive(&i8_sim(&a, &b, dim), &cfg);
                let _cap = Capped::take();
                for isa in host_levels() {
                    set_max_isa(isa);
                    assert_eq!(
                        run_i8(&a, &b, dim, &cfg),
                        want,
                        "{isa} n {n} m {m} dim {dim} spike {spike}"
                    );
                    assert_eq!(
                        run_i8_parts(&a, &b, dim, &cfg),
                        want,
                        "{isa} parts dim {dim}"
                    );
                }
            }
        }
    }
}

/// The reported level is what the cap allows and the CPU has: the capped
/// level itself where the CPU has it (int8 `dim <= 128`), scalar past the
/// tiled dimensions on x86-64.
#[test]
fn active_isa_follows_the_cap() {
    let _cap = Capped::take();
    assert!(host_supports(Isa::Scalar));
    for cap in Isa::ALL {
        set_max_isa(cap);
        assert_eq!(max_isa(), cap);
        for isa in [
            active_isa_i8(DESCRIPTOR_DIM),
            active_isa_f32(DESCRIPTOR_DIM),
        ] {
            assert!(cap.allows(isa), "cap {cap} gave {isa}");
            assert!(host_supports(isa), "cap {cap} gave unsupported {isa}");
        }
        if host_supports(cap) && matches!(cap, Isa::Avx2 | Isa::Avx512 | Isa::Scalar) {
            assert_eq!(active_isa_i8(DESCRIPTOR_DIM), cap);
        }
        if cfg!(target_arch = "x86_64") {
            assert_eq!(active_isa_i8(MAX_TILED_I8_DIM + 1), Isa::Scalar);
        }
    }
    set_max_isa(Isa::Scalar);
    assert_eq!(active_isa_f32(DESCRIPTOR_DIM), Isa::Scalar);
}

#[test]
fn isa_names_parse_exactly() {
    for (isa, name) in Isa::ALL.into_iter().zip(Isa::NAMES) {
        assert_eq!(isa.name(), name);
        assert_eq!(name.parse::<Isa>(), Ok(isa));
        assert_eq!(isa.to_string(), name);
    }
    for bad in ["", "AVX2", "avx", "sse2", "avx512vnni", " neon", "scalar\n"] {
        let err = Isa::parse(bad).unwrap_err();
        assert_eq!(
            err.to_string(),
            "unknown instruction set: expected one of avx512, avx2, neon, scalar (lowercase)",
            "{bad:?}"
        );
    }
}

#[test]
fn cap_levels_are_ordered() {
    assert!(Isa::Avx512.allows(Isa::Avx2) && Isa::Avx512.allows(Isa::Neon));
    assert!(Isa::Avx2.allows(Isa::Scalar) && !Isa::Avx2.allows(Isa::Avx512));
    assert!(Isa::Neon.allows(Isa::Avx2) && !Isa::Scalar.allows(Isa::Neon));
}
