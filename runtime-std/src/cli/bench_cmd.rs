//! `liftfeat bench`: median per-stage timings on a synthetic image pair (or
//! a given image), as text or JSON, and optionally the 4096 x 4096 MNN
//! kernels on synthetic descriptors.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use liftfeat::{isa, Features, Image, MatchOptions, Matcher, Matches, PixelFormat, DESCRIPTOR_DIM};
use liftfeat_core::quant::quantize;
use serde::Serialize;

use super::{check_size_flag, matcher, ms, CliError, CommonArgs};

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
/// Descriptors per side of the synthetic MNN benchmark (`--mnn`).
const MNN_COUNT: usize = 4096;
/// Their dimension.
const MNN_DIM: usize = liftfeat_core::DESCRIPTOR_DIM;
/// Seeds of the two synthetic descriptor sets (xorshift32, non-zero).
const MNN_SEEDS: (u32, u32) = (0x1234_5678, 0x9abc_def1);
/// Kibibytes per mebibyte (`/proc` reports KiB).
const KIB_PER_MIB: f64 = 1024.0;

/// Arguments of `liftfeat bench`.
#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Image size, WIDTHxHEIGHT.
    #[arg(long, default_value = "640x480", value_parser = parse_size)]
    size: (usize, usize),
    /// Timed iterations (each: two extractions and one matching).
    #[arg(long, default_value_t = 20)]
    iters: usize,
    /// Match the int8 descriptors (exact integer dot products) instead of
    /// the f32 ones. The network's weights are `--precision`.
    #[arg(long = "int8-descriptors")]
    int8: bool,
    /// Use this image (both sides of the pair) instead of the synthetic
    /// texture; `--size` is then ignored.
    #[arg(long, value_name = "PATH")]
    image: Option<PathBuf>,
    /// Also time f32 and int8 MNN of two synthetic 4096 x 4096 sets (dim 64),
    /// on `--threads` threads and on one.
    #[arg(long)]
    mnn: bool,
    /// Print one JSON object instead of the text summary.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    pub(super) common: CommonArgs,
}

/// Parses `WIDTHxHEIGHT` (both positive).
pub(super) fn parse_size(s: &str) -> Result<(usize, usize), String> {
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

/// Parts of the network timed separately ([`NetworkParts`]).
const PARTS: usize = 6;

/// Median milliseconds of each part of the network
/// (`liftfeat::PartTimings`); zero for a part that did not run.
#[derive(Serialize, Debug)]
struct NetworkParts {
    stem: f64,
    fusion: f64,
    normal_head: f64,
    heads: f64,
    lifting: f64,
    tract: f64,
}

/// What `--json` prints: milliseconds, medians over the timed iterations.
#[derive(Serialize, Debug)]
struct Report {
    width: usize,
    height: usize,
    iterations: usize,
    threads: usize,
    /// The network's weights: `fp32`, `int8`, or `file` for `--model`.
    precision: &'static str,
    /// The best instruction set of this CPU (`liftfeat::isa::host_isa`).
    host_isa: &'static str,
    /// The cap set by `LIFTFEAT_ISA` (`None`: unset, no cap).
    max_isa: Option<&'static str>,
    /// The kernels of the network's native parts (`None`: tract's).
    native_isa: Option<&'static str>,
    /// The kernels that matched f32 and int8 descriptors.
    matching_isa_f32: &'static str,
    /// See `matching_isa_f32`.
    matching_isa_i8: &'static str,
    /// Whether the network's first stages ran natively (`Model::native_stem`).
    native_stem: bool,
    /// Whether its normal head ran natively (`Model::native_normals`).
    native_normals: bool,
    /// Whether its keypoint and descriptor heads ran natively
    /// (`Model::native_heads`).
    native_heads: bool,
    /// Whether its lifting ran natively (`Model::native_lifting`).
    native_lifting: bool,
    /// Whether its stages 4-5 and fusion ran natively
    /// (`Model::native_fusion`).
    native_fusion: bool,
    keypoints: usize,
    matches: usize,
    load_parse_ms: f64,
    load_optimise_ms: f64,
    preprocess_ms: f64,
    network_ms: f64,
    /// Of the first image's network time, each native part's and tract's
    /// (`Model::part_timings`).
    network_parts_ms: NetworkParts,
    decode_ms: f64,
    sampling_ms: f64,
    /// Whole `extract_into` call, wall time.
    extract_ms: f64,
    /// Matching the pair's own features (`--int8` picks the precision).
    matching_ms: f64,
    /// `--mnn`: MNN of two synthetic 4096-descriptor sets, on `threads`.
    mnn_f32_4096_ms: Option<f64>,
    /// `--mnn`: the same, int8.
    mnn_i8_4096_ms: Option<f64>,
    /// `--mnn`: f32 on one thread, in the same run.
    mnn_f32_4096_one_thread_ms: Option<f64>,
    /// `--mnn`: int8 on one thread, in the same run.
    mnn_i8_4096_one_thread_ms: Option<f64>,
    /// Peak resident memory of this process after its first extract
    /// (Linux `VmHWM`; `None` elsewhere).
    peak_rss_mib: Option<f64>,
}

/// This process's peak resident set so far, in MiB (Linux only).
fn peak_rss_mib() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / KIB_PER_MIB)
}

