//! `Matcher` on several threads returns exactly the matches of one thread,
//! on f32 and int8, with and without filters, for counts around the
//! per-thread minimum.
// Helpers outside #[test] functions fail the test by panicking, as tests do.
#![allow(clippy::expect_used)]

use liftfeat::{
    Match, MatchOptions, Matcher, Matches, Precision, DESCRIPTOR_DIM, MIN_ROWS_PER_THREAD,
};
use liftfeat_core::quant::quantize;

/// Thread counts compared against one thread.
const THREADS: [usize; 3] = [2, 3, 7];

/// Deterministic unit vectors (xorshift32 from `state`), coarsened to a few
/// levels so that exact ties between rows are common.
fn unit_vectors(count: usize, mut state: u32) -> Vec<f32> {
    let mut v = Vec::with_capacity(count * DESCRIPTOR_DIM);
    for _ in 0..count * DESCRIPTOR_DIM {
        state ^= state << 13;
        state ^= state >> 17;
        state ^= state << 5;
        v.push(((state >> 29) as f32) - 3.5);
    }
    for row in v.chunks_exact_mut(DESCRIPTOR_DIM) {
        let norm = row.iter().map(|x| x * x).sum::<f32>().sqrt();
        row.iter_mut().for_each(|x| *x /= norm);
    }
    v
}

fn run(options: MatchOptions, a: &[f32], b: &[f32]) -> Vec<Match> {
    let mut m = Matcher::new(options).expect("valid options");
    let mut out = Matches::new();
    match options.precision {
        Precision::F32 => m.match_descriptors_f32(a, b, &mut out),
        Precision::Int8 => {
            let (mut qa, mut qb) = (vec![0i8; a.len()], vec![0i8; b.len()]);
            quantize(a, &mut qa).expect("quantize a");
            quantize(b, &mut qb).expect("quantize b");
            m.match_descriptors_i8(&qa, &qb, &mut out)
        }
    }
    .expect("match");
    out.as_slice().to_vec()
}

#[test]
fn threads_give_the_single_thread_matches() {
    // First sets of 2 and 4 threads' worth of rows (the matcher never gives a
    // thread fewer than MIN_ROWS_PER_THREAD); small second sets keep the
    // unoptimised test build to seconds.
    let sizes = [
        (MIN_ROWS_PER_THREAD * 2 + 1, 150),
        (MIN_ROWS_PER_THREAD * 4 + 13, 120),
    ];
    let options = [
        MatchOptions::new(),
        MatchOptions::new().with_min_cossim(0.5).with_ratio(0.9),
    ];
    for (k, &(n, m)) in sizes.iter().enumerate() {
        let a = unit_vectors(n, 0x2468_ace1 + k as u32);
        let mut b = unit_vectors(m, 0x1357_9bdf + k as u32);
        // Copies of some rows of `a` in `b` make mutual matches with ties.
        for (row, src) in b
            .chunks_exact_mut(DESCRIPTOR_DIM)
            .step_by(5)
            .zip(a.chunks_exact(DESCRIPTOR_DIM).step_by(3))
        {
            row.copy_from_slice(src);
        }
        for precision in [Precision::F32, Precision::Int8] {
            for base in options {
                let o = base.with_precision(precision);
                let one = run(o, &a, &b);
                assert!(!one.is_empty(), "{n}x{m} {precision:?}: no matches");
                for t in THREADS {
                    assert_eq!(
                        run(o.with_threads(t), &a, &b),
                        one,
                        "{n}x{m} {precision:?} {t} threads"
                    );
                }
            }
        }
    }
}

#[test]
fn threads_report_the_same_shape_errors() {
    let a = vec![0.5f32; MIN_ROWS_PER_THREAD * 4 * DESCRIPTOR_DIM + 1];
    let b = vec![0.5f32; 10 * DESCRIPTOR_DIM];
    for t in [1, 4] {
        let mut m = Matcher::new(MatchOptions::new().with_threads(t)).expect("valid options");
        let err = m
            .match_descriptors_f32(&a, &b, &mut Matches::new())
            .unwrap_err();
        assert!(
            matches!(err, liftfeat::Error::Core(_)),
            "{t} threads: {err}"
        );
    }
}
