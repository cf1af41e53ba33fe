//! Keypoint decoding on arbitrary logits (f32 or int8), grid sizes, valid
//! sizes, thresholds, NMS radii, modes and buffer lengths.
//!
//! Checks: no panic; on success every keypoint lies inside the valid image,
//! has an integer position and a score above the threshold, and the order is
//! the documented one (row-major in parity mode, score descending in top-k).
#![no_main]

use arbitrary::{Result, Unstructured};
use libfuzzer_sys::fuzz_target;
use liftfeat_core::detect::{detect, scratch_len, DetectConfig, DetectMode, MAX_NMS_RADIUS};
use liftfeat_core::view::{GridSize, Logits, LogitsView, QuantLogitsView};
use liftfeat_core::{Keypoint, CELL, KEYPOINT_CHANNELS};

/// Largest grid side in cells the fuzzer builds (keeps one run fast).
const MAX_CELLS: usize = 10;
/// Largest keypoint buffer.
const MAX_OUT: usize = 300;
/// Radii up to this are drawn, a few beyond the accepted maximum.
const MAX_RADIUS_DRAWN: usize = MAX_NMS_RADIUS + 4;

/// A float that is often ordinary and sometimes any bit pattern.
fn float(u: &mut Unstructured<'_>) -> Result<f32> {
    Ok(if u.ratio(1, 4)? {
        f32::from_bits(u.arbitrary()?)
    } else {
        f32::from(u.int_in_range::<i16>(-2000..=2000)?) / 100.0
    })
}

/// `needed` most of the time, otherwise a nearby or arbitrary length.
fn length(u: &mut Unstructured<'_>, needed: usize, most: usize) -> Result<usize> {
    Ok(match u.int_in_range(0..=3u8)? {
        0 => needed.saturating_sub(u.int_in_range(0..=3)?),
        1 => u.int_in_range(0..=most)?,
        _ => needed,
    })
}

fn run(u: &mut Unstructured<'_>) -> Result<()> {
    let cells = GridSize::new(
        u.int_in_range(0..=MAX_CELLS)?,
        u.int_in_range(0..=MAX_CELLS)?,
    );
    let image = GridSize::new(cells.height * CELL, cells.width * CELL);
    let valid = GridSize::new(
        u.int_in_range(0..=image.height + 1)?,
        u.int_in_range(0..=image.width + 1)?,
    );
    let threshold = if u.ratio(1, 8)? {
        f32::from_bits(u.arbitrary()?)
    } else {
        u.int_in_range(0..=99u8)? as f32 / 100.0
    };
    let mode = if u.arbitrary()? {
        DetectMode::Parity
    } else {
        DetectMode::TopK(u.int_in_range(0..=MAX_OUT)?)
    };
    let cfg = DetectConfig::new()
        .with_threshold(threshold)
        .with_nms_radius(u.int_in_range(0..=MAX_RADIUS_DRAWN)?)
        .with_mode(mode);
    let len = KEYPOINT_CHANNELS * cells.height * cells.width;
    let data_len = length(u, len, len + 2)?;
    let quantized = u.arbitrary::<bool>()?;
    let (f, q): (Vec<f32>, Vec<i8>) = if quantized {
        (
            Vec::new(),
            (0..data_len)
                .map(|_| u.arbitrary())
                .collect::<Result<_>>()?,
        )
    } else {
        (
            (0..data_len).map(|_| float(u)).collect::<Result<_>>()?,
            Vec::new(),
        )
    };
    let logits = if quantized {
        let scale = float(u)?;
        let zero_point = u.arbitrary()?;
        match QuantLogitsView::new(&q, cells, scale, zero_point) {
            Ok(v) => Logits::Int8(v),
            Err(_) => return Ok(()),
        }
    } else {
        match LogitsView::new(&f, cells) {
            Ok(v) => Logits::F32(v),
            Err(_) => return Ok(()),
        }
    };
    let needed = scratch_len(cells, &cfg);
    let mut scratch = vec![0.0f32; length(u, needed, needed + 8)?];
    let mut out = vec![Keypoint::default(); u.int_in_range(0..=MAX_OUT)?];
    let Ok(n) = detect(&logits, valid, &cfg, &mut scratch, &mut out) else {
        return Ok(());
    };
    assert!(n <= out.len(), "{n} keypoints written into {}", out.len());
    let kps = &out[..n];
    for kp in kps {
        assert!(
            kp.x >= 0.0 && kp.x < valid.width as f32 && kp.x.fract() == 0.0,
            "{kp:?}"
        );
        assert!(
            kp.y >= 0.0 && kp.y < valid.height as f32 && kp.y.fract() == 0.0,
            "{kp:?}"
        );
        assert!(
            kp.score > threshold && kp.score <= 1.0,
            "{kp:?} threshold {threshold}"
        );
    }
    for w in kps.windows(2) {
        let key = |k: &Keypoint| (k.y, k.x);
        match mode {
            DetectMode::Parity => assert!(key(&w[0]) < key(&w[1]), "order {w:?}"),
            DetectMode::TopK(_) => assert!(
                w[0].score > w[1].score || (w[0].score == w[1].score && key(&w[0]) < key(&w[1])),
                "order {w:?}"
            ),
        }
    }
    Ok(())
}

fuzz_target!(|data: &[u8]| {
    let _ = run(&mut Unstructured::new(data));
});
