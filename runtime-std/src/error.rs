//! The one error type of this crate. Every case says what was expected.

use std::path::PathBuf;

/// Everything that can go wrong when loading a model, reading an image,
/// extracting features or matching them.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// An image file could not be opened or read.
    #[error("cannot read image {path}: {source}")]
    ImageRead {
        /// The file.
        path: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// The bytes are not a decodable PNG, JPEG or PNM image.
    #[error("cannot decode image{}: {reason}", origin_suffix(.path))]
    ImageDecode {
        /// The file, when the image came from one.
        path: Option<PathBuf>,
        /// The decoder's reason.
        reason: String,
    },
    /// The image has no pixels.
    #[error("image is empty ({width}x{height}): both sides must be at least 1 pixel")]
    EmptyImage {
        /// Width in pixels.
        width: usize,
        /// Height in pixels.
        height: usize,
    },
    /// The image has more pixels than the configured limit.
    #[error(
        "image {width}x{height} has more than the limit of {limit} pixels \
         (raise ExtractConfig::max_pixels to accept it)"
    )]
    ImageTooLarge {
        /// Width in pixels.
        width: usize,
        /// Height in pixels.
        height: usize,
        /// The limit in pixels.
        limit: usize,
    },
    /// A raw pixel buffer is shorter than its width, height and stride imply,
    /// or the stride is shorter than a row.
    #[error("image buffer: {what}: expected at least {expected} bytes, found {actual}")]
    ImageBuffer {
        /// What was checked (`"row stride"` or `"pixel data"`).
        what: &'static str,
        /// The minimum length in bytes.
        expected: usize,
        /// The length given.
        actual: usize,
    },
    /// The pixel format is not 8-bit gray, RGB or RGBA.
    #[error("unsupported pixel format {0}: convert the image to 8-bit gray, RGB or RGBA")]
    UnsupportedPixelFormat(String),
    /// The image does not fit the model's pinned input and resizing is off.
    #[error(
        "image {width}x{height} does not fit the model input {input_width}x{input_height}: \
         load the model for this size (Model input = the image size padded to a multiple of 32) \
         or use ResizeMode::Fit"
    )]
    ImageDoesNotFit {
        /// Image width in pixels.
        width: usize,
        /// Image height in pixels.
        height: usize,
        /// Model input width in pixels.
        input_width: usize,
        /// Model input height in pixels.
        input_height: usize,
    },
    /// A model file could not be opened or read.
    #[error("cannot read model file {path}: {source}")]
    ModelRead {
        /// The file.
        path: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// A model's SHA-256 digest differs from the one recorded for it.
    #[error(
        "model {model} failed its checksum: SHA-256 {found}, expected {expected} \
         (recorded in {listed_in}); the file is corrupt or not the one listed"
    )]
    ModelChecksum {
        /// The model file, or `"embedded model"`.
        model: String,
        /// The recorded digest (hex).
        expected: String,
        /// The digest of the bytes loaded (hex).
        found: String,
        /// Where the recorded digest comes from.
        listed_in: String,
    },
    /// A checksum file next to a model cannot be read or parsed.
    #[error("checksum file {path}: {reason}")]
    ModelChecksumFile {
        /// The sidecar or `SHA256SUMS` file.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
    /// The bytes are not a valid ONNX model, or tract cannot type or optimise it.
    #[error("invalid model: {0}")]
    ModelInvalid(String),
    /// The model's inputs or outputs are not those of the LiftFeat network.
    #[error("model {what}: expected {expected}, found {found}")]
    ModelShape {
        /// Which input or output, e.g. `"output `logits`"`.
        what: String,
        /// What a LiftFeat model has there.
        expected: String,
        /// What this model has.
        found: String,
    },
    /// The requested model input size is not usable.
    #[error(
        "model input size {width}x{height}: both sides must be positive multiples of {multiple}"
    )]
    InputSize {
        /// Requested width.
        width: usize,
        /// Requested height.
        height: usize,
        /// The required multiple.
        multiple: usize,
    },
    /// The network produced NaN or infinity.
    #[error("model output `{output}` contains a non-finite value ({value}) at index {index}")]
    NonFiniteOutput {
        /// The output name.
        output: &'static str,
        /// Flat index of the first non-finite value.
        index: usize,
        /// That value.
        value: f32,
    },
    /// The network input buffer does not have the model's input size.
    #[error("network input: expected {expected} values (the model input size), found {actual}")]
    InputLength {
        /// Height x width of the model input.
        expected: usize,
        /// Length given.
        actual: usize,
    },
    /// tract failed while running the network.
    #[error("inference failed: {0}")]
    Inference(String),
    /// A configuration value is out of range.
    #[error("invalid {field}: must be {requirement}")]
    Config {
        /// Which field.
        field: &'static str,
        /// What it must satisfy.
        requirement: &'static str,
    },
    /// The post-processing in `liftfeat-core` rejected its input.
    #[error("post-processing: {0}")]
    Core(#[from] liftfeat_core::Error),
    /// A geometry estimator rejected its input or found no model: too few
    /// or non-finite points, a degenerate configuration, no consensus.
    #[error("geometry: {0}")]
    Geometry(String),
    /// An evaluation file (dataset layout, pairs list, pose file) is missing
    /// or malformed.
    #[error("{}: {reason}", .path.display())]
    EvalData {
        /// The file or folder.
        path: PathBuf,
        /// What is wrong and what was expected.
        reason: String,
    },
    /// The inputs of an evaluation metric do not fit together (lengths,
    /// too few poses, non-finite values).
    #[error("evaluation: {0}")]
    Eval(String),
    /// A COLMAP database (module `colmap`) could not be opened, read or
    /// written, or holds what this run would not replace.
    #[error("COLMAP database {}: {reason}", .path.display())]
    Database {
        /// The database file.
        path: PathBuf,
        /// What went wrong.
        reason: String,
    },
    /// A line of an image-pair list (module `colmap`) is malformed or names
    /// an unknown image.
    #[error("{}, line {line}: {reason}", .path.display())]
    PairList {
        /// The pair list.
        path: PathBuf,
        /// The line, counted from 1.
        line: usize,
        /// What is wrong and what was expected.
        reason: String,
    },
    /// A thread pool for the network could not be created.
    #[error("cannot create a {threads}-thread pool: {reason}")]
    ThreadPool {
        /// Requested thread count.
        threads: usize,
        /// The reason.
        reason: String,
    },
}

fn origin_suffix(path: &Option<PathBuf>) -> String {
    path.as_ref()
        .map(|p| format!(" {}", p.display()))
        .unwrap_or_default()
}

impl From<liftfeat_core::error::ConfigError> for Error {
    fn from(e: liftfeat_core::error::ConfigError) -> Self {
        Error::Config {
            field: e.field,
            requirement: e.requirement,
        }
    }
}

/// Shorthand for results of this crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;
