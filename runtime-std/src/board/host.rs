//! tract settings for the x86-64 CPU this process runs on, where tract's own
//! kernel choice was measured slower than another of its kernels.
//!
//! One rule so far: on AMD Zen 4 (vendor `AuthenticAMD`, family 25, with
//! AVX-512), which executes each 512-bit instruction on 256-bit units,
//! tract's AVX2/FMA matrix kernels ran the network 7-12 % faster than its
//! AVX-512 ones (`TRACT_CPU_ISA=-avx512f`; BENCHMARKS.md, "AMD EPYC Zen 4"). Our
//! own int8 matching still uses AVX-512 VNNI: the setting only edits the
//! feature set tract sees.

use tract_onnx::prelude::tract_data::knobs;

use super::BoardError;

/// The tract knob that edits the CPU features tract detects.
const CPU_ISA_KNOB: &str = "TRACT_CPU_ISA";
/// Its value that keeps tract off its AVX-512 kernels.
const WITHOUT_AVX512: &str = "-avx512f";
/// CPUID vendor string of AMD processors.
const AMD: &str = "AuthenticAMD";
/// CPUID (extended) family of AMD Zen 3 and Zen 4; only Zen 4 has AVX-512.
const ZEN4_FAMILY: u32 = 25;

/// What the rules look at: the CPUID vendor, the (extended) family, and
/// whether AVX-512 F is present.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct HostCpu {
    /// CPUID vendor string, e.g. `AuthenticAMD` or `GenuineIntel`.
    pub vendor: String,
    /// Family as CPUID leaf 1 reports it, the extended family added.
    pub family: u32,
    /// AVX-512 Foundation instructions are available.
    pub avx512f: bool,
}

impl HostCpu {
    /// The CPU this process runs on; `None` off x86-64.
    pub fn detect() -> Option<Self> {
        detect()
    }

    /// The tract settings (knob, value) the rules give this CPU.
    pub fn tract_settings(&self) -> Vec<(&'static str, &'static str)> {
        let zen4 = self.vendor == AMD && self.family == ZEN4_FAMILY && self.avx512f;
        if zen4 {
            vec![(CPU_ISA_KNOB, WITHOUT_AVX512)]
        } else {
            Vec::new()
        }
    }
}

#[cfg(target_arch = "x86_64")]
fn detect() -> Option<HostCpu> {
    use core::arch::x86_64::__cpuid;
    /// CPUID leaf of the vendor string, and of the family.
    const VENDOR_LEAF: u32 = 0;
    const FAMILY_LEAF: u32 = 1;
    /// Base family in EAX bits 8-11; the extended family, bits 20-27,
    /// counts only when the base family is 15.
    const BASE_SHIFT: u32 = 8;
    const BASE_MASK: u32 = 0xf;
    const EXT_SHIFT: u32 = 20;
    const EXT_MASK: u32 = 0xff;
    const EXTENDED_BASE: u32 = 0xf;

    let v = __cpuid(VENDOR_LEAF);
    let bytes: Vec<u8> = [v.ebx, v.edx, v.ecx]
        .iter()
        .flat_map(|r| r.to_le_bytes())
        .collect();
    let eax = __cpuid(FAMILY_LEAF).eax;
    let base = (eax >> BASE_SHIFT) & BASE_MASK;
    let family = if base == EXTENDED_BASE {
        base + ((eax >> EXT_SHIFT) & EXT_MASK)
    } else {
        base
    };
    Some(HostCpu {
        vendor: String::from_utf8_lossy(&bytes).into_owned(),
        family,
        avx512f: std::is_x86_feature_detected!("avx512f"),
    })
}

#[cfg(not(target_arch = "x86_64"))]
fn detect() -> Option<HostCpu> {
    None
}

/// Installs the rules' tract settings for this CPU, below the environment:
/// a knob whose `TRACT_*` variable is set is left to it (so
/// `TRACT_CPU_ISA=+avx512f` restores tract's own choice on Zen 4). Call
/// once, before the first model is loaded; returns what was installed.
///
/// # Errors
/// [`BoardError::TractSetting`] if tract refuses a setting (also when an
/// earlier call, or a board profile, set that knob to another value).
pub fn install_host_tract_settings() -> Result<Vec<(&'static str, &'static str)>, BoardError> {
    let settings = HostCpu::detect()
        .map(|cpu| cpu.tract_settings())
        .unwrap_or_default();
    let mut installed = Vec::new();
    for (name, value) in settings {
        if std::env::var_os(name).is_some() {
            continue;
        }
        knobs::set_config_global(name, value).map_err(|e| BoardError::TractSetting {
            name: name.to_string(),
            value: value.to_string(),
            reason: format!("{e:#}"),
        })?;
        installed.push((name, value));
    }
    Ok(installed)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cpu(vendor: &str, family: u32, avx512f: bool) -> HostCpu {
        HostCpu {
            vendor: vendor.to_string(),
            family,
            avx512f,
        }
    }

    #[test]
    fn only_zen4_keeps_tract_off_avx512() {
        let zen4 = cpu(AMD, ZEN4_FAMILY, true);
        assert_eq!(zen4.tract_settings(), vec![(CPU_ISA_KNOB, WITHOUT_AVX512)]);
        // Zen 3 (no AVX-512), Zen 5 (family 26), Intel with AVX-512.
        assert!(cpu(AMD, ZEN4_FAMILY, false).tract_settings().is_empty());
        assert!(cpu(AMD, ZEN4_FAMILY + 1, true).tract_settings().is_empty());
        assert!(cpu("GenuineIntel", 6, true).tract_settings().is_empty());
    }

    #[test]
    fn the_setting_is_a_valid_tract_knob() {
        let info = knobs::all()
            .into_iter()
            .find(|k| k.name == CPU_ISA_KNOB)
            .expect("tract declares TRACT_CPU_ISA");
        assert!((info.parses)(WITHOUT_AVX512));
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn detection_reads_a_vendor_and_family() {
        let cpu = HostCpu::detect().expect("x86-64 detects its CPU");
        assert_eq!(cpu.vendor.len(), 12, "{cpu:?}");
        assert!(cpu.family >= 6, "{cpu:?}");
    }
}
