//! One bake, start to end: the options and outputs checked, the input read, the memory
//! estimate held against the budget, the outputs locked, and the bake handed to its layout
//! (`crate::layout`). Its parts live beside it: [`crate::options`], [`crate::outputs`],
//! [`crate::prepare`], `crate::commit`, [`crate::report`] and [`crate::estimate`], whose
//! public items are re-exported here under the paths they have always had.

use std::path::{Path, PathBuf};
use std::time::Instant;

use lean_core::Error;
use lean_core::input;
use lean_core::validate::Remedy;

use crate::atomic;
use crate::layout::{self, Started};
use crate::lock::OutputLock;
use crate::report::ms;

pub use crate::estimate::{DEFAULT_MEMORY_BUDGET, estimated_peak};
pub use crate::options::{BakeOptions, RoughnessBase, generator};
pub use crate::outputs::Outputs;
pub use crate::prepare::{Prepared, input_hash, prepare, prepare_bytes};
pub use crate::report::{BakeFailure, BakeReport, Timings};

/// Bake one input to its layout's textures plus sidecar. Nothing is written unless
/// everything succeeds; bakes of the same outputs take turns ([`crate::lock`]); every file
/// carries the bake id.
pub fn bake_file(
    input: &Path,
    out: &Outputs,
    opts: &BakeOptions,
) -> std::result::Result<BakeReport, BakeFailure> {
    let start = Instant::now();
    opts.check()?;
    let mut inputs = vec![input];
    inputs.extend(opts.roughness.as_ref().and_then(|b| b.file()));
    out.check_distinct(&inputs)?;
    let containers = out.containers_for(opts)?;
    for (_, dest) in out.files() {
        atomic::check_destination(&dest)?;
    }
    let mut timings = Timings::default();
    let t = Instant::now();
    // Read before anything is created: an unreadable input leaves no trace.
    let bytes = input::read_input(input)?;
    timings.read_decode_ms += ms(t);
    // A header that cannot be read is left to the decoder, whose error says more.
    let dims = input::dimensions(&bytes, input).ok();
    let need = dims.map(|d| estimated_peak(d, opts, &containers));
    if let (Some(dims), Some(need)) = (dims, need.filter(|&n| n > opts.memory_budget)) {
        let error = Error::input(
            "too-large",
            format!(
                "a {}x{} map needs an estimated {} MiB, over the memory budget of {} MiB",
                dims.width,
                dims.height,
                need >> 20,
                opts.memory_budget >> 20
            ),
        );
        return Err(BakeFailure {
            remedy: Some(Remedy::MemoryBudget),
            ..error.with_path(input).into()
        });
    }

    let textures: Vec<&Path> = out.textures().iter().map(PathBuf::as_path).collect();
    let _lock = OutputLock::acquire(&textures, |p| {
        if let Some(on_wait) = opts.on_wait {
            on_wait(p)
        }
    })?;
    // Temporaries of bakes killed before their commit go now that no live bake can own them.
    for dir in textures.iter().map(|p| parent_dir(p)) {
        atomic::remove_stale(&dir);
    }
    let job = Started {
        input,
        out,
        opts,
        containers,
        dims,
        bytes,
        timings,
        start,
    };
    layout::of(opts.layout).bake(job)
}

/// The folder a path is in (`.` for a bare name).
fn parent_dir(p: &Path) -> PathBuf {
    match p.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    }
}
