//! The native head against a plain whole-map definition, and its weights'
//! bytes.
#![allow(unsafe_code)]

use std::sync::Arc;

use liftfeat_core::view::GridSize;
use liftfeat_core::NORMAL_CHANNELS;

use super::super::conv3x3::tests::{families, noise, pool, random_conv, worst_diff, TOLERANCE};
use super::super::conv3x3::{scalar, Activation, Layout, PackedConv, PAIR};
use super::NormalHead;
use super::{HeadWeights, LAYERS};

/// Input channels of the test heads (the real one has 64).
const CHANNELS: usize = 16;
/// LiftFeat's LeakyReLU slope.
const SLOPE: f32 = 0.1;

/// A head with random weights and the real one's channel ratios.
fn random_head(seed: &mut u32) -> HeadWeights {
    let (half, quarter, eighth) = (CHANNELS / 2, CHANNELS / 4, CHANNELS / 8);
    let shapes = [
        (CHANNELS, half),
        (CHANNELS + half, half),
        (half, quarter),
        (half + quarter, quarter),
        (quarter, eighth),
        (quarter + eighth, NORMAL_CHANNELS),
    ];
    let layers: [PackedConv; LAYERS] = shapes.map(|(i, o)| random_conv(i, o, seed));
    HeadWeights {
        layers,
        act: Activation::leaky(SLOPE).expect("slope"),
        epsilon: 1e-12,
    }
}

/// Bilinear x2 with align_corners=False by its definition (PyTorch's
/// source coordinate `(dst + 0.5) / 2 - 0.5`, clamped), on a dense map.
fn upsampled(map: &[f32], channels: usize, h: usize, w: usize) -> Vec<f32> {
    let source = |d: usize, n: usize| {
        let s = ((d as f32 + 0.5) / 2.0 - 0.5).max(0.0);
        let i0 = (s.floor() as usize).min(n - 1);
        (i0, (i0 + 1).min(n - 1), s - i0 as f32)
    };
    let mut out = vec![0.0; channels * 4 * h * w];
    for c in 0..channels {
        for y in 0..2 * h {
            let (y0, y1, fy) = source(y, h);
            for x in 0..2 * w {
                let (x0, x1, fx) = source(x, w);
                let at = |yy: usize, xx: usize| map[(c * h + yy) * w + xx];
                let top = at(y0, x0) * (1.0 - fx) + at(y0, x1) * fx;
                let bottom = at(y1, x0) * (1.0 - fx) + at(y1, x1) * fx;
                out[(c * 2 * h + y) * 2 * w + x] = top * (1.0 - fy) + bottom * fy;
            }
        }
    }
    out
}

/// A dense map through one convolution with the scalar kernel.
fn convolved(map: &[f32], conv: &PackedConv, act: Activation, h: usize, w: usize) -> Vec<f32> {
    let sl = Layout::padded(conv.inputs, h, w);
    let mut src = vec![0.0; sl.len()];
    for c in 0..conv.inputs {
        for y in 0..h {
            for x in 0..w {
                src[sl.index(c, y as isize, x as isize)] = map[(c * h + y) * w + x];
            }
        }
    }
    let dl = Layout::dense(conv.outputs, h, w);
    let mut out = vec![0.0; dl.len()];
    scalar::conv(&src, &sl, conv, &dl, 0..h / PAIR, act, false, |at, v| {
        out[at] = v
    });
    out
}

/// The head step by step on whole dense maps (MODEL.md §3).
fn reference(weights: &HeadWeights, features: &[f32], h8: usize, w8: usize) -> Vec<f32> {
    let (mut map, mut channels, mut h, mut w) = (features.to_vec(), CHANNELS, h8, w8);
    for s in 0..3 {
        let [up, conv] = [&weights.layers[2 * s], &weights.layers[2 * s + 1]];
        let wide = upsampled(&map, channels, h, w);
        (h, w) = (2 * h, 2 * w);
        let mut cat = wide.clone();
        cat.extend(convolved(&wide, up, weights.act, h, w));
        map = convolved(&cat, conv, weights.act, h, w);
        channels = conv.outputs;
    }
    let plane = h * w;
    for i in 0..plane {
        let norm = (0..NORMAL_CHANNELS)
            .map(|c| map[c * plane + i].powi(2))
            .sum::<f32>()
            .sqrt()
            .max(weights.epsilon);
        for c in 0..NORMAL_CHANNELS {
            map[c * plane + i] /= norm;
        }
    }
    map
}

