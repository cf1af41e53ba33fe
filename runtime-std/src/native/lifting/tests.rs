//! The lifting against MODEL.md §4 written out plainly here, on every
//! kernel family of this CPU, on one thread and on two.

use std::sync::Arc;

use liftfeat_core::view::GridSize;
use liftfeat_core::{CELL, NORMAL_CHANNELS};

use super::linear::Linear;
use super::{Attention, Lifting, LiftingWeights};
use crate::native::conv3x3::tests::{families, noise, pool, worst_diff};

/// Largest difference allowed against the plain form (unit-length
/// results of sums of up to 192 products, in another order).
const TOLERANCE: f32 = 1e-4;
/// Descriptor channels of the test weights (a multiple of the widest tile).
const DIM: usize = 32;
/// Width of the test's hidden layers.
const HIDDEN: usize = 64;
/// Normal values per cell.
const NORMALS: usize = NORMAL_CHANNELS * CELL * CELL;

/// A layer with small random weights.
fn random_linear(inputs: usize, outputs: usize, seed: &mut u32) -> Linear {
    let scale = 1.0 / (inputs as f32).sqrt();
    let w = (0..inputs * outputs).map(|_| noise(seed) * scale).collect();
    let b = (0..outputs).map(|_| noise(seed)).collect();
    Linear::new(inputs, outputs, w, b).expect("valid shapes")
}

fn random_weights(layers: usize, seed: &mut u32) -> LiftingWeights {
    let mut lin = |i, o| random_linear(i, o, seed);
    let denc = [lin(DIM, HIDDEN), lin(HIDDEN, HIDDEN), lin(HIDDEN, DIM)];
    let nenc = [
        lin(NORMALS, 2 * HIDDEN),
        lin(2 * HIDDEN, DIM),
        lin(DIM, DIM),
        lin(DIM, DIM),
    ];
    let layers = (0..layers)
        .map(|_| Attention {
            query: lin(DIM, DIM),
            key: lin(DIM, DIM),
            value: lin(DIM, DIM),
            proj: lin(DIM, DIM),
            ffn_in: lin(DIM, HIDDEN),
            ffn_out: lin(HIDDEN, DIM),
        })
        .collect();
    LiftingWeights::new(denc, nenc, layers, 1e-12, NORMALS).expect("shapes chain")
}

/// `x W + b` for one row.
fn apply(lin: &Linear, x: &[f32]) -> Vec<f32> {
    (0..lin.outputs)
        .map(|o| {
            lin.bias[o]
                + (0..lin.inputs)
                    .map(|k| x[k] * lin.weights[k * lin.outputs + o])
                    .sum::<f32>()
        })
        .collect()
}

fn relu(v: Vec<f32>) -> Vec<f32> {
    v.into_iter().map(|x| x.max(0.0)).collect()
}

fn add(a: &mut [f32], b: &[f32]) {
    a.iter_mut().zip(b).for_each(|(a, b)| *a += b);
}

