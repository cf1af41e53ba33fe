//! Peak resident memory of loading the embedded model and extracting one
//! frame of a given size (Linux: `VmHWM` of `/proc/self/status`).
//!
//!     cargo run --release -p liftfeat --example peak_memory -- 640x480
//!
//! Run once per size: the peak is per process.

use std::error::Error;

use liftfeat::{ExtractConfig, Extractor, ImageView, Model, ModelConfig};

/// Keypoints kept, as the CLI does by default.
const TOP_K: usize = 4096;
/// Multiplier and increment of the noise generator (Knuth's MMIX LCG).
const LCG_MUL: u64 = 6_364_136_223_846_793_005;
const LCG_INC: u64 = 1_442_695_040_888_963_407;
/// KiB per MiB.
const KIB_PER_MIB: f64 = 1024.0;

/// A field of `/proc/self/status` in MiB (`VmHWM`: peak, `VmRSS`: now).
fn status_mib(field: &str) -> Result<f64, Box<dyn Error>> {
    let status = std::fs::read_to_string("/proc/self/status")?;
    let line = status
        .lines()
        .find(|l| l.starts_with(field))
        .ok_or_else(|| format!("no {field} in /proc/self/status"))?;
    let kib: f64 = line
        .split_whitespace()
        .nth(1)
        .ok_or("malformed status line")?
        .parse()?;
    Ok(kib / KIB_PER_MIB)
}

fn main() -> Result<(), Box<dyn Error>> {
    let arg = std::env::args()
        .nth(1)
        .ok_or("usage: peak_memory WIDTHxHEIGHT")?;
    let (w, h) = arg.split_once('x').ok_or("size must be WIDTHxHEIGHT")?;
    let (width, height): (usize, usize) = (w.parse()?, h.parse()?);
    let mut state = 1u64;
    let pixels: Vec<u8> = (0..width * height)
        .map(|_| {
            state = state.wrapping_mul(LCG_MUL).wrapping_add(LCG_INC);
            (state >> 56) as u8
        })
        .collect();
    let model = Model::embedded(ModelConfig::for_image(width, height))?;
    let after_load = status_mib("VmRSS")?;
    let cfg = ExtractConfig::new()
        .with_top_k(Some(TOP_K))
        .with_max_pixels(width * height);
    let mut ex = Extractor::new(model, cfg)?;
    let f = ex.extract(&ImageView::gray(&pixels, width, height)?)?;
    println!(
        "{width}x{height}: {} keypoints, RSS after model load {:.1} MiB, peak RSS {:.1} MiB",
        f.len(),
        after_load,
        status_mib("VmHWM")?
    );
    Ok(())
}