#[test]
fn every_kernel_runs_the_head_as_the_reference() {
    // 1/8 map 4 x 8: the full-resolution step is 32 x 64, one band. 16 x 4:
    // the last step has 64 row pairs, three bands on one thread.
    for input in [GridSize::new(32, 64), GridSize::new(128, 32)] {
        whole_head(input);
    }
}

fn whole_head(input: GridSize) {
    let mut seed = 5;
    let weights = Arc::new(random_head(&mut seed));
    let (h8, w8) = (input.height / 8, input.width / 8);
    let features: Vec<f32> = (0..CHANNELS * h8 * w8).map(|_| noise(&mut seed)).collect();
    let want = reference(&weights, &features, h8, w8);
    let unit = (0..input.height * input.width).all(|i| {
        let plane = input.height * input.width;
        let n: f32 = (0..3).map(|c| want[c * plane + i].powi(2)).sum();
        (n - 1.0).abs() < 1e-4
    });
    assert!(unit, "the reference normals are not unit vectors");
    for isa in families() {
        for threads in [1, 2, 3] {
            let pool = pool(threads);
            let mut head = NormalHead::with_isa(Arc::clone(&weights), input, isa)
                .expect("head")
                .fork();
            for run in 0..2 {
                let mut got = vec![f32::NAN; want.len()];
                head.run(&features, &mut got, (threads > 1).then_some(&pool));
                let worst = worst_diff(&got, &want);
                assert!(
                    worst <= 10.0 * TOLERANCE,
                    "{isa:?}, {input:?}, {threads} threads, run {run}: off by {worst}"
                );
            }
        }
    }
}

#[test]
fn sizes_without_a_kernel_or_with_other_channels_are_refused() {
    let weights = Arc::new(random_head(&mut 9));
    for isa in families().into_iter().filter(|i| i.width_multiple() > 1) {
        // The 1/4 map of a 32-wide input is 8 wide: fine for 8-column tiles
        // only; 36 is no multiple of 8 at all.
        let narrow = NormalHead::with_isa(Arc::clone(&weights), GridSize::new(32, 36), isa);
        assert!(narrow.is_none(), "{isa:?}");
    }
    let mut wrong = (*weights).clone();
    wrong.layers.swap(0, 2);
    assert!(NormalHead::with_isa(Arc::new(wrong), GridSize::new(32, 64), families()[0]).is_none());
}

#[test]
fn weights_survive_their_bytes_and_bad_bytes_are_refused() {
    let weights = random_head(&mut 13);
    let bytes = super::to_bytes(&weights);
    assert_eq!(super::from_bytes(&bytes), Some(weights));
    assert_eq!(super::from_bytes(&bytes[1..]), None);
    assert_eq!(super::from_bytes(&bytes[..bytes.len() - 4]), None);
    assert_eq!(super::from_bytes(&[]), None);
    // A channel count whose weights no file could hold.
    let mut huge = u32::MAX.to_le_bytes().to_vec();
    huge.extend_from_slice(&bytes[4..]);
    assert_eq!(super::from_bytes(&huge), None);
    // Too few channels to halve three times, and a slope out of range.
    let mut few = 2u32.to_le_bytes().to_vec();
    few.extend_from_slice(&bytes[4..]);
    assert_eq!(super::from_bytes(&few), None);
    let mut slope = bytes.clone();
    slope[4..8].copy_from_slice(&2.0f32.to_le_bytes());
    assert_eq!(super::from_bytes(&slope), None);
}
