//! CPU feature probes for the x86-64 kernels: CPUID with `std` (run once
//! and cached by `std`), the build's own target features without it.

/// AVX, with the OS saving its registers.
pub(crate) fn avx() -> bool {
    #[cfg(feature = "std")]
    {
        std::is_x86_feature_detected!("avx")
    }
    #[cfg(not(feature = "std"))]
    {
        cfg!(target_feature = "avx")
    }
}

/// AVX2 (and AVX).
pub(crate) fn avx2() -> bool {
    #[cfg(feature = "std")]
    {
        std::is_x86_feature_detected!("avx") && std::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(feature = "std"))]
    {
        cfg!(all(target_feature = "avx", target_feature = "avx2"))
    }
}

/// AVX2 and AVX-512 F, BW and VNNI.
pub(crate) fn avx512_vnni() -> bool {
    #[cfg(feature = "std")]
    {
        avx2()
            && std::is_x86_feature_detected!("avx512f")
            && std::is_x86_feature_detected!("avx512bw")
            && std::is_x86_feature_detected!("avx512vnni")
    }
    #[cfg(not(feature = "std"))]
    {
        avx2()
            && cfg!(all(
                target_feature = "avx512f",
                target_feature = "avx512bw",
                target_feature = "avx512vnni"
            ))
    }
}
