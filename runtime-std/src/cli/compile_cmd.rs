//! `liftfeat compile`: an ONNX model compiled for one input size
//! ([`liftfeat::Model::compile`]), which `--model` then loads faster than
//! the ONNX of a graph the native kernels do not take.

use std::path::PathBuf;

use clap::Args;
use liftfeat::{Model, ModelConfig, ModelPrecision, DEFAULT_MAX_PIXELS};

use super::bench_cmd::parse_size;
use super::{check_size_flag, output, paths, CliError, ModelArgs};

/// Arguments of `liftfeat compile`.
#[derive(Args, Debug)]
pub struct CompileArgs {
    /// Image size WIDTHxHEIGHT the compiled model runs at (each side padded
    /// up to a multiple of 32, as for any image); at most the default
    /// `--max-pixels` of the other commands.
    #[arg(long, value_parser = parse_size)]
    size: (usize, usize),
    /// Where to write the compiled model.
    #[arg(long, value_name = "PATH")]
    out: PathBuf,
    #[command(flatten)]
    pub(super) net: ModelArgs,
}

/// Compiles `--model` (or the embedded model) and writes it to `--out`.
pub fn run(args: &CompileArgs) -> Result<(), CliError> {
    let (width, height) = args.size;
    check_size_flag("--size", (width, height), DEFAULT_MAX_PIXELS, None)?;
    paths::check_output("--out", &args.out)?;
    if args.net.model_is_embedded() && args.net.precision() == ModelPrecision::Int8 {
        return Err(CliError::Usage(
            "--precision int8: the int8 model cannot be compiled (tract stores no int8 QDQ \
             graph); run it from its ONNX, `--precision int8` on the other commands"
                .into(),
        ));
    }
    let config = args
        .net
        .with_native_choices(ModelConfig::for_image(width, height));
    let compiled = Model::compile(&args.net.model_bytes()?, config)?;
    output::write(&args.out, &compiled)?;
    println!(
        "wrote {} ({} bytes): input {}x{}; load it with --model",
        args.out.display(),
        compiled.len(),
        config.input.width,
        config.input.height
    );
    Ok(())
}
