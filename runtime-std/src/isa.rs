//! The instruction-set cap of every native kernel (matching and the
//! network's native parts), set from the `LIFTFEAT_ISA` environment variable,
//! so that the AVX2 or scalar paths can be measured and tested on a host
//! that has more.

use std::sync::OnceLock;

pub use liftfeat_core::matching::{active_isa_f32, active_isa_i8, max_isa, set_max_isa, Isa};

use crate::error::{Error, Result};

/// The environment variable read once per process: `avx512`, `avx2`,
/// `neon` or `scalar`. Unset: every kernel the CPU has. `scalar` leaves the
/// network's native parts to tract.
pub const ISA_ENV: &str = "LIFTFEAT_ISA";

/// The variable's value as parsed once: `Ok(None)` when unset.
static FROM_ENV: OnceLock<std::result::Result<Option<Isa>, ()>> = OnceLock::new();

/// Applies [`ISA_ENV`] on the first call (later calls only repeat its
/// outcome). Called by [`Model`](crate::Model) and
/// [`Matcher`](crate::Matcher) construction; a program that sets the cap
/// itself calls [`set_max_isa`] after it.
///
/// # Errors
/// [`Error::Config`] when the variable holds anything but the four names.
pub fn apply_isa_env() -> Result<Option<Isa>> {
    let parsed = FROM_ENV.get_or_init(|| match std::env::var(ISA_ENV) {
        Err(std::env::VarError::NotPresent) => Ok(None),
        Err(std::env::VarError::NotUnicode(_)) => Err(()),
        Ok(value) => Isa::parse(value.trim())
            .map(|isa| {
                set_max_isa(isa);
                Some(isa)
            })
            .map_err(|_| ()),
    });
    parsed.map_err(|()| Error::Config {
        field: ISA_ENV,
        requirement: "one of avx512, avx2, neon, scalar (lowercase), or unset",
    })
}

/// The best instruction set of this CPU that the kernels know, before any cap.
pub fn host_isa() -> Isa {
    [Isa::Avx512, Isa::Avx2, Isa::Neon]
        .into_iter()
        .find(|&isa| liftfeat_core::matching::host_supports(isa))
        .unwrap_or(Isa::Scalar)
}

/// The kernel family the network's native parts run on under the current
/// cap (`"avx512"`, `"avx2"`, `"neon"`; a map width the widest family does
/// not tile uses a narrower one), or `None` when tract runs them (no family
/// of this CPU is allowed).
pub fn native_network_isa() -> Option<&'static str> {
    crate::native::conv3x3::Isa::detect().map(|isa| isa.name())
}
