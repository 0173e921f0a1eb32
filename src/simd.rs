//! Run-time choice of the AVX2 builds of the per-particle loops.
//!
//! The binary targets baseline x86-64 (what Debian's toolchain and any
//! cluster node run). The hot per-particle loops (forces, integrate, walls,
//! locate) are also compiled with AVX2 enabled and chosen at run time when
//! the CPU has it: the three-operand VEX encoding and the wider registers
//! cut the instructions of the step by about a fifth (callgrind, step_best
//! scene). Both builds perform the same IEEE operations in the same order
//! (Rust never contracts a * b + c into an FMA), so they give the same bits,
//! which `tests/simd_paths.rs` checks; `CYLFLOW_NO_AVX2=1` or
//! [`set_avx2`] selects the baseline build, for that test and for
//! debugging.

use std::sync::atomic::{AtomicU8, Ordering};

/// 0: not decided yet, 1: baseline, 2: AVX2.
static CHOICE: AtomicU8 = AtomicU8::new(0);

/// Whether the AVX2 builds run.
#[inline]
pub fn avx2() -> bool {
    match CHOICE.load(Ordering::Relaxed) {
        0 => {
            let on = detected() && std::env::var_os("CYLFLOW_NO_AVX2").is_none_or(|v| v != "1");
            CHOICE.store(if on { 2 } else { 1 }, Ordering::Relaxed);
            on
        }
        c => c == 2,
    }
}

/// Selects the AVX2 builds (when the CPU has AVX2) or the baseline ones.
pub fn set_avx2(enabled: bool) {
    CHOICE.store(if enabled && detected() { 2 } else { 1 }, Ordering::Relaxed);
}

fn detected() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}
