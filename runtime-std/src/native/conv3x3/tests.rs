//! The SIMD kernels against the scalar definition, and test maps the other
//! native layers' tests share.
#![allow(unsafe_code)]

use super::layout::{Activation, Layout, PackedConv, Pass, PAIR, TAPS};
use super::{scalar, Isa};

/// Largest difference allowed between a kernel and the reference (sums of
/// up to 432 products of values below 1, in another order).
pub(crate) const TOLERANCE: f32 = 1e-5;

/// A deterministic value in `[-0.5, 0.5)`.
pub(crate) fn noise(seed: &mut u32) -> f32 {
    *seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
    (*seed >> 8) as f32 / (1u32 << 24) as f32 - 0.5
}

/// A convolution with random weights and biases.
pub(crate) fn random_conv(inputs: usize, outputs: usize, seed: &mut u32) -> PackedConv {
    let weights: Vec<f32> = (0..outputs * inputs * TAPS).map(|_| noise(seed)).collect();
    let bias: Vec<f32> = (0..outputs).map(|_| noise(seed)).collect();
    PackedConv::new(inputs, outputs, &weights, &bias).expect("valid shapes")
}

/// A padded map with random interior and zero border.
pub(crate) fn random_map(layout: &Layout, seed: &mut u32) -> Vec<f32> {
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

/// Largest `|a - b|` over two maps, infinite where a value is NaN.
pub(crate) fn worst_diff(a: &[f32], b: &[f32]) -> f32 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(
            0.0,
            |w, d| if d.is_nan() { f32::INFINITY } else { w.max(d) },
        )
}

/// A thread pool of `threads` workers.
pub(crate) fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("pool")
}

/// Every kernel family this CPU has.
pub(crate) fn families() -> Vec<Isa> {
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

/// One layer's case: input and output channels, map height and width,
/// LeakyReLU slope, pooling.
type Case = (usize, usize, usize, usize, f32, bool);

/// Output channels of the map the cases write into, after [`OFFSET`]
/// channels that must stay untouched.
const OFFSET: usize = 2;

/// Runs `isa` and the reference on one layer, writing at channel
/// [`OFFSET`] of a wider map; returns the largest difference over the
/// interior, infinite if a value was not written or a channel outside the
/// layer's was.
fn compare(isa: Isa, case: Case) -> f32 {
    let (inputs, outputs, height, width, slope, pool) = case;
    let mut seed = (inputs * 131 + outputs * 17 + height * 7 + width) as u32;
    let conv = random_conv(inputs, outputs, &mut seed);
    let act = Activation::leaky(slope).expect("slope in range");
    let sl = Layout::padded(inputs, height, width);
    let src = random_map(&sl, &mut seed);
    let (oh, ow) = if pool {
        (height / 2, width / 2)
    } else {
        (height, width)
    };
    let dl = Layout::padded(OFFSET + outputs + 1, oh, ow);
    let plane = dl.plane * OFFSET;
    let mut want = vec![0.0; dl.len()];
    scalar::conv(
        &src,
        &sl,
        &conv,
        &dl,
        0..height / PAIR,
        act,
        pool,
        |at, v| want[plane + at] = v,
    );
    // Poisoned output: every interior value of the layer's channels must be
    // written, and no other.
    let mut got = vec![f32::NAN; dl.len()];
    let pass = Pass {
        src: src.as_ptr(),
        sl: &sl,
        conv: &conv,
        // SAFETY: OFFSET planes lie inside `got`.
        dst: unsafe { got.as_mut_ptr().add(plane) },
        dl: &dl,
        act,
        pool,
    };
    // SAFETY: both maps match their layouts; one thread.
    unsafe { isa.conv(&pass, 0..height / PAIR) };
    let mut worst = 0.0f32;
    for c in 0..dl.channels {
        let inside = (OFFSET..OFFSET + outputs).contains(&c);
        for y in 0..oh {
            for x in 0..ow {
                let at = dl.index(c, y as isize, x as isize);
                if !inside {
                    if !got[at].is_nan() {
                        return f32::INFINITY;
                    }
                    continue;
                }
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

#[test]
fn every_kernel_matches_the_reference() {
    // Widths 48 and 80 leave a 16-column tail for the AVX-512 tile; 3, 8,
    // 16 and 32 outputs end in a partial block.
    let cases: [Case; 10] = [
        (1, 24, 4, 32, 0.0, false),
        (24, 24, 4, 32, 0.0, true),
        (24, 24, 6, 48, 0.0, false),
        (24, 24, 4, 80, 0.0, true),
        (1, 24, 2, 16, 0.0, false),
        (24, 3, 4, 32, 0.1, false),
        (16, 8, 2, 48, 0.1, false),
        (48, 16, 4, 16, 0.1, false),
        (64, 32, 2, 32, 0.1, false),
        (5, 7, 4, 32, 0.5, true),
    ];
    let isas = families();
    for isa in &isas {
        for &c in &cases {
            let d = compare(*isa, c);
            assert!(d <= TOLERANCE, "{isa:?}, {c:?}: off by {d}");
        }
    }
    eprintln!("3x3 kernels checked: {isas:?}");
}

#[test]
fn packing_keeps_every_weight() {
    let (inputs, outputs) = (2, 9);
    let weights: Vec<f32> = (0..outputs * inputs * TAPS).map(|v| v as f32).collect();
    let bias = vec![0.0; outputs];
    let conv = PackedConv::new(inputs, outputs, &weights, &bias).expect("valid shapes");
    assert_eq!(conv.blocks(), 2);
    for o in 0..outputs {
        for i in 0..inputs {
            for k in 0..TAPS {
                let want = weights[(o * inputs + i) * TAPS + k];
                assert_eq!(conv.weight(o, i, k / 3, k % 3), want);
            }
        }
    }
    assert!(PackedConv::new(inputs, outputs - 1, &weights, &bias).is_none());
    assert!(PackedConv::new(inputs, outputs, &weights[1..], &bias).is_none());
    assert!(PackedConv::new(0, 0, &[], &[]).is_none());
}

#[test]
fn leaky_slopes_outside_zero_to_one_are_refused() {
    assert!(Activation::leaky(-0.1).is_none());
    assert!(Activation::leaky(1.5).is_none());
    assert!(Activation::leaky(f32::NAN).is_none());
    let leaky = Activation::leaky(0.1).expect("in range");
    assert_eq!(leaky.apply(-2.0), -0.2);
    assert_eq!(leaky.apply(3.0), 3.0);
    assert_eq!(Activation::RELU.apply(-2.0), 0.0);
}

#[test]
fn narrower_families_tile_what_the_widest_cannot() {
    for isa in families() {
        let wide = isa.width_multiple();
        assert_eq!(isa.for_width(4 * wide), Some(isa));
        #[cfg(target_arch = "x86_64")]
        if isa == Isa::Avx512 {
            assert_eq!(isa.for_width(24), Some(Isa::Avx2));
        }
        if wide > 1 {
            assert_eq!(isa.for_width(wide + 4), None, "{isa:?}");
        }
    }
}