/// Deterministic pseudo-random unit vectors (xorshift32 from `state`).
fn unit_vectors(count: usize, dim: usize, mut state: u32) -> Vec<f32> {
    let mut v = Vec::with_capacity(count * dim);
    for _ in 0..count * dim {
        state ^= state << 13;
        state ^= state >> 17;
        state ^= state << 5;
        v.push(state as f32 / u32::MAX as f32 - 0.5);
    }
    for row in v.chunks_exact_mut(dim) {
        let norm = row.iter().map(|x| x * x).sum::<f32>().sqrt();
        row.iter_mut().for_each(|x| *x /= norm);
    }
    v
}

/// Median MNN times (ms) of two synthetic 4096-sets.
#[derive(Clone, Copy, Debug)]
struct MnnTimes {
    /// f32 and int8 on the command's threads.
    f32: f64,
    i8: f64,
    /// The same on one thread, measured alternately in the same run.
    f32_one_thread: f64,
    i8_one_thread: f64,
}

/// Times f32 and int8 MNN on `threads` threads and on one, `iters` runs each.
fn mnn_bench(iters: usize, threads: usize) -> Result<MnnTimes, CliError> {
    let a = unit_vectors(MNN_COUNT, MNN_DIM, MNN_SEEDS.0);
    let b = unit_vectors(MNN_COUNT, MNN_DIM, MNN_SEEDS.1);
    let (mut qa, mut qb) = (vec![0i8; a.len()], vec![0i8; b.len()]);
    let core = |e: liftfeat_core::Error| CliError::Lib(e.into());
    quantize(&a, &mut qa).map_err(core)?;
    quantize(&b, &mut qb).map_err(core)?;
    let mut many = Matcher::new(MatchOptions::new().with_threads(threads))?;
    let mut one = Matcher::new(MatchOptions::new())?;
    let mut out = Matches::new();
    let mut times: [Vec<Duration>; 4] = Default::default();
    for it in 0..iters + WARMUP {
        let mut run = |k: usize, m: &mut Matcher, int8: bool| -> Result<(), CliError> {
            let t = Instant::now();
            if int8 {
                m.match_descriptors_i8(&qa, &qb, &mut out)?;
            } else {
                m.match_descriptors_f32(&a, &b, &mut out)?;
            }
            if it >= WARMUP {
                times[k].push(t.elapsed());
            }
            Ok(())
        };
        run(0, &mut many, false)?;
        run(1, &mut many, true)?;
        run(2, &mut one, false)?;
        run(3, &mut one, true)?;
    }
    let [f32, i8, f32_one_thread, i8_one_thread] = times.map(|mut t| ms(median(&mut t)));
    Ok(MnnTimes {
        f32,
        i8,
        f32_one_thread,
        i8_one_thread,
    })
}

