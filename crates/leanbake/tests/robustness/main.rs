//! The baker used as a hostile user and a busy build farm would use it: outputs over inputs,
//! torn and mixed pairs, killed and concurrent bakes, leaked temporaries, damaged PNGs,
//! non-regular inputs, usage errors. Each test drives the built binary.

#[path = "../common/mod.rs"]
mod common;

mod helpers;

mod concurrency;
mod inputs;
mod memory;
mod outputs;

/// The memory test runs alone (write lock) while the other tests share (read lock), so that
/// no other test's bakes compete with the bake it measures.
static MEASURING: std::sync::RwLock<()> = std::sync::RwLock::new(());
