//! Times the phases of loading an ONNX graph in tract, side by side with
//! loading the same graph decluttered and saved as NNEF, three ways.
//!
//! ```text
//! cargo run --release -p liftfeat --example load_phases -- MODEL.onnx [HEIGHT WIDTH [RUNS]]
//! ```
//!
//! - ONNX: parse, type, declutter, optimise (the runtime's path);
//! - fixed-size NNEF: read, declutter again, optimise;
//! - fixed-size NNEF: read, optimise only (checked against the ONNX plan);
//! - symbolic NNEF (H = 32 a, W = 32 b): read, bind a and b, optimise.
//!
//! A development tool for the load + optimise goal (BENCHMARKS.md): it
//! reads tract directly, which the library hides.

use std::collections::HashMap;
use std::io::Cursor;
use std::sync::Arc;
use std::time::{Duration, Instant};

use tract_onnx::prelude::*;
use tract_onnx::WithOnnx;

/// Default input size (rows, columns).
const DEFAULT_SIZE: (usize, usize) = (480, 640);
/// Timed runs unless given.
const DEFAULT_RUNS: usize = 4;
/// The network's input sides are multiples of this (MODEL.md section 1).
const SIDE_MULTIPLE: usize = 32;
/// Odd multiplier and modulus of the seeded test input.
const SEED_INPUT: (usize, usize) = (7919, 251);

#[path = "support/args.rs"]
mod args;
use args::{arg, model_args, Res};

type Plan = Arc<TypedRunnableModel>;

/// Milliseconds of a duration.
fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

/// Parses `bytes` as ONNX with the input pinned to `1 x 1 x h x w`.
fn parse(bytes: &[u8], h: usize, w: usize) -> TractResult<InferenceModel> {
    tract_onnx::onnx()
        .model_for_read(&mut Cursor::new(bytes))?
        .with_input_fact(0, f32::fact([1, 1, h, w]).into())
}

/// The decluttered graph with input `1 x 1 x 32a x 32b`, a and b symbols.
fn symbolic_model(bytes: &[u8]) -> TractResult<TypedModel> {
    let model = tract_onnx::onnx().model_for_read(&mut Cursor::new(bytes))?;
    let side = |name: &str| TDim::from(model.symbols.sym(name)) * SIDE_MULTIPLE as i64;
    let shape: [TDim; 4] = [1.into(), 1.into(), side("a"), side("b")];
    model
        .with_input_fact(0, f32::fact(shape).into())?
        .into_typed()?
        .into_decluttered()
}

/// Binds the symbols of the input's height and width so that they are `h`, `w`.
fn bind_sides(model: TypedModel, h: usize, w: usize) -> TractResult<TypedModel> {
    let shape = model.input_fact(0)?.shape.to_tvec();
    let mut subs = HashMap::new();
    for (dim, value) in shape[2..].iter().zip([h, w]) {
        for sym in dim.symbols() {
            subs.insert(sym, ((value / SIDE_MULTIPLE) as i64).into());
        }
    }
    model.set_symbols(&subs)
}

/// Whether two plans give exactly equal outputs on one seeded input.
fn same_outputs(a: &Plan, b: &Plan, h: usize, w: usize) -> TractResult<bool> {
    let (mul, modulus) = SEED_INPUT;
    let pixels: Vec<f32> = (0..h * w)
        .map(|i| ((i * mul) % modulus) as f32 / modulus as f32)
        .collect();
    let input = tract_ndarray::Array4::from_shape_vec((1, 1, h, w), pixels)?;
    let run = |p: &Plan| p.run(tvec!(Tensor::from(input.clone()).into_tvalue()));
    let (x, y) = (run(a)?, run(b)?);
    Ok(x.len() == y.len()
        && x.iter().zip(y.iter()).all(|(p, q)| {
            p.close_enough(
                q,
                tract_onnx::tract_core::tract_data::internal::Approximation::Exact,
            )
            .is_ok()
        }))
}

/// Optimises (codegen only) and plans `model`; returns it with the time taken.
fn codegen(mut model: TypedModel) -> TractResult<(Plan, Duration)> {
    let t = Instant::now();
    model.optimize()?;
    let plan = model.into_runnable()?;
    Ok((plan, t.elapsed()))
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
    let mut symbolic_tar = Vec::new();
    nnef.write_to_tar(&symbolic_model(&bytes)?, &mut symbolic_tar)?;
    println!(
        "decluttered NNEF: {} bytes at {h}x{w}, {} bytes symbolic",
        tar.len(),
        symbolic_tar.len()
    );
    for _ in 0..runs {
        let t0 = Instant::now();
        let model = parse(&bytes, h, w)?;
        let t1 = Instant::now();
        let typed = model.into_typed()?;
        let t2 = Instant::now();
        let decluttered = typed.into_decluttered()?;
        let t3 = Instant::now();
        let (onnx_plan, onnx_opt) = codegen(decluttered)?;

        let t4 = Instant::now();
        let reread = nnef.model_for_read(&mut Cursor::new(&tar))?;
        let t5 = Instant::now();
        let reread = reread.into_decluttered()?;
        let t6 = Instant::now();
        let _plan = reread.into_optimized()?.into_runnable()?;
        let t7 = Instant::now();

        let (fixed_plan, fixed_opt) = codegen(nnef.model_for_read(&mut Cursor::new(&tar))?)?;
        let t8 = Instant::now();
        let fixed_same = same_outputs(&onnx_plan, &fixed_plan, h, w)?;

        let t9 = Instant::now();
        let bound = bind_sides(nnef.model_for_read(&mut Cursor::new(&symbolic_tar))?, h, w)?;
        let bind = t9.elapsed();
        let (bound_plan, bound_opt) = codegen(bound)?;
        let bound_same = same_outputs(&onnx_plan, &bound_plan, h, w)?;

        println!(
            "ONNX: parse {:.1} type {:.1} declutter {:.1} optimise {:.1} = {:.1} ms | \
             NNEF: read {:.1} declutter {:.1} optimise {:.1} = {:.1} ms",
            ms(t1 - t0),
            ms(t2 - t1),
            ms(t3 - t2),
            ms(onnx_opt),
            ms(t4 - t0),
            ms(t5 - t4),
            ms(t6 - t5),
            ms(t7 - t6),
            ms(t7 - t4)
        );
        println!(
            "  NNEF read + optimise only: {:.1} ms (optimise {:.1}; outputs equal to ONNX: {fixed_same}) | \
             symbolic NNEF: read + bind {:.1}, optimise {:.1} = {:.1} ms (outputs equal: {bound_same})",
            ms(t8 - t7),
            ms(fixed_opt),
            ms(bind),
            ms(bound_opt),
            ms(bind + bound_opt)
        );
    }
    Ok(())
}
