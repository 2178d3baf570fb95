//! GPU passes against CPU references, on whatever adapter is present (lavapipe in CI), one
//! module a pass over the shared helpers of `common` and `../support`. Without an adapter
//! these tests print a loud SKIPPED line, and fail when LEANSSS_REQUIRE_GPU=1 (CI sets it).

// Pixel loops index several parallel buffers (positions, G-buffer, references).
#![allow(clippy::needless_range_loop)]

#[path = "../support/scenes.rs"]
mod scenes;
#[path = "../support/gpu.rs"]
mod support;

mod common;

mod bilateral;
mod brdf;
mod cascade;
mod compute_blur;
mod control;
mod diff;
mod evaluate;
mod filters;
mod generate;
mod material;
mod projection;
mod reference;
mod renderer;
