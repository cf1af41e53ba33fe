//! Per-operator profile of an ONNX graph in tract, as the runtime loads it.
//!
//! ```text
//! cargo run --release -p liftfeat --example profile_ops -- MODEL.onnx [HEIGHT WIDTH [THREADS [RUNS]]]
//! ```
//!
//! Pins the input to `1 x 1 x HEIGHT x WIDTH` (default 480 x 640), optimises,
//! runs the plan `RUNS` times (default 5, after one warm-up) timing every
//! node, and prints the time per operator kind and the slowest nodes, with
//! tract's own description of each matrix product (the kernel it selected).
//! A development tool: it reads tract directly, which the library hides.

use std::collections::HashMap;
use std::sync::Arc;
use std::time::{Duration, Instant};

use tract_onnx::prelude::*;

/// Default input size (rows, columns) and runs.
const DEFAULT_SIZE: (usize, usize) = (480, 640);
/// Timed runs unless given.
const DEFAULT_RUNS: usize = 5;
/// Slowest nodes listed.
const TOP_NODES: usize = 25;
/// Milliseconds per second.
const MS: f64 = 1e3;

#[path = "support/args.rs"]
mod args;
use args::{arg, model_args, Res};

fn main() -> Res<()> {
    let m = model_args(
        "profile_ops MODEL.onnx [H W [THREADS [RUNS]]]",
        DEFAULT_SIZE,
    )?;
    let (path, height, width) = (m.path.as_str(), m.height, m.width);
    let threads: usize = arg(&m.all, 4, 1)?;
    let runs: usize = arg(&m.all, 5, DEFAULT_RUNS)?;
    let t0 = Instant::now();
    let model = tract_onnx::onnx()
        .model_for_path(path)?
        .with_input_fact(0, f32::fact([1, 1, height, width]).into())?
        .into_optimized()?;
    let load = t0.elapsed();
    let mut options = RunOptions::default();
    if threads > 1 {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()?;
        options.executor = Some(tract_linalg::multithread::Executor::MultiThread(Arc::new(
            pool,
        )));
    }
    let plan = model.into_runnable_with_options(&options)?;
    let mut state = plan.spawn()?;
    let input = Tensor::zero::<f32>(&[1, 1, height, width])?;
    let mut per_node: HashMap<usize, Duration> = HashMap::new();
    let mut total = Duration::ZERO;
    for run in 0..=runs {
        let timed = run > 0;
        let inputs: TVec<TValue> = tvec!(input.clone().into_tvalue());
        let start = Instant::now();
        state.run_plan_with_eval(inputs, |ctx, op_state, node, inputs| {
            let t = Instant::now();
            let out = tract_onnx::tract_core::plan::eval(ctx, op_state, node, inputs);
            if timed {
                *per_node.entry(node.id).or_default() += t.elapsed();
            }
            out
        })?;
        if timed {
            total += start.elapsed();
        }
    }
    let graph = plan.model();
    println!("tract ISA set: {:?}", tract_linalg::isa::native());
    #[cfg(target_arch = "x86_64")]
    println!(
        "AMX int8 usable (CPUID + Linux XTILEDATA permission granted): {}",
        tract_linalg::x86_64::amx::has_amx_int8()
    );
    let per_run = |d: Duration| d.as_secs_f64() * MS / runs.max(1) as f64;
    println!(
        "{path} {height}x{width}, {threads} thread(s), {runs} runs: load+optimise {:.0} ms, \
         run {:.1} ms, {} nodes",
        load.as_secs_f64() * MS,
        per_run(total),
        graph.nodes().len()
    );
    let mut by_op: HashMap<String, (Duration, usize)> = HashMap::new();
    for (&id, &d) in &per_node {
        let e = by_op
            .entry(graph.node(id).op().name().to_string())
            .or_default();
        e.0 += d;
        e.1 += 1;
    }
    let mut ops: Vec<_> = by_op.into_iter().collect();
    ops.sort_by_key(|o| std::cmp::Reverse(o.1 .0));
    println!("| op | nodes | ms per run | share |");
    println!("|---|---|---|---|");
    for (name, (d, n)) in &ops {
        let share = d.as_secs_f64() / total.as_secs_f64().max(f64::MIN_POSITIVE) * 100.0;
        println!("| {name} | {n} | {:.1} | {share:.0} % |", per_run(*d));
    }
    let mut nodes: Vec<_> = per_node.into_iter().collect();
    nodes.sort_by_key(|n| std::cmp::Reverse(n.1));
    println!("\nslowest nodes:");
    for (id, d) in nodes.iter().take(TOP_NODES) {
        let node = graph.node(*id);
        let info = node.op().info().unwrap_or_default().join("; ");
        println!(
            "{:8.2} ms  {} [{}]  {}",
            per_run(*d),
            node.name,
            node.op().name(),
            info
        );
    }
    Ok(())
}
