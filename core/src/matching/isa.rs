//! The instruction-set cap: a process-wide upper bound on the instruction
//! sets the matching kernels may choose at run time.
//!
//! Every matching call picks the fastest kernel the CPU supports, up to the
//! cap; all kernels give bit-identical results, so the cap only changes the
//! speed. Capping at [`Isa::Avx2`] measures the AVX2 kernels on an AVX-512
//! machine, and [`Isa::Scalar`] measures the build's baseline kernels. The
//! cap is one atomic byte: no allocation, no lock, usable without `std`.
//!
//! ```
//! use liftfeat_core::matching::{max_isa, set_max_isa, Isa};
//! let isa: Isa = "avx2".parse().unwrap();
//! set_max_isa(isa);
//! assert_eq!(max_isa(), Isa::Avx2);
//! set_max_isa(Isa::Avx512); // the highest level: no cap
//! ```

use core::fmt;
use core::str::FromStr;
use core::sync::atomic::{AtomicU8, Ordering};

/// An instruction-set level the matching kernels can be capped at.
///
/// Levels are ordered within an architecture (x86-64: `Scalar < Avx2 <
/// Avx512`; aarch64: `Scalar < Neon`). A cap naming another architecture's
/// instruction set counts at its level: [`Isa::Avx2`] and [`Isa::Neon`] are
/// both the first vector level, [`Isa::Avx512`] the second, so the default
/// cap, [`Isa::Avx512`], caps nothing on any host.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Isa {
    /// No instruction set chosen at run time: the portable kernels, and on
    /// x86-64 the `pmaddwd` int8 tile, each compiled for what the build
    /// itself targets (SSE2 for a default x86-64 build; `-C target-feature`
    /// or `-C target-cpu` raise it for every level, this one included).
    Scalar,
    /// aarch64 Advanced SIMD, the baseline of every aarch64 build; with
    /// `-C target-feature=+dotprod` the wide-dimension int8 sweep also uses
    /// `sdot`.
    Neon,
    /// x86-64 AVX2 (with AVX): the int8 `vpmaddubsw` and `vpmaddwd` tiles
    /// and the f32 AVX tile, with vector column bests.
    Avx2,
    /// x86-64 AVX-512 F, BW and VNNI (with AVX2): the int8 `vpdpbusd` tile.
    /// f32 has no AVX-512 kernel and stays at [`Isa::Avx2`].
    Avx512,
}

/// Why a name is not an [`Isa`]: it is not one of [`Isa::NAMES`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ParseIsaError;

impl fmt::Display for ParseIsaError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("unknown instruction set: expected one of ")?;
        for (k, name) in Isa::NAMES.iter().enumerate() {
            if k > 0 {
                f.write_str(", ")?;
            }
            f.write_str(name)?;
        }
        f.write_str(" (lowercase)")
    }
}

impl core::error::Error for ParseIsaError {}

impl Isa {
    /// Every level, highest first.
    pub const ALL: [Isa; 4] = [Isa::Avx512, Isa::Avx2, Isa::Neon, Isa::Scalar];
    /// The names [`Isa::parse`] accepts, in the order of [`Isa::ALL`].
    pub const NAMES: [&'static str; 4] = ["avx512", "avx2", "neon", "scalar"];

    /// The lowercase name, as [`Isa::parse`] accepts it.
    pub const fn name(self) -> &'static str {
        match self {
            Isa::Avx512 => "avx512",
            Isa::Avx2 => "avx2",
            Isa::Neon => "neon",
            Isa::Scalar => "scalar",
        }
    }

    /// The level named `name`: exactly one of [`Isa::NAMES`] (lowercase).
    ///
    /// # Errors
    /// [`ParseIsaError`] for any other string; its message lists the names.
    pub fn parse(name: &str) -> Result<Isa, ParseIsaError> {
        Isa::ALL
            .into_iter()
            .find(|isa| isa.name() == name)
            .ok_or(ParseIsaError)
    }

    /// The level's rank across architectures: 0 scalar, 1 the first vector
    /// level (AVX2, NEON), 2 AVX-512.
    pub(crate) const fn level(self) -> u8 {
        match self {
            Isa::Scalar => 0,
            Isa::Neon | Isa::Avx2 => 1,
            Isa::Avx512 => 2,
        }
    }

    /// Whether a cap of `self` allows kernels of `isa`.
    pub const fn allows(self, isa: Isa) -> bool {
        isa.level() <= self.level()
    }

    /// The level stored in the cap byte.
    const fn code(self) -> u8 {
        match self {
            Isa::Scalar => 0,
            Isa::Neon => 1,
            Isa::Avx2 => 2,
            Isa::Avx512 => 3,
        }
    }

    /// The level of a cap byte ([`Isa::Avx512`] for any unknown byte).
    const fn from_code(code: u8) -> Isa {
        match code {
            0 => Isa::Scalar,
            1 => Isa::Neon,
            2 => Isa::Avx2,
            _ => Isa::Avx512,
        }
    }
}

impl FromStr for Isa {
    type Err = ParseIsaError;

    fn from_str(s: &str) -> Result<Isa, ParseIsaError> {
        Isa::parse(s)
    }
}

impl fmt::Display for Isa {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The cap, as [`Isa::code`]; starts at the highest level (no cap).
static MAX_ISA: AtomicU8 = AtomicU8::new(Isa::Avx512.code());

/// Caps the instruction sets every later matching call (on any thread) may
/// use at `isa`; [`Isa::Avx512`] lifts the cap. A cap above what the CPU
/// supports changes nothing. Calls already running keep their kernel.
pub fn set_max_isa(isa: Isa) {
    MAX_ISA.store(isa.code(), Ordering::Relaxed);
}

/// The current cap set by [`set_max_isa`] ([`Isa::Avx512`] if never set).
pub fn max_isa() -> Isa {
    Isa::from_code(MAX_ISA.load(Ordering::Relaxed))
}
