//! CPU time per call of int8 and f32 MNN matching, 4096 x 4096, dim 64.
//!
//! ```text
//! cargo run --release -p liftfeat-core --features std --example mnn_cpu_time [CALLS]
//! ```
//!
//! On a shared machine wall time measures the neighbours as much as the
//! kernel; this reads the calling thread's on-CPU time
//! (`/proc/thread-self/schedstat`, Linux) around each call and prints the
//! median and minimum of both. With `std` the int8 kernel is picked at run
//! time (AVX-512 VNNI where the CPU has it); without, at compile time.
#![allow(clippy::unwrap_used)] // A measurement that cannot run should stop loudly.

use liftfeat_core::matching::{match_f32, match_i8, Match, MatchConfig, MatchWorkspace};
use liftfeat_core::quant::quantize;
use std::time::Instant;

const KEYPOINTS: usize = 4096;
const DIM: usize = 64;
const DEFAULT_CALLS: usize = 15;
const NS_PER_MS: f64 = 1e6;

/// Nanoseconds this thread has spent on a CPU.
fn cpu_ns() -> u64 {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").unwrap();
    text.split_whitespace().next().unwrap().parse().unwrap()
}

/// Deterministic pseudo-random unit vectors (xorshift32), as the criterion bench.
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

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let calls = std::env::args()
        .nth(1)
        .map_or(DEFAULT_CALLS, |s| s.parse().unwrap());
    let a = unit_vectors(KEYPOINTS, 0x1234_5678);
    let b = unit_vectors(KEYPOINTS, 0x9abc_def1);
    let (mut qa, mut qb) = (vec![0i8; a.len()], vec![0i8; b.len()]);
    quantize(&a, &mut qa).unwrap();
    quantize(&b, &mut qb).unwrap();
    let mut words = vec![0u32; MatchWorkspace::required_len(KEYPOINTS, KEYPOINTS)];
    let mut out = vec![Match::default(); KEYPOINTS];
    let cfg = MatchConfig::default();
    let mut ws = MatchWorkspace::new(&mut words);
    let mut samples: [[Vec<f64>; 2]; 2] = Default::default();
    let mut found = [0usize; 2];
    for _ in 0..calls {
        for (k, s) in samples.iter_mut().enumerate() {
            let (c0, t0) = (cpu_ns(), Instant::now());
            found[k] = if k == 0 {
                match_i8(&qa, &qb, DIM, &cfg, &mut ws, &mut out).unwrap()
            } else {
                match_f32(&a, &b, DIM, &cfg, &mut ws, &mut out).unwrap()
            };
            s[0].push((cpu_ns() - c0) as f64 / NS_PER_MS);
            s[1].push(t0.elapsed().as_secs_f64() * 1e3);
        }
    }
    for (name, (s, n)) in ["int8", "f32"].iter().zip(samples.iter_mut().zip(found)) {
        let min_cpu = s[0].iter().copied().fold(f64::INFINITY, f64::min);
        println!(
            "MNN {name} {KEYPOINTS}x{KEYPOINTS} d{DIM}: CPU median {:.2} ms (min {min_cpu:.2}), wall median {:.2} ms, {n} matches, {calls} calls",
            median(&mut s[0]),
            median(&mut s[1]),
        );
    }
}
