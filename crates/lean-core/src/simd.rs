//! Run-time choice between the portable and the AVX2 builds of the hot loops.
//!
//! Each hot loop is one `#[inline(always)]` body compiled twice: as is, and inside a
//! `#[target_feature(enable = ...)]` wrapper, so that the compiler vectorises it for 256-bit
//! registers (with F16C half conversions for the RGBA16F encoder). The two builds perform the
//! same operations in the same order (Rust never contracts into FMA), so they give the same
//! bits; unit tests beside each loop compare them. The wrappers take their arguments as plain
//! references: a closure handed to a generic dispatcher was tried and lost the vector code
//! (the body was no longer compiled with the features).

/// Whether this CPU runs the `avx2` builds.
#[cfg(target_arch = "x86_64")]
pub(crate) fn has_avx2() -> bool {
    std::is_x86_feature_detected!("avx2")
}

/// Whether this CPU runs the `avx2,f16c` builds.
#[cfg(target_arch = "x86_64")]
pub(crate) fn has_avx2_f16c() -> bool {
    has_avx2() && std::is_x86_feature_detected!("f16c")
}

/// For the tests that compare a SIMD build with the portable one: `has` (whether this CPU
/// has `features`). Where it has not, the test says it is skipped, or fails under CI (`CI`
/// set), so that the SIMD builds are never untested there unnoticed.
#[cfg(all(test, target_arch = "x86_64"))]
pub(crate) fn for_test(features: &str, has: bool) -> bool {
    if !has {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI runs on a CPU without {features}: the {features} build goes untested"
        );
        eprintln!("SKIPPED: this CPU lacks {features}; only the portable build runs");
    }
    has
}

/// `dispatch!(avx2 => fast, portable)` (or `avx2_f16c => ...`): evaluate `fast`, a call of a
/// wrapper whose `#[target_feature]` list is exactly the named set, where the CPU has that set,
/// else `portable`. Used as a function's whole body.
macro_rules! dispatch {
    (avx2 => $fast:expr, $portable:expr $(,)?) => {
        $crate::simd::dispatch!(@ has_avx2, $fast, $portable)
    };
    (avx2_f16c => $fast:expr, $portable:expr $(,)?) => {
        $crate::simd::dispatch!(@ has_avx2_f16c, $fast, $portable)
    };
    (@ $has:ident, $fast:expr, $portable:expr) => {{
        #[cfg(target_arch = "x86_64")]
        if $crate::simd::$has() {
            // SAFETY: `$fast` calls a function that needs only the target features `$has`
            // detects (its `#[target_feature]` list names that set, by this macro's
            // contract), and `$has` has just found them on this CPU.
            return unsafe { $fast };
        }
        $portable
    }};
}
pub(crate) use dispatch;
