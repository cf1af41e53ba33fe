//! Positional arguments of the development examples.

/// The examples' result type.
pub type Res<T> = std::result::Result<T, Box<dyn std::error::Error>>;

/// Argument `i` parsed as `T`, or `default` when absent.
pub fn arg<T: std::str::FromStr>(args: &[String], i: usize, default: T) -> Res<T> {
    match args.get(i) {
        Some(s) => s.parse().map_err(|_| format!("bad argument {s}").into()),
        None => Ok(default),
    }
}

/// The leading arguments both examples share: `MODEL.onnx [HEIGHT WIDTH ...]`.
pub struct ModelArgs {
    /// Every command-line argument, for the example's own trailing ones.
    pub all: Vec<String>,
    /// The model file.
    pub path: String,
    /// Input rows.
    pub height: usize,
    /// Input columns.
    pub width: usize,
}

/// Reads the model path (required; `usage` otherwise) and the input size
/// (`default_size` = rows, columns when absent) from the command line.
pub fn model_args(usage: &str, default_size: (usize, usize)) -> Res<ModelArgs> {
    let all: Vec<String> = std::env::args().collect();
    let path = all.get(1).ok_or(format!("usage: {usage}"))?.clone();
    let height = arg(&all, 2, default_size.0)?;
    let width = arg(&all, 3, default_size.1)?;
    Ok(ModelArgs {
        all,
        path,
        height,
        width,
    })
}
