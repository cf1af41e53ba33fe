//! Descriptor and normal sampling at arbitrary keypoints (out of range, NaN,
//! infinite, huge), over arbitrary maps, image sizes and output lengths.
//!
//! Checks: no panic; on success, for a map of bounded finite values every
//! sampled vector is finite with norm at most 1 (or zero).
#![no_main]

use arbitrary::{Result, Unstructured};
use libfuzzer_sys::fuzz_target;
use liftfeat_core::sample::{sample_descriptors, sample_normals, Interpolation};
use liftfeat_core::view::{DescriptorMapView, GridSize, NormalMapView};
use liftfeat_core::{Keypoint, NORMAL_CHANNELS};

/// Largest descriptor length drawn.
const MAX_DIM: usize = 8;
/// Largest map side drawn.
const MAX_SIDE: usize = 12;
/// Largest keypoint count drawn.
const MAX_KPS: usize = 24;
/// Map values up to this magnitude count as "bounded".
const BOUNDED: f32 = 1.0e6;
/// Tolerance on the unit norm of a sampled vector.
const NORM_TOL: f32 = 1.0e-4;

fn float(u: &mut Unstructured<'_>) -> Result<f32> {
    Ok(match u.int_in_range(0..=7u8)? {
        0 => f32::from_bits(u.arbitrary()?),
        1 => [
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::MAX,
            f32::MIN,
            -0.0,
            1e30,
            -1e30,
        ][u.int_in_range(0..=7)?],
        _ => f32::from(u.int_in_range::<i16>(-400..=400)?) / 10.0,
    })
}

fn side(u: &mut Unstructured<'_>) -> Result<usize> {
    Ok(match u.int_in_range(0..=5u8)? {
        0 => u.arbitrary()?,
        1 => usize::MAX - u.int_in_range(0..=2)?,
        _ => u.int_in_range(0..=4 * MAX_SIDE)?,
    })
}

fn out_len(u: &mut Unstructured<'_>, needed: usize) -> Result<usize> {
    Ok(if u.ratio(1, 6)? {
        u.int_in_range(0..=needed + 4)?
    } else {
        needed
    })
}

fn check(out: &[f32], dim: usize, bounded: bool) {
    if !bounded {
        return;
    }
    for v in out.chunks_exact(dim) {
        let norm: f32 = v.iter().map(|x| x * x).sum::<f32>().sqrt();
        assert!(
            v.iter().all(|x| x.is_finite()) && norm <= 1.0 + NORM_TOL,
            "{v:?}"
        );
    }
}

fn run(u: &mut Unstructured<'_>) -> Result<()> {
    let interp = if u.arbitrary()? {
        Interpolation::Bicubic
    } else {
        Interpolation::Bilinear
    };
    let dim = u.int_in_range(1..=MAX_DIM)?;
    let cells = GridSize::new(u.int_in_range(0..=MAX_SIDE)?, u.int_in_range(0..=MAX_SIDE)?);
    let map_len = dim * cells.height * cells.width;
    let map: Vec<f32> = (0..map_len).map(|_| float(u)).collect::<Result<_>>()?;
    let bounded = map.iter().all(|v| v.abs() <= BOUNDED);
    let kps: Vec<Keypoint> = (0..u.int_in_range(0..=MAX_KPS)?)
        .map(|_| {
            Ok(Keypoint {
                x: float(u)?,
                y: float(u)?,
                score: float(u)?,
            })
        })
        .collect::<Result<_>>()?;
    let image = GridSize::new(side(u)?, side(u)?);
    if let Ok(view) = DescriptorMapView::new(&map, dim, cells) {
        let mut out = vec![f32::NAN; out_len(u, kps.len() * dim)?];
        if sample_descriptors(&view, image, &kps, interp, &mut out).is_ok() {
            check(&out, dim, bounded);
        }
    }
    let pixels = GridSize::new(u.int_in_range(0..=MAX_SIDE)?, u.int_in_range(0..=MAX_SIDE)?);
    let normals: Vec<f32> = (0..NORMAL_CHANNELS * pixels.height * pixels.width)
        .map(|_| float(u))
        .collect::<Result<_>>()?;
    let bounded = normals.iter().all(|v| v.abs() <= BOUNDED);
    if let Ok(view) = NormalMapView::new(&normals, pixels) {
        let mut out = vec![f32::NAN; out_len(u, kps.len() * NORMAL_CHANNELS)?];
        if sample_normals(&view, &kps, interp, &mut out).is_ok() {
            check(&out, NORMAL_CHANNELS, bounded);
        }
    }
    Ok(())
}

fuzz_target!(|data: &[u8]| {
    let _ = run(&mut Unstructured::new(data));
});
