//! Levels 0 and 1 of a pair written while the pass over level 0 decodes and filters them: the
//! writer is the pass's [`PassSink`]. Each band is packed on the thread that made it and
//! written at its place in both files, in whatever order the bands finish; the headers and the
//! coarser levels follow once the chain is filtered. Level 0 is three quarters of the pair, so
//! most of the packing and the copying into the page cache overlaps the image decoder; level
//! 1 taken from the pass is never stored (where the pass keeps it, it is written with the
//! coarser levels instead). A DDS file holds level 0 first, after its fixed header; an
//! uncompressed KTX2 file holds it last, at an offset its header and the levels' sizes fix
//! before any texel is made ([`crate::ktx2::early_offsets`]).

use std::fs::File;
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::Path;
use std::sync::Mutex;

use lean_core::mip::level_size;
use lean_core::pass::{LevelOneRows, LevelZeroRows, PassSink};
use lean_core::storage::{EarlyPacker, PackScratch, PackStats, Packer};
use lean_core::{Error, Result};

use crate::band::{Band, BandPool};
use crate::container::Stamp;
use crate::dds::{HEADER_LEN, chain_header, stream_levels};
use crate::io::{WRITE_BUFFER, write_all_at, write_band_at};
use crate::ktx2;

/// Packs and writes levels 0 and 1 of both textures as the pass makes them (see the module
/// docs).
pub struct EarlyWriter<'a> {
    packer: EarlyPacker,
    place: Placement,
    /// Each texture's path (for errors) and its staged temporary, written at offsets.
    files: [(&'a Path, File); 2],
    pool: BandPool,
    state: Mutex<State>,
}

/// Where levels 0 and 1 start in each file.
#[derive(Debug, Clone, Copy)]
enum Placement {
    /// DDS: after the header, level 0, then level 1.
    Dds,
    /// Uncompressed KTX2: per file, the offsets of level 0 and of level 1.
    Ktx2([[u64; 2]; 2]),
}

impl Placement {
    /// Where level `k` (0 or 1) starts in each file; `level0_bytes`, level 0's length in
    /// one file, places DDS's level 1.
    fn start(self, k: usize, level0_bytes: u64) -> [u64; 2] {
        match self {
            Placement::Dds => [HEADER_LEN + if k == 0 { 0 } else { level0_bytes }; 2],
            Placement::Ktx2(o) => [o[0][k], o[1][k]],
        }
    }
}

#[derive(Default)]
struct State {
    stats: PackStats,
    /// Rows written, of level 0 and of level 1.
    rows: [u64; 2],
    /// The first write error.
    error: Option<Error>,
    /// A band beyond the format's range (the chain's packer refuses the map).
    out_of_range: bool,
}

impl<'a> EarlyWriter<'a> {
    /// A writer into two fresh DDS files (staged temporaries), `packer` quantising.
    pub fn new(packer: EarlyPacker, lean1: (&'a Path, File), lean2: (&'a Path, File)) -> Self {
        Self {
            packer,
            place: Placement::Dds,
            files: [lean1, lean2],
            pool: BandPool::default(),
            state: Mutex::default(),
        }
    }

    /// A writer into two fresh uncompressed KTX2 files, levels 0 and 1 of each at the offsets
    /// `offsets` gives ([`ktx2::early_offsets`] of each file's header).
    pub fn ktx2(
        packer: EarlyPacker,
        offsets: [[u64; 2]; 2],
        lean1: (&'a Path, File),
        lean2: (&'a Path, File),
    ) -> Self {
        Self {
            place: Placement::Ktx2(offsets),
            ..Self::new(packer, lean1, lean2)
        }
    }

    /// After the pass: both headers and the levels the pass did not hand over (2 and up, or 1
    /// and up where the chain kept level 1), each file with its stamp, and the whole pair's
    /// stats. The files then hold the bytes the streamed writers give for `packer`, the
    /// chain's packer made with the options of this writer's: [`crate::dds::write_pair_streamed`]'s,
    /// or [`ktx2::write_pair_streamed`]'s, whose header of another length than the offsets
    /// were found for fails the bake instead of misplacing a level. Write errors of the bands
    /// written during the pass surface here.
    pub fn finish(
        self,
        packer: &Packer<'_>,
        stamps: [&Stamp; 2],
        band_bytes: usize,
    ) -> Result<PackStats> {
        let (state, first) = self.checked(packer)?;
        let id = &stamps[0].id;
        let mut files = self.files;
        if let Placement::Dds = self.place {
            // The header at 0, the coarser levels after those the pass wrote.
            let mut end = HEADER_LEN;
            for k in 0..first {
                let (w, h) = packer.chain().level_dims(k);
                end += (self.packer.row_bytes(w) * h as usize) as u64;
            }
            let head = chain_header(packer, id)?;
            for (p, f) in &mut files {
                let io = |e| Error::Io(e).with_path(*p);
                write_all_at(f, &head, 0).map_err(io)?;
                f.seek(SeekFrom::Start(end)).map_err(io)?;
            }
        }
        let [(p1, f1), (p2, f2)] = files;
        let mut w1 = BufWriter::with_capacity(WRITE_BUFFER, f1);
        let mut w2 = BufWriter::with_capacity(WRITE_BUFFER, f2);
        let rest = match self.place {
            Placement::Dds => {
                stream_levels(packer, first, (p1, &mut w1), (p2, &mut w2), band_bytes)?
            }
            Placement::Ktx2(offsets) => ktx2::write_pair_streamed(
                packer,
                None,
                id,
                (p1, &stamps[0].ktx2, &mut w1),
                (p2, &stamps[1].ktx2, &mut w2),
                band_bytes,
                Some((first, offsets)),
            )?,
        };
        w1.flush().map_err(|e| Error::Io(e).with_path(p1))?;
        w2.flush().map_err(|e| Error::Io(e).with_path(p2))?;
        Ok(state.stats.merge(rest))
    }

    /// The pass's outcome: its stats and how many levels it wrote whole (1, or 2 where it
    /// handed level 1 over and the chain did not keep it); its first write error, or the
    /// refusal of a band beyond the format's range, or a level not written whole.
    fn checked(&self, packer: &Packer<'_>) -> Result<(State, usize)> {
        let state = std::mem::take(&mut *self.lock());
        if let Some(e) = state.error {
            return Err(e);
        }
        let chain = packer.chain();
        let h = chain.level_dims(0).1;
        if state.out_of_range || packer.format() != self.packer.format() {
            return Err(Error::Unsupported(format!(
                "level 0 was not written whole ({} of {h} rows)",
                state.rows[0]
            )));
        }
        // Level 1 is in the files too where the pass handed it over (and not kept).
        let first = chain.first_stored().min(chain.level_count());
        for k in 0..first {
            let h = chain.level_dims(k).1;
            if state.rows[k] != h as u64 {
                return Err(Error::Unsupported(format!(
                    "level {k} was not written whole ({} of {h} rows)",
                    state.rows[k]
                )));
            }
        }
        Ok((state, first))
    }

    /// Pack a band of `n` rows of level `k` (`row_bytes` each) with `pack`, write it at `offset`
    /// in both files and record the outcome: the rows, or that `pack` found them beyond the
    /// format's range, or the write error (after which no band is written).
    fn take_band(
        &self,
        k: usize,
        n: usize,
        row_bytes: usize,
        offset: [u64; 2],
        pack: impl FnOnce(&mut [u8], &mut [u8], &mut PackScratch) -> Option<PackStats>,
    ) {
        if self.lock().error.is_some() {
            return;
        }
        let mut band = self.pool.take(n * row_bytes);
        let result = match pack(&mut band.lean1, &mut band.lean2, &mut band.scratch) {
            Some(st) => self.put_band(&band, offset).map(|()| Some(st)),
            None => Ok(None),
        };
        self.pool.give(band);
        let mut state = self.lock();
        match result {
            Ok(Some(st)) => {
                state.stats = state.stats.merge(st);
                state.rows[k] += n as u64;
            }
            Ok(None) => state.out_of_range = true,
            Err(e) => {
                state.error.get_or_insert(e);
            }
        }
    }

    fn put_band(&self, band: &Band, offset: [u64; 2]) -> Result<()> {
        for (((p, f), bytes), offset) in self
            .files
            .iter()
            .zip([&band.lean1, &band.lean2])
            .zip(offset)
        {
            write_band_at((p, f), bytes, offset)?;
        }
        Ok(())
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }
}

impl PassSink for EarlyWriter<'_> {
    fn rows(&self, rows: LevelZeroRows<'_>) {
        let row_bytes = self.packer.row_bytes(rows.width);
        let n = rows.normals.len() / rows.width as usize;
        let within = (rows.first_row as usize * row_bytes) as u64;
        let offset = self.place.start(0, 0).map(|s| s + within);
        self.take_band(0, n, row_bytes, offset, |l1, l2, scratch| {
            self.packer.pack(rows, l1, l2, scratch)
        });
    }

    fn takes_level_one(&self) -> bool {
        true
    }

    fn level_one(&self, rows: LevelOneRows<'_>) {
        let (w0, h0) = rows.level0;
        debug_assert_eq!(rows.width, level_size(w0, 1));
        let level0_bytes = self.packer.row_bytes(w0) * h0 as usize;
        let row_bytes = self.packer.row_bytes(rows.width);
        let n = rows.moments.len() / rows.width as usize;
        let within = (rows.first_row as usize * row_bytes) as u64;
        let offset = self.place.start(1, level0_bytes as u64).map(|s| s + within);
        self.take_band(1, n, row_bytes, offset, |l1, l2, scratch| {
            Some(self.packer.pack_level_one(rows, l1, l2, scratch))
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use lean_core::input::{RawImage, Samples, SourceInfo};
    use lean_core::mip::{EdgeMode, Precision};
    use lean_core::normal::DecodeOptions;
    use lean_core::storage::{PackOptions, StorageFormat};

    /// A write that fails while the pass runs (here: a file opened read-only) is kept and
    /// reported by `finish`, naming the file; the other file's bands do not hide it.
    #[test]
    fn a_failed_level_zero_write_surfaces_in_finish_naming_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a.dds"), dir.path().join("b.dds"));
        std::fs::write(&a, b"").unwrap();
        std::fs::write(&b, b"").unwrap();
        let fa = File::open(&a).unwrap();
        let fb = File::options().write(true).open(&b).unwrap();
        let opts = PackOptions::default();
        let early = StorageFormat::Rgba16F
            .early_packer(&opts, Precision::F32)
            .unwrap()
            .unwrap();
        let writer = EarlyWriter::new(early, (&a, fa), (&b, fb));
        let (w, h) = (40u32, 37u32);
        let raw = RawImage {
            width: w,
            height: h,
            channels: 3,
            channel_names: Vec::new(),
            samples: Samples::U8(
                (0..w * h)
                    .flat_map(|i| [(i * 7 % 256) as u8, (i * 13 % 256) as u8, 230])
                    .collect(),
            ),
            info: SourceInfo {
                container: "png",
                bit_depth: 8,
                ..SourceInfo::default()
            },
        };
        let chain = lean_core::pass::decode(
            raw,
            &DecodeOptions::default(),
            EdgeMode::Wrap,
            Precision::F32,
            Some(&writer),
        )
        .unwrap()
        .chain;
        let kept = writer
            .state
            .lock()
            .unwrap()
            .error
            .as_ref()
            .map(|e| e.to_string());
        assert!(
            kept.is_some_and(|e| e.contains("a.dds")),
            "the pass's write error is kept"
        );
        let packer = StorageFormat::Rgba16F.packer(&chain, &opts).unwrap();
        let err = writer
            .finish(&packer, [&Stamp::default(); 2], crate::dds::BAND_BYTES)
            .unwrap_err();
        assert!(err.to_string().contains("a.dds"), "{err}");
    }
}
