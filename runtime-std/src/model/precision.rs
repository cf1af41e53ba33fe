//! Which weights the network runs: the fp32 model or its int8 (QDQ)
//! quantisation. Both are standard ONNX graphs; the embedded build carries
//! both ([`crate::embedded`]).

use std::fmt;
use std::str::FromStr;

/// The network weights to run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum ModelPrecision {
    /// The fp32 model (`models/liftfeat.onnx`), the default.
    #[default]
    Fp32,
    /// The int8 QDQ model (`models/liftfeat-int8.onnx`): int8 weights per
    /// output channel and uint8 activations per tensor on every convolution
    /// but the first, the feature lifting in float. Any input size.
    Int8,
}

impl ModelPrecision {
    /// Every precision, in the order of the docs.
    pub const ALL: [ModelPrecision; 2] = [ModelPrecision::Fp32, ModelPrecision::Int8];

    /// The name used by flags, board files and the Python API: `fp32`, `int8`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Fp32 => "fp32",
            Self::Int8 => "int8",
        }
    }
}

impl fmt::Display for ModelPrecision {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A name that is not a [`ModelPrecision`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UnknownPrecision(pub String);

impl fmt::Display for UnknownPrecision {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "precision {:?}: expected \"fp32\" or \"int8\"", self.0)
    }
}

impl std::error::Error for UnknownPrecision {}

impl FromStr for ModelPrecision {
    type Err = UnknownPrecision;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| UnknownPrecision(s.to_owned()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_others_are_refused() {
        for p in ModelPrecision::ALL {
            assert_eq!(p.name().parse::<ModelPrecision>(), Ok(p));
        }
        let err = "int4".parse::<ModelPrecision>().unwrap_err().to_string();
        assert!(
            err.contains("\"int4\"") && err.contains("\"fp32\" or \"int8\""),
            "{err}"
        );
        assert_eq!(ModelPrecision::default(), ModelPrecision::Fp32);
    }
}
