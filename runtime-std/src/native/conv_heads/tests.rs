//! The heads against a direct convolution written out here, on every
//! kernel family of this CPU, on one thread and on two.

use std::sync::Arc;

use liftfeat_core::view::GridSize;
use liftfeat_core::CELL;

use super::{Chain, ConvHeads, HeadsWeights, Layer};
use crate::native::conv3x3::tests::{families, noise, pool, random_conv, worst_diff};
use crate::native::conv3x3::{Activation, PackedConv};

/// Largest difference allowed against the direct form (sums of up to 216
/// products of values below 1 over three layers, in another order).
const TOLERANCE: f32 = 1e-4;

/// `act(conv3x3(src) + bias)` of a dense `inputs x h x w` map, zero
/// padding, written the plain way.
pub(crate) fn direct(
    src: &[f32],
    conv: &PackedConv,
    act: Activation,
    h: usize,
    w: usize,
) -> Vec<f32> {
    let mut out = vec![0.0; conv.outputs * h * w];
    for o in 0..conv.outputs {
        for y in 0..h {
            for x in 0..w {
                let mut sum = conv.bias[o];
                for i in 0..conv.inputs {
                    for ky in 0..3 {
                        for kx in 0..3 {
                            let (sy, sx) = ((y + ky).wrapping_sub(1), (x + kx).wrapping_sub(1));
                            if sy < h && sx < w {
                                sum += conv.weight(o, i, ky, kx) * src[(i * h + sy) * w + sx];
                            }
                        }
                    }
                }
                out[(o * h + y) * w + x] = act.apply(sum);
            }
        }
    }
    out
}

/// A chain with random weights through channel counts `channels`, ReLU
/// after every layer but the last.
fn random_chain(channels: &[usize], seed: &mut u32) -> Chain {
    let last = channels.len() - 2;
    let layers = channels
        .windows(2)
        .enumerate()
        .map(|(i, w)| Layer {
            conv: random_conv(w[0], w[1], seed),
            act: if i == last {
                Activation::IDENTITY
            } else {
                Activation::RELU
            },
        })
        .collect();
    Chain::new(layers).expect("channel counts follow on")
}

/// The direct form of `chain` on `src`.
fn direct_chain(chain: &Chain, src: &[f32], h: usize, w: usize) -> Vec<f32> {
    chain
        .layers
        .iter()
        .fold(src.to_vec(), |map, l| direct(&map, &l.conv, l.act, h, w))
}

#[test]
fn every_family_gives_the_direct_convolutions() {
    // 32 columns: every family's width multiple; 20 and 4: computed wider.
    for w in [32, 20, 4] {
        same_as_direct(6, w);
    }
}

/// Checks the heads on a 1/8 map of `h x w` cells.
fn same_as_direct(h: usize, w: usize) {
    let mut seed = 7;
    let keypoints = random_chain(&[10, 8, 13, 7], &mut seed);
    let descriptors = random_chain(&[10, 12, 6], &mut seed);
    let weights = Arc::new(HeadsWeights::new(keypoints, descriptors).expect("same input"));
    let input = GridSize::new(h * CELL, w * CELL);
    let features: Vec<f32> = (0..10 * h * w).map(|_| noise(&mut seed)).collect();
    let want_k = direct_chain(&weights.keypoints, &features, h, w);
    let want_d = direct_chain(&weights.descriptors, &features, h, w);
    let two = pool(2);
    for isa in families() {
        for threads in [None, Some(&two)] {
            let mut heads = ConvHeads::with_isa(Arc::clone(&weights), input, isa).expect("fits");
            assert_eq!(heads.logits_shape(), [1, 7, h, w]);
            assert_eq!(heads.descriptors_shape(), [1, 6, h, w]);
            let mut k = vec![f32::NAN; want_k.len()];
            let mut d = vec![f32::NAN; want_d.len()];
            // Twice: the second run must not see the first one's maps.
            for _ in 0..2 {
                heads.run(&features, &mut k, &mut d, threads);
                let (dk, dd) = (worst_diff(&k, &want_k), worst_diff(&d, &want_d));
                assert!(
                    dk <= TOLERANCE && dd <= TOLERANCE,
                    "{isa:?}, {w} columns: {dk} {dd}"
                );
            }
            let mut fork = heads.fork();
            let (mut k2, mut d2) = (vec![0.0; k.len()], vec![0.0; d.len()]);
            fork.run(&features, &mut k2, &mut d2, threads);
            assert_eq!((k2, d2), (k, d), "{isa:?}: a fork gives the same values");
        }
    }
}

#[test]
fn maps_the_kernels_cannot_run_are_refused() {
    let mut seed = 3;
    let (k, d) = (
        random_chain(&[4, 4], &mut seed),
        random_chain(&[4, 2], &mut seed),
    );
    let weights = Arc::new(HeadsWeights::new(k, d).expect("same input"));
    for isa in families() {
        let heads = |h: usize, w: usize| {
            ConvHeads::with_isa(Arc::clone(&weights), GridSize::new(h, w), isa)
        };
        // An odd row count of the 1/8 map: the kernels work in row pairs.
        assert!(heads(3 * CELL, 16 * CELL).is_none());
        // Not a whole number of cells.
        assert!(heads(4 * CELL + 4, 16 * CELL).is_none());
        assert!(heads(0, 16 * CELL).is_none());
        assert!(heads(4 * CELL, 16 * CELL).is_some());
    }
}

#[test]
fn chains_whose_channels_do_not_follow_on_are_refused() {
    let mut seed = 5;
    let a = Layer {
        conv: random_conv(4, 6, &mut seed),
        act: Activation::RELU,
    };
    let b = Layer {
        conv: random_conv(5, 2, &mut seed),
        act: Activation::IDENTITY,
    };
    assert!(Chain::new(vec![a, b]).is_none());
    assert!(Chain::new(Vec::new()).is_none());
    let k = random_chain(&[4, 2], &mut seed);
    let d = random_chain(&[5, 2], &mut seed);
    assert!(HeadsWeights::new(k, d).is_none());
}
