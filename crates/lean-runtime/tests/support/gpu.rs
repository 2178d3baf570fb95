//! The adapter the GPU tests run on, shared by lean-runtime's tests and the workspace's
//! (`#[path]`-included): without a suitable one a test prints a loud SKIPPED line and
//! returns, and fails instead when LEANSSS_REQUIRE_GPU=1 (CI sets it).

use lean_runtime::gpu::Gpu;

/// Skip the calling test (`None`) with `why`, or fail it under LEANSSS_REQUIRE_GPU=1.
pub fn skip(why: &str) {
    if std::env::var("LEANSSS_REQUIRE_GPU").is_ok_and(|v| v == "1") {
        panic!("LEANSSS_REQUIRE_GPU=1 but {why}");
    }
    eprintln!("\n*** SKIPPED: GPU test needs an adapter: {why} ***\n");
}

/// An adapter that filters 32-bit float textures: the tests' materials and the reference's
/// sums are rgba32f, sampled with filtering, which a GL fallback (where no Vulkan driver is
/// installed) cannot do.
pub fn gpu() -> Option<Gpu> {
    match Gpu::new() {
        Ok(g) if g.float32_filterable => Some(g),
        Ok(g) => {
            skip(&format!(
                "{} cannot filter 32-bit float textures (install lavapipe: mesa-vulkan-drivers)",
                g.describe()
            ));
            None
        }
        Err(e) => {
            skip(&e.to_string());
            None
        }
    }
}
