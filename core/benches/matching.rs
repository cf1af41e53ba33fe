//! MNN matching of 4096 x 4096 descriptors (dim 64), f32 and int8: at the
//! CPU's best instruction set, with int8 capped at AVX2 (to measure the AVX2
//! kernel on an AVX-512 machine), and int8 on two threads (two row parts, as
//! the runtime's matcher splits the work). Each benchmark name ends with the
//! instruction set the kernel choice reported. Run with `--features std`:
//! without it there is no CPUID probe and only the build's own kernels run.
//! `LIFTFEAT_BENCH_ISA=avx2` (any name `Isa::parse` accepts) runs the int8
//! cases at that cap only, e.g. to time the AVX2 kernels alone on an
//! AVX-512 machine.
#![allow(clippy::unwrap_used)] // A bench setup that fails should stop loudly.

use criterion::{criterion_group, criterion_main, Criterion};
use liftfeat_core::matching::{
    active_isa_f32, active_isa_i8, collect_parts, match_f32, match_i8, set_max_isa, Isa, Match,
    MatchConfig, MatchPart, MatchWorkspace,
};
use liftfeat_core::quant::quantize;
use std::hint::black_box;

const KEYPOINTS: usize = 4096;
const DIM: usize = 64;
/// Threads (row parts) of the threaded case.
const THREADS: usize = 2;
/// The variable naming the one int8 cap to run (all caps when unset).
const ISA_VAR: &str = "LIFTFEAT_BENCH_ISA";

/// Deterministic pseudo-random unit vectors (xorshift32).
fn unit_vectors(count: usize, mut state: u32) -> Vec<f32> {
    let mut v = Vec::with_capacity(count * DIM);
    for _ in 0..count * DIM {
        state ^= state << 13;
        state ^= state >> 17;
        state ^= state << 5;
        v.push(state as f32 / u32::MAX as f32 - 0.5);
    }
    for row in v.chunks_exact_mut(DIM) {
        let norm = row.iter().map(|x| x * x).sum::<f32>().sqrt();
        row.iter_mut().for_each(|x| *x /= norm);
    }
    v
}

/// int8 matching with the rows of `a` in `THREADS` parts, one per thread.
fn match_i8_threads(a: &[i8], b: &[i8], words: &mut [u32], out: &mut [Match]) -> usize {
    let n = a.len() / DIM;
    let m = b.len() / DIM;
    let rows = n.div_ceil(THREADS);
    let mut parts = Vec::with_capacity(THREADS);
    let mut rest = words;
    for chunk in a.chunks(rows * DIM) {
        let (w, tail) = rest.split_at_mut(MatchWorkspace::required_len(chunk.len() / DIM, m));
        rest = tail;
        parts.push((MatchPart::new(MatchWorkspace::new(w)), chunk));
    }
    std::thread::scope(|s| {
        for (part, chunk) in parts.iter_mut() {
            s.spawn(|| part.sweep_i8(chunk, b, DIM).unwrap());
        }
    });
    let mut parts: Vec<MatchPart<'_>> = parts.into_iter().map(|(p, _)| p).collect();
    collect_parts(&mut parts, &MatchConfig::default(), out).unwrap()
}

fn bench(c: &mut Criterion) {
    let a = unit_vectors(KEYPOINTS, 0x1234_5678);
    let b = unit_vectors(KEYPOINTS, 0x9abc_def1);
    let mut qa = vec![0i8; a.len()];
    let mut qb = vec![0i8; b.len()];
    quantize(&a, &mut qa).unwrap();
    quantize(&b, &mut qb).unwrap();
    let mut words = vec![0u32; MatchWorkspace::required_len(KEYPOINTS, KEYPOINTS * THREADS)];
    let mut out = vec![Match::default(); KEYPOINTS];
    let cfg = MatchConfig::default();
    let f32_name = format!("mnn_f32_4096x4096_d64_{}", active_isa_f32(DIM));
    c.bench_function(&f32_name, |bench| {
        let mut ws = MatchWorkspace::new(&mut words);
        bench
            .iter(|| match_f32(black_box(&a), black_box(&b), DIM, &cfg, &mut ws, &mut out).unwrap())
    });
    let caps = match std::env::var(ISA_VAR) {
        Ok(name) => vec![name.parse::<Isa>().unwrap()],
        Err(_) => vec![Isa::Avx512, Isa::Avx2],
    };
    for cap in caps {
        set_max_isa(cap);
        let isa = active_isa_i8(DIM);
        if cap != Isa::Avx512 && isa != cap {
            continue; // The CPU lacks the capped level: the case above covers it.
        }
        c.bench_function(&format!("mnn_i8_4096x4096_d64_{isa}"), |bench| {
            let mut ws = MatchWorkspace::new(&mut words);
            bench.iter(|| {
                match_i8(black_box(&qa), black_box(&qb), DIM, &cfg, &mut ws, &mut out).unwrap()
            })
        });
        c.bench_function(
            &format!("mnn_i8_4096x4096_d64_{THREADS}threads_{isa}"),
            |bench| {
                bench
                    .iter(|| match_i8_threads(black_box(&qa), black_box(&qb), &mut words, &mut out))
            },
        );
    }
    set_max_isa(Isa::Avx512);
}

criterion_group!(benches, bench);
criterion_main!(benches);
