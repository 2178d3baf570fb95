//! Level 1 of a layout's two textures written where it waits for its turn while the pass over
//! level 0 encodes it ([`LevelOnePlacer`]), so that the bake need not hold it. A DDS file
//! holds level 1 right after its header and level 0, so its offset is known before any
//! texel: there it goes straight to its place, and the streamed writer passes over it
//! ([`crate::stream::BandSink::skip`]). Other containers (KTX2, smallest level first; EXR,
//! whose tiles are compressed in file order) take it from a scratch file ([`Spill`]) in
//! its turn ([`SpilledLevelOne::replay`]).

use std::fs::File;
use std::path::Path;
use std::sync::Mutex;

use lean_core::pass::LevelOnePlacer;
use lean_core::storage::TextureShape;
use lean_core::{Error, Result};

use crate::bake_id::BakeId;
use crate::dds;
use crate::io::write_band_at;
use crate::spill::Spill;

/// Writes level 1's bands of two textures where they wait (see the module docs).
pub struct PlacedLevelOne<'a> {
    target: Target<'a>,
    /// Where level 1 starts, per texture, in its file or in the scratch file.
    starts: [u64; 2],
    /// Level 1's bytes and the bytes of its rows (of texels or of blocks), per texture.
    levels: [(usize, usize); 2],
    /// The first write error; no band is written after it.
    error: Mutex<Option<Error>>,
}

