//! The SIMD kernels against the scalar definition.
#![allow(unsafe_code)]

use super::layout::{Layout, PackedConv, Pass, CHANNELS, PAIR, TAPS};
use super::scalar;
use std::sync::Arc;

use liftfeat_core::view::GridSize;

use super::graph::{InstanceNorm, StemWeights, LAYER_INPUTS};
use super::{file, output_shape, Isa, Stem};

/// Largest difference allowed between a kernel and the reference (sums of
/// up to 216 products of values below 1, in another order).
const TOLERANCE: f32 = 1e-5;

/// A deterministic value in `[-0.5, 0.5)`.
fn noise(seed: &mut u32) -> f32 {
    *seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
    (*seed >> 8) as f32 / (1u32 << 24) as f32 - 0.5
}

fn random_conv(inputs: usize, seed: &mut u32) -> PackedConv {
    let weights: Vec<f32> = (0..CHANNELS * inputs * TAPS).map(|_| noise(seed)).collect();
    let bias: Vec<f32> = (0..CHANNELS).map(|_| noise(seed)).collect();
    PackedConv::new(inputs, CHANNELS, &weights, &bias).expect("valid shapes")
}

/// A padded map with random interior and zero border.
fn random_map(layout: &Layout, seed: &mut u32) -> Vec<f32> {
    let mut map = vec![0.0; layout.len()];
    for c in 0..layout.channels {
        for y in 0..layout.height {
            for x in 0..layout.width {
                map[layout.index(c, y as isize, x as isize)] = noise(seed);
            }
        }
    }
    map
}

/// Runs `isa` and the reference on one layer; returns the largest
/// difference over the interior.
fn compare(isa: Isa, inputs: usize, height: usize, width: usize, pool: bool) -> f32 {
    let mut seed = (inputs * 131 + height * 7 + width) as u32;
    let conv = random_conv(inputs, &mut seed);
    let sl = Layout::padded(inputs, height, width);
    let src = random_map(&sl, &mut seed);
    let (oh, ow) = if pool {
        (height / 2, width / 2)
    } else {
        (height, width)
    };
    let dl = Layout::padded(CHANNELS, oh, ow);
    let mut want = vec![0.0; dl.len()];
    scalar::conv(&src, &sl, &conv, &dl, 0..height / PAIR, pool, |at, v| {
        want[at] = v
    });
    // Poisoned output: every interior value must be written.
    let mut got = vec![f32::NAN; dl.len()];
    let pass = Pass {
        src: src.as_ptr(),
        sl: &sl,
        conv: &conv,
        dst: got.as_mut_ptr(),
        dl: &dl,
        pool,
    };
    // SAFETY: both maps match their layouts; one thread.
    unsafe { isa.conv(&pass, 0..height / PAIR) };
    let mut worst = 0.0f32;
    for c in 0..CHANNELS {
        for y in 0..oh {
            for x in 0..ow {
                let at = dl.index(c, y as isize, x as isize);
                let d = (got[at] - want[at]).abs();
                worst = if d.is_nan() {
                    f32::INFINITY
                } else {
                    worst.max(d)
                };
            }
        }
    }
    worst
}

/// Every kernel family this CPU has.
fn families() -> Vec<Isa> {
    let mut all = vec![Isa::Scalar];
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            all.push(Isa::Avx512);
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            all.push(Isa::Avx2);
        }
    }
    #[cfg(target_arch = "aarch64")]
    all.push(Isa::Neon);
    all
}

#[test]
fn every_kernel_matches_the_reference() {
    // Widths 48 and 80 leave a 16-column tail for the AVX-512 tile.
    let cases = [
        (1, 4, 32, false),
        (CHANNELS, 4, 32, true),
        (CHANNELS, 6, 48, false),
        (CHANNELS, 4, 80, true),
        (1, 2, 16, false),
    ];
    let isas = families();
    for isa in &isas {
        for &(inputs, height, width, pool) in &cases {
            let d = compare(*isa, inputs, height, width, pool);
            assert!(
                d <= TOLERANCE,
                "{isa:?}, {inputs} -> {CHANNELS}, {height} x {width}, pool {pool}: off by {d}"
            );
        }
    }
    eprintln!("stem kernels checked: {isas:?}");
}

#[test]
fn packing_keeps_every_weight() {
    let inputs = 2;
    let weights: Vec<f32> = (0..CHANNELS * inputs * TAPS).map(|v| v as f32).collect();
    let bias = vec![0.0; CHANNELS];
    let conv = PackedConv::new(inputs, CHANNELS, &weights, &bias).expect("valid shapes");
    for o in 0..CHANNELS {
        for i in 0..inputs {
            for k in 0..TAPS {
                let want = weights[(o * inputs + i) * TAPS + k];
                assert_eq!(conv.weight(o, i, k / 3, k % 3), want);
            }
        }
    }
    assert!(PackedConv::new(inputs, CHANNELS - 1, &weights, &bias).is_none());
    assert!(PackedConv::new(inputs, CHANNELS, &weights[1..], &bias).is_none());
}

fn random_weights(seed: &mut u32) -> StemWeights {
    let layers = LAYER_INPUTS.map(|inputs| random_conv(inputs, seed));
    StemWeights {
        norm: InstanceNorm::new(1e-5, 1.25, -0.5),
        layers,
    }
}

/// The stem layer by layer on whole maps, with the scalar convolution: no
/// bands, no threads.
fn whole_maps(weights: &StemWeights, input: GridSize, image: &[f32]) -> Vec<f32> {
    let GridSize { height, width } = input;
    let maps = [
        Layout::padded(1, height, width),
        Layout::padded(CHANNELS, height, width),
        Layout::padded(CHANNELS, height / 2, width / 2),
        Layout::padded(CHANNELS, height / 2, width / 2),
        Layout::dense(CHANNELS, height / 4, width / 4),
    ];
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
    let mut seed = 7;
    let weights = Arc::new(random_weights(&mut seed));
    let input = GridSize::new(32, 64);
    let image: Vec<f32> = (0..input.height * input.width)
        .map(|_| noise(&mut seed) + 0.5)
        .collect();
    let len = output_shape(input).iter().product();
    let want = whole_maps(&weights, input, &image);
    assert_eq!(want.len(), len);
    let scale = want.iter().fold(0.0f32, |a, &v| a.max(v.abs()));
    assert!(scale > 0.0, "the test stem is all zero");
    for isa in families() {
        for threads in [1, 2, 3] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("pool");
            let mut stem = Stem::with_isa(Arc::clone(&weights), input, isa)
                .expect("stem")
                .fork();
            let mut got = vec![f32::NAN; len];
            stem.run(&image, &mut got, (threads > 1).then_some(&pool));
            let worst = got
                .iter()
                .zip(&want)
                .map(|(g, w)| (g - w).abs())
                .fold(
                    0.0f32,
                    |a, d| if d.is_nan() { f32::INFINITY } else { a.max(d) },
                );
            let relative = worst / scale;
            assert!(
                relative <= TOLERANCE,
                "{isa:?}, {threads} threads: off by {worst} of {scale}"
            );
        }
    }
}

#[test]
fn sizes_the_kernels_cannot_tile_are_refused() {
    let weights = Arc::new(random_weights(&mut 3));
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
    let weights = random_weights(&mut 11);
    let bytes = file::to_bytes(&weights);
    assert_eq!(file::from_bytes(&bytes), Some(weights));
    assert_eq!(file::from_bytes(&bytes[1..]), None);
    assert_eq!(file::from_bytes(&[]), None);
}
