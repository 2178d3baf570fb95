//! Band buffers of the pass sinks (`dds::EarlyWriter`, `level_one::LevelOneStore`), reused: fresh
//! ones would be faulted in page by page for every band.

use std::sync::Mutex;

use lean_core::storage::PackScratch;

/// One band of both textures and the scratch of the thread packing it.
#[derive(Default)]
pub(crate) struct Band {
    pub lean1: Vec<u8>,
    pub lean2: Vec<u8>,
    pub scratch: PackScratch,
}

/// Bands given back after use, for the next band of any thread.
#[derive(Default)]
pub(crate) struct BandPool(Mutex<Vec<Band>>);

impl BandPool {
    /// A band of `bytes` per texture, from the pool where it has one.
    pub fn take(&self, bytes: usize) -> Band {
        let mut band = self
            .0
            .lock()
            .ok()
            .and_then(|mut p| p.pop())
            .unwrap_or_default();
        band.lean1.resize(bytes, 0);
        band.lean2.resize(bytes, 0);
        band
    }

    /// Return a band for reuse.
    pub fn give(&self, band: Band) {
        if let Ok(mut pool) = self.0.lock() {
            pool.push(band);
        }
    }
}
