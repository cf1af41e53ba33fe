//! Times the phases of loading an ONNX graph in tract, side by side with
//! loading the same graph decluttered and saved as NNEF.
//!
//! ```text
//! cargo run --release -p liftfeat --example load_phases -- MODEL.onnx [HEIGHT WIDTH [RUNS]]
//! ```
//!
//! A development tool for the load + optimise goal (BENCHMARKS.md): it
//! reads tract directly, which the library hides.

use std::io::Cursor;
use std::time::{Duration, Instant};

use tract_onnx::prelude::*;
use tract_onnx::WithOnnx;

/// Default input size (rows, columns).
const DEFAULT_SIZE: (usize, usize) = (480, 640);
/// Timed runs unless given.
const DEFAULT_RUNS: usize = 4;

#[path = "support/args.rs"]
mod args;
use args::{arg, model_args, Res};

/// Parses `bytes` as ONNX with the input pinned to `1 x 1 x h x w`.
fn parse(bytes: &[u8], h: usize, w: usize) -> TractResult<InferenceModel> {
    tract_onnx::onnx()
        .model_for_read(&mut Cursor::new(bytes))?
        .with_input_fact(0, f32::fact([1, 1, h, w]).into())
}

fn main() -> Res<()> {
    let m = model_args("load_phases MODEL.onnx [HEIGHT WIDTH [RUNS]]", DEFAULT_SIZE)?;
    let (h, w) = (m.height, m.width);
    let runs = arg(&m.all, 4, DEFAULT_RUNS)?;
    let bytes = std::fs::read(&m.path)?;
    let nnef = tract_nnef::nnef().with_onnx();
    let mut tar = Vec::new();
    nnef.write_to_tar(
        &parse(&bytes, h, w)?.into_typed()?.into_decluttered()?,
        &mut tar,
    )?;
    println!("decluttered NNEF: {} bytes", tar.len());
    let ms = |d: Duration| d.as_secs_f64() * 1e3;
    for _ in 0..runs {
        let t0 = Instant::now();
        let model = parse(&bytes, h, w)?;
        let t1 = Instant::now();
        let typed = model.into_typed()?;
        let t2 = Instant::now();
        let mut plan = typed.into_decluttered()?;
        let t3 = Instant::now();
        plan.optimize()?;
        let _onnx = plan.into_runnable()?;
        let t4 = Instant::now();
        let reread = nnef.model_for_read(&mut Cursor::new(&tar))?;
        let t5 = Instant::now();
        let reread = reread.into_decluttered()?;
        let t6 = Instant::now();
        let _nnef = reread.into_optimized()?.into_runnable()?;
        let t7 = Instant::now();
        println!(
            "ONNX: parse {:.1} type {:.1} declutter {:.1} optimise {:.1} = {:.1} ms | \
             NNEF: read {:.1} declutter {:.1} optimise {:.1} = {:.1} ms",
            ms(t1 - t0),
            ms(t2 - t1),
            ms(t3 - t2),
            ms(t4 - t3),
            ms(t4 - t0),
            ms(t5 - t4),
            ms(t6 - t5),
            ms(t7 - t6),
            ms(t7 - t4)
        );
    }
    Ok(())
}
