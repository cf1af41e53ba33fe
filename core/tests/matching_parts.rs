//! Row-split matching ([`MatchPart`], [`collect_parts`]) gives exactly the
//! matches of one `match_f32` / `match_i8` call, for any cut of the rows.
#![allow(clippy::unwrap_used)] // Test helpers stop loudly on unexpected errors.

use liftfeat_core::error::{CapacityError, Error};
use liftfeat_core::matching::{
    collect_parts, match_f32, match_i8, Match, MatchConfig, MatchPart, MatchWorkspace, MAX_I8_DIM,
};
use liftfeat_core::DESCRIPTOR_DIM;
use proptest::prelude::*;

/// Denominator of the f32 test values: exact products and sums, so ties
/// are the same in every summation order.
const EXACT_STEP: f32 = 8.0;

/// Descriptor sets as the element slices of one type.
trait Elem: Copy {
    fn whole(a: &[Self], b: &[Self], dim: usize, cfg: &MatchConfig) -> Result<Vec<Match>, Error>;
    fn sweep(part: &mut MatchPart<'_>, a: &[Self], b: &[Self], dim: usize) -> Result<(), Error>;
}

/// `Elem` for a type, its one-call matcher and its part sweep.
macro_rules! elem {
    ($t:ty, $whole:ident, $sweep:ident) => {
        impl Elem for $t {
            fn whole(
                a: &[$t],
                b: &[$t],
                dim: usize,
                cfg: &MatchConfig,
            ) -> Result<Vec<Match>, Error> {
                let (n, m) = (a.len() / dim, b.len() / dim);
                let mut words = vec![0; MatchWorkspace::required_len(n, m)];
                let mut out = vec![Match::default(); n.min(m)];
                let k = $whole(
                    a,
                    b,
                    dim,
                    cfg,
                    &mut MatchWorkspace::new(&mut words),
                    &mut out,
                )?;
                out.truncate(k);
                Ok(out)
            }
            fn sweep(
                part: &mut MatchPart<'_>,
                a: &[$t],
                b: &[$t],
                dim: usize,
            ) -> Result<(), Error> {
                part.$sweep(a, b, dim)
            }
        }
    };
}
elem!(f32, match_f32, sweep_f32);
elem!(i8, match_i8, sweep_i8);

/// Matches `a` against `b` in parts of `cuts` rows each (the last part takes the rest).
fn split<E: Elem>(
    a: &[E],
    b: &[E],
    dim: usize,
    cuts: &[usize],
    cfg: &MatchConfig,
) -> Result<Vec<Match>, Error> {
    let (n, m) = (a.len() / dim, b.len() / dim);
    let mut ranges = Vec::new();
    let mut start = 0;
    for &c in cuts {
        let end = (start + c).min(n);
        ranges.push(start..end);
        start = end;
    }
    ranges.push(start..n);
    let mut words: Vec<Vec<u32>> = ranges
        .iter()
        .map(|r| vec![0; MatchWorkspace::required_len(r.len(), m)])
        .collect();
    let mut parts: Vec<MatchPart<'_>> = words
        .iter_mut()
        .map(|w| MatchPart::new(MatchWorkspace::new(w)))
        .collect();
    for (part, r) in parts.iter_mut().zip(&ranges) {
        E::sweep(part, &a[r.start * dim..r.end * dim], b, dim)?;
    }
    let mut out = vec![Match::default(); n.min(m)];
    let k = collect_parts(&mut parts, cfg, &mut out)?;
    out.truncate(k);
    Ok(out)
}

fn cfg_strategy() -> impl Strategy<Value = MatchConfig> {
    (
        prop_oneof![Just(0.0f32), 0.0f32..0.9],
        prop_oneof![Just(1.0f32), 0.5f32..1.0],
    )
        .prop_map(|(c, r)| MatchConfig::new().with_min_cossim(c).with_ratio(r))
}

/// A dimension, two sets of rows from a small alphabet (ties are common),
/// and row cuts (zero-row parts included).
fn case() -> impl Strategy<Value = (usize, Vec<i8>, Vec<i8>, Vec<usize>)> {
    prop_oneof![1usize..20, Just(DESCRIPTOR_DIM)].prop_flat_map(|d| {
        let set = move |max: usize| {
            (0..=max).prop_flat_map(move |r| proptest::collection::vec(-3i8..=3, r * d))
        };
        (
            Just(d),
            set(60),
            set(60),
            proptest::collection::vec(0usize..30, 0..5),
        )
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn f32_parts_equal_one_call((dim, a, b, cuts) in case(), cfg in cfg_strategy()) {
        let a: Vec<f32> = a.iter().map(|&v| f32::from(v) / EXACT_STEP).collect();
        let b: Vec<f32> = b.iter().map(|&v| f32::from(v) / EXACT_STEP).collect();
        prop_assert_eq!(split(&a, &b, dim, &cuts, &cfg).unwrap(), f32::whole(&a, &b, dim, &cfg).unwrap());
    }

    #[test]
    fn i8_parts_equal_one_call((dim, a, b, cuts) in case(), cfg in cfg_strategy()) {
        prop_assert_eq!(split(&a, &b, dim, &cuts, &cfg).unwrap(), i8::whole(&a, &b, dim, &cfg).unwrap());
    }
}

/// Identical rows in different parts: the column goes to the lowest row,
/// as in one sweep.
#[test]
fn ties_across_parts_go_to_the_lowest_row() {
    let a = [1i8, 0, 1, 0, 1, 0];
    let b = [1i8, 0];
    let cfg = MatchConfig::default();
    let got = split(&a, &b, 2, &[1, 1], &cfg).unwrap();
    assert_eq!(got, i8::whole(&a, &b, 2, &cfg).unwrap());
    assert_eq!((got[0].i, got[0].j), (0, 0));
    let got = split(&a, &b, 2, &[0, 2], &cfg).unwrap();
    assert_eq!((got.len(), got[0].i), (1, 0));
}

#[test]
fn unswept_mixed_and_short_parts_are_errors() {
    let a = [1.0f32, 0.0, 0.0, 1.0];
    let b = [0.0f32, 1.0];
    let cfg = MatchConfig::default();
    let mut out = [Match::default(); 2];

    let mut w = vec![0; MatchWorkspace::required_len(2, 1)];
    let mut parts = [MatchPart::new(MatchWorkspace::new(&mut w))];
    assert!(matches!(
        collect_parts(&mut parts, &cfg, &mut out),
        Err(Error::Config(_))
    ));

    let (mut w0, mut w1) = (vec![0; 8], vec![0; 8]);
    let mut parts = [
        MatchPart::new(MatchWorkspace::new(&mut w0)),
        MatchPart::new(MatchWorkspace::new(&mut w1)),
    ];
    parts[0].sweep_f32(&a, &b, 2).unwrap();
    parts[1].sweep_i8(&[1, 0], &[0, 1], 2).unwrap();
    assert!(matches!(
        collect_parts(&mut parts, &cfg, &mut out),
        Err(Error::Config(_))
    ));
    parts[1]
        .sweep_f32(&a[..2], &[0.0, 1.0, 1.0, 0.0], 2)
        .unwrap();
    assert!(matches!(
        collect_parts(&mut parts, &cfg, &mut out),
        Err(Error::Config(_))
    ));

    let mut small = vec![0; MatchWorkspace::required_len(2, 1) - 1];
    let mut part = MatchPart::new(MatchWorkspace::new(&mut small));
    let err = part.sweep_f32(&a, &b, 2).unwrap_err();
    assert!(matches!(
        err,
        Error::Capacity(CapacityError { needed: 8, .. })
    ));
    assert_eq!(part.rows(), 0);
    assert!(matches!(
        part.sweep_f32(&a[..3], &b, 2),
        Err(Error::Shape(_))
    ));
    let wide = vec![0i8; MAX_I8_DIM + 1];
    assert!(matches!(
        part.sweep_i8(&wide, &wide, MAX_I8_DIM + 1),
        Err(Error::Shape(_))
    ));
}

#[test]
fn too_small_output_reports_the_total() {
    let a = [1i8, 0, 0, 1];
    let b = [0i8, 1, 1, 0];
    let mut out = [Match::default(); 1];
    let (mut w0, mut w1) = (vec![0; 8], vec![0; 8]);
    let mut parts = [
        MatchPart::new(MatchWorkspace::new(&mut w0)),
        MatchPart::new(MatchWorkspace::new(&mut w1)),
    ];
    parts[0].sweep_i8(&a[..2], &b, 2).unwrap();
    parts[1].sweep_i8(&a[2..], &b, 2).unwrap();
    let err = collect_parts(&mut parts, &MatchConfig::default(), &mut out).unwrap_err();
    assert!(matches!(
        err,
        Error::Capacity(CapacityError {
            needed: 2,
            capacity: 1,
            ..
        })
    ));
}

#[test]
fn no_parts_or_empty_b_give_no_matches() {
    let mut out = [Match::default(); 1];
    assert_eq!(
        collect_parts(&mut [], &MatchConfig::default(), &mut out).unwrap(),
        0
    );
    let mut w = vec![0; 8];
    let mut parts = [MatchPart::new(MatchWorkspace::new(&mut w))];
    parts[0].sweep_f32(&[1.0, 0.0], &[], 2).unwrap();
    assert_eq!(
        collect_parts(&mut parts, &MatchConfig::default(), &mut out).unwrap(),
        0
    );
}
