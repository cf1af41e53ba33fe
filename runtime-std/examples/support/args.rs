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
