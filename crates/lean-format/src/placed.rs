//! Level 1 of a layout's two textures written at its place in their DDS files while the pass
//! over level 0 encodes it ([`LevelOnePlacer`]): a DDS file holds level 1 right after its
//! header and level 0, so its offset is known before any texel, and level 1 need not wait
//! for its turn in memory. The streamed writer then passes over it ([`crate::stream::BandSink::skip`]).

use std::fs::File;
use std::path::Path;
use std::sync::Mutex;

use lean_core::pass::LevelOnePlacer;
use lean_core::storage::TextureShape;
use lean_core::{Error, Result};

use crate::bake_id::BakeId;
use crate::dds;
use crate::io::{start_writeback, write_all_at};

/// Writes level 1's bands of two DDS textures into their staged files (see the module docs).
pub struct PlacedLevelOne<'a> {
    /// Each texture's path (for errors) and its staged temporary.
    files: [(&'a Path, File); 2],
    /// Where level 1 starts in each file.
    starts: [u64; 2],
    /// The first write error; no band is written after it.
    error: Mutex<Option<Error>>,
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
            files,
            error: Mutex::new(None),
        })
    }

    /// After the pass: both files back, for the writer of the other levels; or the first
    /// write error, naming its file.
    pub fn finish(self) -> Result<[File; 2]> {
        if let Some(e) = self.error.into_inner().unwrap_or_else(|e| e.into_inner()) {
            return Err(e);
        }
        let [(_, a), (_, b)] = self.files;
        Ok([a, b])
    }
}

impl LevelOnePlacer for PlacedLevelOne<'_> {
    fn place(&self, texture: usize, offset: u64, bytes: &[u8]) {
        if self.lock().is_some() {
            return;
        }
        let (path, file) = &self.files[texture];
        let at = self.starts[texture] + offset;
        let written = write_all_at(file, bytes, at)
            .and_then(|()| start_writeback(file, at, bytes.len() as u64));
        if let Err(e) = written {
            self.lock().get_or_insert(Error::Io(e).with_path(path));
        }
    }
}

impl PlacedLevelOne<'_> {
    fn lock(&self) -> std::sync::MutexGuard<'_, Option<Error>> {
        self.error.lock().unwrap_or_else(|e| e.into_inner())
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
        placer.finish().unwrap();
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
        let e = placer.finish().unwrap_err();
        assert!(e.to_string().contains("r.dds"), "{e}");
        assert!(
            std::fs::read(&a).unwrap().is_empty(),
            "no band after the error"
        );
    }
}
