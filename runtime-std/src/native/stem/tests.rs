//! The whole stem, banded and threaded, against whole maps made with the
//! scalar convolution.
#![allow(unsafe_code)]

use std::sync::Arc;

use liftfeat_core::view::GridSize;

use super::super::conv3x3::tests::{families, noise, pool, random_conv, worst_diff, TOLERANCE};
use super::super::conv3x3::{scalar, Activation, Isa, Layout, PAIR};
use super::{file, Stem};
use super::{InstanceNorm, StemWeights, STAGES};

/// A stem of `stages` stages with random weights.
fn random_weights(stages: usize, seed: &mut u32) -> StemWeights {
    let layers = STAGES[..stages]
        .iter()
        .flat_map(|&(i, c)| [(i, c), (c, c)])
        .map(|(i, o)| random_conv(i, o, seed))
        .collect();
    StemWeights {
        norm: InstanceNorm::new(1e-5, 1.25, -0.5),
        layers,
    }
}

/// The stem layer by layer on whole maps, with the scalar convolution: no
/// bands, no threads.
fn whole_maps(weights: &StemWeights, input: GridSize, image: &[f32]) -> Vec<f32> {
    let GridSize { height, width } = input;
    let mut maps = vec![Layout::padded(1, height, width)];
    for (k, conv) in weights.layers.iter().enumerate() {
        // Each stage's two maps, the second pooled.
        let s = k / 2 + k % 2;
        maps.push(Layout::padded(conv.outputs, height >> s, width >> s));
    }
    let last = maps.pop().expect("maps");
    maps.push(Layout::dense(last.channels, last.height, last.width));
    let mut bufs: Vec<Vec<f32>> = maps.iter().map(|l| vec![0.0; l.len()]).collect();
    weights.norm.apply(image, &mut bufs[0], &maps[0]);
    for (k, conv) in weights.layers.iter().enumerate() {
        let pool = k % 2 == 1;
        let (done, rest) = bufs.split_at_mut(k + 1);
        let dst = &mut rest[0];
        let pairs = maps[k].height / PAIR;
        scalar::conv(
            &done[k],
            &maps[k],
            conv,
            &maps[k + 1],
            0..pairs,
            Activation::RELU,
            pool,
            |at, v| dst[at] = v,
        );
    }
    bufs.pop().expect("output map")
}

#[test]
fn normalisation_gives_zero_mean_and_unit_variance() {
    let norm = InstanceNorm::new(0.0, 1.0, 0.0);
    let layout = Layout::padded(1, 2, 16);
    let image: Vec<f32> = (0..32).map(|v| (v * v) as f32).collect();
    let mut out = vec![f32::NAN; layout.len()];
    norm.apply(&image, &mut out, &layout);
    let values: Vec<f64> = (0..2)
        .flat_map(|y| (0..16).map(move |x| (y, x)))
        .map(|(y, x)| f64::from(out[layout.index(0, y, x)]))
        .collect();
    let mean = values.iter().sum::<f64>() / 32.0;
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / 32.0;
    assert!(
        mean.abs() < 1e-6 && (var - 1.0).abs() < 1e-5,
        "{mean} {var}"
    );
}

#[test]
fn every_kernel_runs_the_whole_stem_as_the_scalar_one() {
    for stages in [2, 3] {
        // At 96 wide the third stage's input (24 wide) is no multiple of
        // 16: AVX-512 CPUs run that stage on AVX2.
        for width in [64, 96] {
            whole_stem(stages, GridSize::new(32, width));
        }
    }
}

fn whole_stem(stages: usize, input: GridSize) {
    let mut seed = 7;
    let weights = Arc::new(random_weights(stages, &mut seed));
    let image: Vec<f32> = (0..input.height * input.width)
        .map(|_| noise(&mut seed) + 0.5)
        .collect();
    let len = weights.output_shape(input).iter().product();
    let want = whole_maps(&weights, input, &image);
    assert_eq!(want.len(), len);
    let scale = want.iter().fold(0.0f32, |a, &v| a.max(v.abs()));
    assert!(scale > 0.0, "the test stem is all zero");
    for isa in families() {
        for threads in [1, 2, 3] {
            let pool = pool(threads);
            let mut stem = Stem::with_isa(Arc::clone(&weights), input, isa)
                .expect("stem")
                .fork();
            let mut got = vec![f32::NAN; len];
            stem.run(&image, &mut got, (threads > 1).then_some(&pool));
            let worst = worst_diff(&got, &want);
            let relative = worst / scale;
            assert!(
                relative <= TOLERANCE,
                "{isa:?}, {stages} stages, {input:?}, {threads} threads: off by {worst} of {scale}"
            );
        }
    }
}

#[test]
fn sizes_the_kernels_cannot_tile_are_refused() {
    let weights = Arc::new(random_weights(2, &mut 3));
    // Half width 20 is no multiple of 8; height 30 is no multiple of 4.
    for (height, width) in [(32, 40), (30, 64)] {
        let input = GridSize::new(height, width);
        for isa in families().into_iter().filter(|&i| i != Isa::Scalar) {
            assert!(Stem::with_isa(Arc::clone(&weights), input, isa).is_none());
        }
    }
    assert!(Stem::with_isa(weights, GridSize::new(32, 40), Isa::Scalar).is_some());
}

#[test]
fn weights_survive_their_bytes() {
    for stages in [2, 3] {
        let weights = random_weights(stages, &mut 11);
        let bytes = file::to_bytes(&weights);
        assert_eq!(file::from_bytes(&bytes), Some(weights));
        assert_eq!(file::from_bytes(&bytes[1..]), None);
    }
    assert_eq!(file::from_bytes(&[]), None);
}