/// MODEL.md §4, one cell at a time.
fn plain(w: &LiftingWeights, raw: &[f32], normals: &[f32], grid: GridSize) -> Vec<f32> {
    let cells = grid.height * grid.width;
    let width = grid.width * CELL;
    let mut d: Vec<Vec<f32>> = (0..cells)
        .map(|n| (0..DIM).map(|c| raw[c * cells + n]).collect())
        .collect();
    for (n, dn) in d.iter_mut().enumerate() {
        let (cy, cx) = (n / grid.width, n % grid.width);
        let mut nf = Vec::with_capacity(NORMALS);
        for ch in 0..NORMAL_CHANNELS {
            for dy in 0..CELL {
                for dx in 0..CELL {
                    nf.push(
                        normals
                            [ch * cells * CELL * CELL + (cy * CELL + dy) * width + cx * CELL + dx],
                    );
                }
            }
        }
        let e = apply(
            &w.denc[2],
            &relu(apply(&w.denc[1], &relu(apply(&w.denc[0], dn)))),
        );
        add(dn, &e);
        let e = w.nenc.iter().fold(nf, |x, l| apply(l, &x));
        add(dn, &e);
    }
    for a in &w.layers {
        let q: Vec<Vec<f32>> = d.iter().map(|x| apply(&a.query, x)).collect();
        let k: Vec<Vec<f32>> = d.iter().map(|x| apply(&a.key, x)).collect();
        let v: Vec<Vec<f32>> = d.iter().map(|x| apply(&a.value, x)).collect();
        let g: Vec<f32> = (0..DIM)
            .map(|c| {
                let m = k.iter().map(|r| r[c]).fold(f32::NEG_INFINITY, f32::max);
                let e: Vec<f32> = k.iter().map(|r| (r[c] - m).exp()).collect();
                let s: f32 = e.iter().sum();
                e.iter().zip(&v).map(|(e, r)| e * r[c]).sum::<f32>() / s
            })
            .collect();
        for (dn, qn) in d.iter_mut().zip(&q) {
            let u: Vec<f32> = qn.iter().zip(&g).map(|(q, g)| q * g).collect();
            add(dn, &apply(&a.proj, &u));
            let f = apply(&a.ffn_out, &relu(apply(&a.ffn_in, dn)));
            add(dn, &f);
        }
    }
    let mut out = vec![0.0; DIM * cells];
    for (n, dn) in d.iter().enumerate() {
        let norm = dn.iter().map(|v| v * v).sum::<f32>().sqrt().max(w.epsilon);
        for c in 0..DIM {
            out[c * cells + n] = dn[c] / norm;
        }
    }
    out
}

#[test]
fn every_family_gives_the_plain_lifting() {
    let two = pool(2);
    // Fewer cells than a chunk and than a tile's rows times the families;
    // more than a chunk, not a multiple of it; no attention layer.
    for (h, w, layers) in [(5, 7, 3), (13, 12, 2), (2, 3, 0)] {
        let mut seed = (h * 31 + w) as u32;
        let weights = Arc::new(random_weights(layers, &mut seed));
        let grid = GridSize::new(h, w);
        let input = GridSize::new(h * CELL, w * CELL);
        let raw: Vec<f32> = (0..DIM * h * w).map(|_| noise(&mut seed)).collect();
        let normals: Vec<f32> = (0..NORMALS * h * w).map(|_| noise(&mut seed)).collect();
        let want = plain(&weights, &raw, &normals, grid);
        for isa in families() {
            let mut lifting = Lifting::with_isa(Arc::clone(&weights), input, isa).expect("fits");
            assert_eq!(lifting.descriptors_shape(), [1, DIM, h, w]);
            let mut one = vec![f32::NAN; want.len()];
            lifting.run(&raw, &normals, &mut one, None);
            let diff = worst_diff(&one, &want);
            assert!(diff <= TOLERANCE, "{isa:?}, {h}x{w}: {diff}");
            // Fixed chunks: two threads, a second run and a fork give the
            // same values exactly.
            let mut again = vec![f32::NAN; want.len()];
            lifting.run(&raw, &normals, &mut again, Some(&two));
            assert_eq!(again, one, "{isa:?}, {h}x{w}: two threads");
            lifting.fork().run(&raw, &normals, &mut again, None);
            assert_eq!(again, one, "{isa:?}, {h}x{w}: a fork");
        }
    }
}

#[test]
fn weights_whose_shapes_do_not_chain_are_refused() {
    let mut seed = 9;
    let w = random_weights(1, &mut seed);
    let wrong = random_linear(DIM, 2 * DIM, &mut seed);
    let mut layers = w.layers.clone();
    layers[0].key = wrong.clone();
    assert!(LiftingWeights::new(w.denc.clone(), w.nenc.clone(), layers, 1e-12, NORMALS).is_none());
    let mut denc = w.denc.clone();
    denc[2] = wrong;
    assert!(LiftingWeights::new(denc, w.nenc.clone(), w.layers.clone(), 1e-12, NORMALS).is_none());
    assert!(LiftingWeights::new(
        w.denc.clone(),
        w.nenc.clone(),
        w.layers.clone(),
        0.0,
        NORMALS
    )
    .is_none());
    assert!(LiftingWeights::new(w.denc, w.nenc, w.layers, 1e-12, NORMALS + 1).is_none());
    // A layer whose width is not a whole number of the widest tile.
    assert!(Linear::new(DIM, 20, vec![0.0; DIM * 20], vec![0.0; 20]).is_none());
}