/// Runs `liftfeat bench`.
pub fn run(args: &BenchArgs) -> Result<(), CliError> {
    let c = &args.common;
    let (w, h) = args.size;
    if args.iters == 0 {
        return Err(CliError::Usage("--iters must be at least 1".into()));
    }
    let (a, b) = match &args.image {
        Some(path) => {
            let img = c.open(path)?;
            (img.clone(), img)
        }
        None => {
            check_size_flag("--size", (w, h), c.max_pixels, Some("--max-pixels"))?;
            (texture(w, h, 0, 0)?, texture(w, h, SHIFT.0, SHIFT.1)?)
        }
    };
    let (w, h) = (a.width(), a.height());
    let bytes = c.model_bytes()?;
    let mut ex = c.extractor(&bytes, w, h)?;
    let load = ex.backend().load_timings();
    let native_stem = ex.backend().native_stem();
    let native_normals = ex.backend().native_normals();
    let native_heads = ex.backend().native_heads();
    let native_lifting = ex.backend().native_lifting();
    let native_fusion = ex.backend().native_fusion();
    let mut m = matcher(args.int8, c.threads())?;
    let (mut fa, mut fb, mut mm) = (Features::new(), Features::new(), Matches::new());
    let mut stages: [Vec<Duration>; 6] = Default::default();
    let mut parts: [Vec<Duration>; PARTS] = Default::default();
    let mut peak = None;
    let bar = if args.json {
        ProgressBar::hidden()
    } else {
        ProgressBar::new((args.iters + WARMUP) as u64)
    };
    if let Ok(style) = ProgressStyle::with_template(
        "{bar:40} {pos}/{len} iterations, {elapsed} elapsed, eta {eta}",
    ) {
        bar.set_style(style);
    }
    for it in 0..args.iters + WARMUP {
        let t = Instant::now();
        let ta = ex.extract_into(&a.view(), &mut fa)?;
        let extract = t.elapsed();
        let p = ex.backend().part_timings();
        if it == 0 {
            peak = peak_rss_mib();
        }
        ex.extract_into(&b.view(), &mut fb)?;
        let t = Instant::now();
        m.match_into(&fa, &fb, &mut mm)?;
        let matching = t.elapsed();
        if it >= WARMUP {
            for (s, d) in stages.iter_mut().zip([
                ta.preprocess,
                ta.network,
                ta.decode,
                ta.sampling,
                extract,
                matching,
            ]) {
                s.push(d);
            }
            for (s, d) in
                parts
                    .iter_mut()
                    .zip([p.stem, p.fusion, p.normal_head, p.heads, p.lifting, p.tract])
            {
                s.push(d);
            }
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    let [pre, net, dec, samp, total, mat] = stages.map(|mut s| ms(median(&mut s)));
    let [stem, fusion, normal_head, heads, lifting, tract] = parts.map(|mut s| ms(median(&mut s)));
    let mnn = if args.mnn {
        Some(mnn_bench(args.iters, c.threads())?)
    } else {
        None
    };
    if args.json {
        let report = Report {
            width: w,
            height: h,
            iterations: args.iters,
            threads: c.threads(),
            precision: if c.net.model_is_embedded() {
                c.net.precision().name()
            } else {
                "file"
            },
            host_isa: isa::host_isa().name(),
            max_isa: isa::apply_isa_env()?.map(|cap| cap.name()),
            native_isa: isa::native_network_isa(),
            matching_isa_f32: isa::active_isa_f32(DESCRIPTOR_DIM).name(),
            matching_isa_i8: isa::active_isa_i8(DESCRIPTOR_DIM).name(),
            native_stem,
            native_normals,
            native_heads,
            native_lifting,
            native_fusion,
            keypoints: fa.len(),
            matches: mm.len(),
            load_parse_ms: ms(load.parse),
            load_optimise_ms: ms(load.typing + load.optimise),
            preprocess_ms: pre,
            network_ms: net,
            network_parts_ms: NetworkParts {
                stem,
                fusion,
                normal_head,
                heads,
                lifting,
                tract,
            },
            decode_ms: dec,
            sampling_ms: samp,
            extract_ms: total,
            matching_ms: mat,
            mnn_f32_4096_ms: mnn.map(|m| m.f32),
            mnn_i8_4096_ms: mnn.map(|m| m.i8),
            mnn_f32_4096_one_thread_ms: mnn.map(|m| m.f32_one_thread),
            mnn_i8_4096_one_thread_ms: mnn.map(|m| m.i8_one_thread),
            peak_rss_mib: peak,
        };
        let text = serde_json::to_string(&report)
            .map_err(|e| CliError::Usage(format!("cannot write JSON: {e}")))?;
        println!("{text}");
        return Ok(());
    }
    if let Some(t) = mnn {
        println!(
            "MNN {MNN_COUNT} x {MNN_COUNT}, dim {MNN_DIM}: {} thread(s): f32 {:.2} ms, int8 {:.2} ms | \
             1 thread: f32 {:.2} ms, int8 {:.2} ms",
            c.threads(),
            t.f32,
            t.i8,
            t.f32_one_thread,
            t.i8_one_thread
        );
    }
    println!(
        "{w}x{h}, {} iterations, {} thread(s){}{}{}{}{}{}: {} + {} keypoints, {} matches | load: parse {:.0} ms, \
         optimise {:.0} ms | median per image: preprocess {pre:.2} ms, network {net:.2} ms, \
         decode {dec:.2} ms, sampling {samp:.2} ms, extract {total:.2} ms | median per pair: matching {mat:.2} ms",
        args.iters,
        c.threads(),
        if args.int8 { ", int8 matching" } else { "" },
        if native_stem { ", native stem" } else { "" },
        if native_fusion { ", native stages 4-5 and fusion" } else { "" },
        if native_normals { ", native normal head" } else { "" },
        if native_heads { ", native keypoint and descriptor heads" } else { "" },
        if native_lifting { ", native lifting" } else { "" },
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
    fn synthetic_descriptors_are_unit_and_distinct() {
        let v = unit_vectors(3, MNN_DIM, MNN_SEEDS.0);
        for row in v.chunks_exact(MNN_DIM) {
            let norm = row.iter().map(|x| x * x).sum::<f32>().sqrt();
            assert!((norm - 1.0).abs() < 1e-5, "norm {norm}");
        }
        assert_ne!(v[..MNN_DIM], v[MNN_DIM..2 * MNN_DIM]);
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn peak_memory_is_read_on_linux() {
        assert!(peak_rss_mib().is_some_and(|m| m > 0.0));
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
