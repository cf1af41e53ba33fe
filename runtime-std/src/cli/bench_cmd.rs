//! `liftfeat bench`: median per-stage timings on a synthetic image pair.

use std::time::{Duration, Instant};

use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use liftfeat::{Features, Image, Matches, PixelFormat};

use super::{matcher, ms, CliError, CommonArgs};

/// Shift of the second image against the first, in pixels (x, y).
const SHIFT: (usize, usize) = (7, 3);
/// Untimed runs before measuring (first-run allocations, caches).
const WARMUP: usize = 1;
/// Mid-gray, the mean of the synthetic texture.
const MID_GRAY: f32 = 128.0;
/// Amplitude of each of the two texture octaves.
const AMPLITUDE: f32 = 60.0;
/// Cell sizes of the two value-noise octaves, in pixels.
const OCTAVES: [f32; 2] = [23.0, 7.0];

/// Arguments of `liftfeat bench`.
#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Image size, WIDTHxHEIGHT.
    #[arg(long, default_value = "640x480", value_parser = parse_size)]
    size: (usize, usize),
    /// Timed iterations (each: two extractions and one matching).
    #[arg(long, default_value_t = 20)]
    iters: usize,
    /// Match int8 descriptors instead of f32.
    #[arg(long)]
    int8: bool,
    #[command(flatten)]
    pub(super) common: CommonArgs,
}

fn parse_size(s: &str) -> Result<(usize, usize), String> {
    let (w, h) = s
        .split_once('x')
        .ok_or_else(|| format!("expected WIDTHxHEIGHT, got {s}"))?;
    let side = |v: &str| {
        v.parse::<usize>()
            .ok()
            .filter(|&n| n > 0)
            .ok_or_else(|| format!("bad side {v} in {s}"))
    };
    Ok((side(w)?, side(h)?))
}

/// Integer hash of a lattice point to `[0, 1)`.
fn lattice(ix: i64, iy: i64) -> f32 {
    let mut h = (ix as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (iy as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
    h ^= h >> 31;
    h = h.wrapping_mul(0x1656_67B1_9E37_79F9);
    (h >> 40) as f32 / (1u64 << 24) as f32
}

/// Smooth value noise at `(x, y)` with lattice spacing `cell`.
fn noise(x: f32, y: f32, cell: f32) -> f32 {
    let (u, v) = (x / cell, y / cell);
    let (ix, iy) = (u.floor() as i64, v.floor() as i64);
    let smooth = |t: f32| t * t * (3.0 - 2.0 * t);
    let (fx, fy) = (smooth(u - u.floor()), smooth(v - v.floor()));
    let top = lattice(ix, iy) + fx * (lattice(ix + 1, iy) - lattice(ix, iy));
    let bottom = lattice(ix, iy + 1) + fx * (lattice(ix + 1, iy + 1) - lattice(ix, iy + 1));
    top + fy * (bottom - top)
}

/// A deterministic textured gray image, shifted by `(dx, dy)`.
fn texture(width: usize, height: usize, dx: usize, dy: usize) -> Result<Image, CliError> {
    let mut px = Vec::with_capacity(width * height);
    for y in 0..height {
        for x in 0..width {
            let (fx, fy) = ((x + dx) as f32, (y + dy) as f32);
            let v = MID_GRAY
                + OCTAVES
                    .iter()
                    .map(|&c| AMPLITUDE * (2.0 * noise(fx, fy, c) - 1.0))
                    .sum::<f32>();
            px.push(v.clamp(0.0, 255.0) as u8);
        }
    }
    Ok(Image::from_raw(px, width, height, PixelFormat::Gray8)?)
}

fn median(v: &mut [Duration]) -> Duration {
    v.sort_unstable();
    v.get(v.len() / 2).copied().unwrap_or_default()
}

/// Runs `liftfeat bench`.
pub fn run(args: &BenchArgs) -> Result<(), CliError> {
    let c = &args.common;
    let (w, h) = args.size;
    if args.iters == 0 {
        return Err(CliError::Usage("--iters must be at least 1".into()));
    }
    let (a, b) = (texture(w, h, 0, 0)?, texture(w, h, SHIFT.0, SHIFT.1)?);
    let bytes = c.model_bytes()?;
    let mut ex = c.extractor(&bytes, w, h)?;
    let load = ex.backend().load_timings();
    let mut m = matcher(args.int8)?;
    let (mut fa, mut fb, mut mm) = (Features::new(), Features::new(), Matches::new());
    let mut stages: [Vec<Duration>; 5] = Default::default();
    let bar = ProgressBar::new((args.iters + WARMUP) as u64);
    if let Ok(style) = ProgressStyle::with_template(
        "{bar:40} {pos}/{len} iterations, {elapsed} elapsed, eta {eta}",
    ) {
        bar.set_style(style);
    }
    for it in 0..args.iters + WARMUP {
        let ta = ex.extract_into(&a.view(), &mut fa)?;
        ex.extract_into(&b.view(), &mut fb)?;
        let t = Instant::now();
        m.match_into(&fa, &fb, &mut mm)?;
        let matching = t.elapsed();
        if it >= WARMUP {
            for (s, d) in
                stages
                    .iter_mut()
                    .zip([ta.preprocess, ta.network, ta.decode, ta.sampling, matching])
            {
                s.push(d);
            }
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    let [pre, net, dec, samp, mat] = stages.map(|mut s| ms(median(&mut s)));
    println!(
        "{w}x{h}, {} iterations, {} thread(s){}: {} + {} keypoints, {} matches | load: parse {:.0} ms, \
         optimise {:.0} ms | median per image: preprocess {pre:.2} ms, network {net:.2} ms, \
         decode {dec:.2} ms, sampling {samp:.2} ms | median per pair: matching {mat:.2} ms",
        args.iters,
        c.threads(),
        if args.int8 { ", int8 matching" } else { "" },
        fa.len(),
        fb.len(),
        mm.len(),
        ms(load.parse),
        ms(load.typing + load.optimise),
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn size_parses_width_by_height() {
        assert_eq!(parse_size("640x480"), Ok((640, 480)));
        assert!(parse_size("640").is_err());
        assert!(parse_size("0x480").is_err());
    }

    #[test]
    fn shifted_texture_equals_the_original_moved() {
        let a = texture(20, 10, 0, 0).unwrap();
        let b = texture(20, 10, 2, 1).unwrap();
        assert_eq!(b.as_bytes()[0], a.as_bytes()[20 + 2]);
        assert!(
            a.as_bytes().iter().any(|&v| v != a.as_bytes()[0]),
            "texture is not flat"
        );
    }
}