enum Target<'a> {
    /// Each texture's path (for errors) and its staged temporary.
    Files([(&'a Path, File); 2]),
    Spill(Spill),
}

/// Where level 1 went, after the pass.
pub enum Placed {
    /// Into both DDS files, given back for the writer of the other levels.
    Files([File; 2]),
    /// Into a scratch file, to be replayed in its turn.
    Spilled(SpilledLevelOne),
}

/// Level 1 of two textures in a scratch file.
pub struct SpilledLevelOne {
    spill: Spill,
    starts: [u64; 2],
    levels: [(usize, usize); 2],
}

/// Bytes replayed at a time, in whole units.
const REPLAY_BYTES: usize = 2 << 20;

impl SpilledLevelOne {
    /// Texture `texture`'s level 1, handed to `put` in order, in bands of whole rows.
    pub fn replay(&self, texture: usize, mut put: impl FnMut(&[u8]) -> Result<()>) -> Result<()> {
        let (len, row) = self.levels[texture];
        let step = (REPLAY_BYTES / row.max(1)).max(1) * row;
        let mut buf = Vec::new();
        for at in (0..len).step_by(step.max(1)) {
            buf.resize(step.min(len - at), 0);
            self.spill
                .read_at(&mut buf, self.starts[texture] + at as u64)?;
            put(&buf)?;
        }
        Ok(())
    }
}

/// Level 1's bytes and row bytes of `shape` (none for a one-level texture).
fn level_one(shape: &TextureShape) -> (usize, usize) {
    match shape.sizes.len() {
        0 | 1 => (0, 0),
        _ => (shape.level_bytes(1), shape.row_bytes(1)),
    }
}

impl<'a> PlacedLevelOne<'a> {
    /// Level 1 of two DDS textures of `shapes`, into `files` (fresh staged temporaries).
    pub fn dds(shapes: [&TextureShape; 2], files: [(&'a Path, File); 2]) -> Result<Self> {
        let start = |s: &TextureShape| -> Result<u64> {
            // The header's length depends on the shape, not on the id it carries.
            let head = dds::shape_header(s, &BakeId::default())?;
            Ok(head.len() as u64 + s.level_bytes(0) as u64)
        };
        Ok(Self {
            starts: [start(shapes[0])?, start(shapes[1])?],
            levels: shapes.map(level_one),
            target: Target::Files(files),
            error: Mutex::new(None),
        })
    }

    /// Level 1 of two textures of `shapes`, into a scratch file in `dir` (the outputs' folder).
    pub fn spill(shapes: [&TextureShape; 2], dir: &Path) -> Result<Self> {
        let levels = shapes.map(level_one);
        Ok(Self {
            starts: [0, levels[0].0 as u64],
            levels,
            target: Target::Spill(Spill::create_in(dir)?),
            error: Mutex::new(None),
        })
    }

    /// After the pass: where level 1 went; or the first write error, naming its file.
    pub fn finish(self) -> Result<Placed> {
        if let Some(e) = self.error.into_inner().unwrap_or_else(|e| e.into_inner()) {
            return Err(e);
        }
        Ok(match self.target {
            Target::Files([(_, a), (_, b)]) => Placed::Files([a, b]),
            Target::Spill(spill) => Placed::Spilled(SpilledLevelOne {
                spill,
                starts: self.starts,
                levels: self.levels,
            }),
        })
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Option<Error>> {
        self.error.lock().unwrap_or_else(|e| e.into_inner())
    }
}

impl LevelOnePlacer for PlacedLevelOne<'_> {
    fn place(&self, texture: usize, offset: u64, bytes: &[u8]) {
        if self.lock().is_some() {
            return;
        }
        let at = self.starts[texture] + offset;
        let written = match &self.target {
            Target::Files(files) => {
                let (path, file) = &files[texture];
                write_band_at((path, file), bytes, at)
            }
            // Not written back: it is read again soon, and dropped with the file.
            Target::Spill(spill) => spill.write_at(bytes, at),
        };
        if let Err(e) = written {
            self.lock().get_or_insert(e);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use lean_core::storage::StorageFormat;

    /// Level 1 lands right after each file's header and level 0 (its own shape's: a four- and
    /// a one-channel texture); a write that fails (a file opened read-only) is kept, later
    /// bands are not written, and `finish` reports it naming that file.
    #[test]
    fn bands_land_after_level_zero_and_a_failed_write_names_its_file() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("n.dds"), dir.path().join("r.dds"));
        let shapes = [
            TextureShape::chain(StorageFormat::Rgba16F, 4, None, (8, 6)),
            TextureShape::chain(StorageFormat::Rgba16F, 1, None, (8, 6)),
        ];
        let open = |p: &Path| {
            File::options()
                .create(true)
                .write(true)
                .truncate(true)
                .open(p)
                .unwrap()
        };
        let placer =
            PlacedLevelOne::dds([&shapes[0], &shapes[1]], [(&a, open(&a)), (&b, open(&b))])
                .unwrap();
        placer.place(0, 8, &[1; 8]);
        placer.place(1, 2, &[2; 2]);
        assert!(matches!(placer.finish().unwrap(), Placed::Files(_)));
        // 148-byte headers; level 0 is 8 x 6 texels of 8 and of 2 bytes.
        let (na, nb) = (std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
        assert_eq!(na.len(), 148 + 384 + 16);
        assert_eq!(&na[148 + 384 + 8..], &[1; 8]);
        assert_eq!(nb.len(), 148 + 96 + 4);
        assert_eq!(&nb[148 + 96 + 2..], &[2; 2]);

        std::fs::write(&b, b"").unwrap();
        let placer = PlacedLevelOne::dds(
            [&shapes[0], &shapes[1]],
            [(&a, open(&a)), (&b, File::open(&b).unwrap())],
        )
        .unwrap();
        placer.place(1, 0, &[3; 2]);
        placer.place(0, 0, &[4; 8]);
        let Err(e) = placer.finish() else {
            panic!("the failed write is reported")
        };
        assert!(e.to_string().contains("r.dds"), "{e}");
        assert!(
            std::fs::read(&a).unwrap().is_empty(),
            "no band after the error"
        );
    }

    /// In a scratch file, level 1 of a four-channel half texture and of BC4 blocks (rows of
    /// blocks), placed band by band out of order, replays in order, whole, in bands of whole
    /// units; nothing is left in the folder.
    #[test]
    fn a_spilled_level_one_replays_in_order_in_whole_units() {
        use lean_core::storage::block::BlockFormat;
        let dir = tempfile::tempdir().unwrap();
        let shapes = [
            TextureShape::chain(StorageFormat::Rgba16F, 4, None, (600, 1000)),
            TextureShape::chain(
                StorageFormat::Rgba8Unorm,
                1,
                Some(BlockFormat::Bc4),
                (600, 1000),
            ),
        ];
        let placer = PlacedLevelOne::spill([&shapes[0], &shapes[1]], dir.path()).unwrap();
        let want: Vec<Vec<u8>> = shapes
            .iter()
            .map(|s| (0..s.level_bytes(1)).map(|i| (i * 7 % 251) as u8).collect())
            .collect();
        // Level 1 is 300 x 500: rows of 2400 bytes, and 125 rows of 75 BC4 blocks.
        let units = [(2400, 500), (600, 125)];
        for (t, (unit, n)) in units.into_iter().enumerate() {
            for band in (0..n).step_by(8).rev() {
                let span = band * unit..((band + 8).min(n)) * unit;
                placer.place(t, span.start as u64, &want[t][span]);
            }
        }
        let Ok(Placed::Spilled(spilled)) = placer.finish() else {
            panic!("a spilled level")
        };
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
        for (t, (unit, _)) in units.into_iter().enumerate() {
            let mut got = Vec::new();
            spilled
                .replay(t, |b| {
                    assert_eq!(b.len() % unit, 0, "whole units");
                    got.extend_from_slice(b);
                    Ok(())
                })
                .unwrap();
            assert!(got == want[t], "texture {t}");
        }
    }
}
