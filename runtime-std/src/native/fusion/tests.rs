//! The fusion against MODEL.md §2 written out plainly here (direct
//! convolutions, pools, bilinear upsampling, concatenations), on every
//! kernel family of this CPU, on one thread and on two.

use std::sync::Arc;

use liftfeat_core::view::GridSize;

use super::{Fusion, FusionWeights, CONVS};
use crate::native::conv3x3::tests::{families, noise, pool, random_conv, worst_diff};
use crate::native::conv3x3::Activation;
use crate::native::conv_heads::tests::direct;

/// Largest difference allowed against the plain form.
const TOLERANCE: f32 = 1e-4;
/// LiftFeat's LeakyReLU slope.
const SLOPE: f32 = 0.1;
/// Input and output channels of the test convolutions: conv4a, conv4b,
/// conv5a, conv5b, upsample5, fusion45, upsample4, fusion34.
const SHAPES: [(usize, usize); CONVS] = [
    (6, 5),
    (5, 7),
    (7, 4),
    (4, 9),
    (9, 3),
    (10, 8),
    (8, 2),
    (8, 5),
];

/// 2x2 max pool of a dense `c x h x w` map.
fn pooled(map: &[f32], c: usize, h: usize, w: usize) -> Vec<f32> {
    let mut out = Vec::with_capacity(c * h * w / 4);
    for ch in 0..c {
        for y in 0..h / 2 {
            for x in 0..w / 2 {
                let at = |dy: usize, dx: usize| map[(ch * h + 2 * y + dy) * w + 2 * x + dx];
                out.push(at(0, 0).max(at(0, 1)).max(at(1, 0)).max(at(1, 1)));
            }
        }
    }
    out
}

/// Bilinear x2 (align_corners=False) of a dense `c x h x w` map.
fn upsampled(map: &[f32], c: usize, h: usize, w: usize) -> Vec<f32> {
    // Source position of output i, and its two samples and weights.
    let taps = |i: usize, n: usize| -> [(usize, f32); 2] {
        let k = i / 2;
        let other = if i.is_multiple_of(2) {
            k.saturating_sub(1)
        } else {
            (k + 1).min(n - 1)
        };
        [(k, 0.75), (other, 0.25)]
    };
    let mut out = Vec::with_capacity(4 * c * h * w);
    for ch in 0..c {
        for y in 0..2 * h {
            for x in 0..2 * w {
                let mut v = 0.0;
                for (sy, wy) in taps(y, h) {
                    for (sx, wx) in taps(x, w) {
                        v += wy * wx * map[(ch * h + sy) * w + sx];
                    }
                }
                out.push(v);
            }
        }
    }
    out
}

/// MODEL.md §2 from stage 3's output.
fn plain(w: &FusionWeights, x3: &[f32], g8: GridSize) -> Vec<f32> {
    let (h8, w8, h16, w16) = (g8.height, g8.width, g8.height / 2, g8.width / 2);
    let relu = Activation::RELU;
    let none = Activation::IDENTITY;
    let c = &w.convs;
    let a4 = direct(x3, &c[0], relu, h8, w8);
    let x4 = pooled(&direct(&a4, &c[1], relu, h8, w8), c[1].outputs, h8, w8);
    let a5 = direct(&x4, &c[2], relu, h16, w16);
    let x5 = pooled(&direct(&a5, &c[3], relu, h16, w16), c[3].outputs, h16, w16);
    let u5 = upsampled(&x5, c[3].outputs, h16 / 2, w16 / 2);
    let cat45 = [x4, direct(&u5, &c[4], w.act, h16, w16)].concat();
    let x4f = direct(&cat45, &c[5], none, h16, w16);
    let u4 = upsampled(&x4f, c[5].outputs, h16, w16);
    let cat34 = [x3.to_vec(), direct(&u4, &c[6], w.act, h8, w8)].concat();
    direct(&cat34, &c[7], none, h8, w8)
}

fn random_weights(seed: &mut u32) -> FusionWeights {
    let convs = SHAPES.map(|(i, o)| random_conv(i, o, seed));
    FusionWeights::new(convs, Activation::leaky(SLOPE).expect("slope")).expect("shapes chain")
}

#[test]
fn every_family_gives_the_plain_fusion() {
    let two = pool(2);
    // 1/32 grids of 2 x 5 (1/8 and 1/16 widths 20 and 10: computed wider)
    // and 1 x 8 (widths 32 and 16: tiled as they are).
    for (h32, w32) in [(2, 5), (1, 8)] {
        let mut seed = (h32 * 13 + w32) as u32;
        let weights = Arc::new(random_weights(&mut seed));
        let input = GridSize::new(h32 * 32, w32 * 32);
        let g8 = GridSize::new(h32 * 4, w32 * 4);
        let x3: Vec<f32> = (0..SHAPES[0].0 * g8.height * g8.width)
            .map(|_| noise(&mut seed))
            .collect();
        let want = plain(&weights, &x3, g8);
        for isa in families() {
            let mut fusion = Fusion::with_isa(Arc::clone(&weights), input, isa).expect("fits");
            assert_eq!(fusion.input_shape(), [1, 6, g8.height, g8.width]);
            assert_eq!(fusion.output_shape(), [1, 5, g8.height, g8.width]);
            let mut got = vec![f32::NAN; want.len()];
            for threads in [None, Some(&two)] {
                fusion.run(&x3, &mut got, threads);
                let diff = worst_diff(&got, &want);
                assert!(diff <= TOLERANCE, "{isa:?}, {h32}x{w32}: {diff}");
            }
            let mut again = vec![0.0; want.len()];
            fusion.fork().run(&x3, &mut again, None);
            assert_eq!(again, got, "{isa:?}: a fork gives the same values");
        }
    }
}

#[test]
fn inputs_and_weights_that_do_not_fit_are_refused() {
    let mut seed = 1;
    let weights = Arc::new(random_weights(&mut seed));
    for isa in families() {
        // Not a whole number of 1/32 cells.
        assert!(Fusion::with_isa(Arc::clone(&weights), GridSize::new(48, 64), isa).is_none());
        assert!(Fusion::with_isa(Arc::clone(&weights), GridSize::new(0, 64), isa).is_none());
    }
    let mut convs = weights.convs.clone();
    convs[5] = random_conv(9, 8, &mut seed);
    assert!(FusionWeights::new(convs, weights.act).is_none());
}
