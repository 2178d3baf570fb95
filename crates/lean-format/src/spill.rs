//! A scratch file for what a bake makes before its turn in the outputs (level 1 of a pair
//! whose files hold level 0 first but are written after the pass, or smallest level first):
//! written at offsets from the pass's threads, read back once in file order. The bytes wait
//! in the page cache, which the system can write back and reclaim, instead of in the bake's
//! own memory (64 MiB for an rgba16f pair's level 1 at 4096^2), and are usually dropped
//! with the file before they reach the disk. The file lives in the output folder (a `/tmp`
//! on tmpfs would hold it in memory) and has no name there (`O_TMPFILE`, or removed as soon
//! as it is open), so a killed bake leaves nothing behind.

use std::fs::File;
use std::path::{Path, PathBuf};

use lean_core::{Error, Result};

use crate::io::{read_exact_at, write_all_at};

/// An anonymous scratch file (see the module docs).
pub struct Spill {
    file: File,
    /// The folder it is in, which errors name.
    dir: PathBuf,
}

impl Spill {
    /// A fresh scratch file in `dir`.
    pub fn create_in(dir: &Path) -> Result<Self> {
        let file = tempfile::tempfile_in(dir).map_err(|e| Error::Io(e).with_path(dir))?;
        Ok(Self {
            file,
            dir: dir.to_path_buf(),
        })
    }

    /// Write `bytes` at `offset`.
    pub fn write_at(&self, bytes: &[u8], offset: u64) -> Result<()> {
        write_all_at(&self.file, bytes, offset).map_err(|e| self.error(e))
    }

    /// Fill `buf` from `offset`.
    pub fn read_at(&self, buf: &mut [u8], offset: u64) -> Result<()> {
        read_exact_at(&self.file, buf, offset).map_err(|e| self.error(e))
    }

    /// Cut the file to `len` bytes: what a scratch file that lost its end reads as.
    #[cfg(test)]
    pub(crate) fn truncate_for_tests(&self, len: u64) {
        self.file.set_len(len).unwrap();
    }

    fn error(&self, e: std::io::Error) -> Error {
        Error::Io(std::io::Error::new(
            e.kind(),
            format!("the scratch file of level 1: {e}"),
        ))
        .with_path(&self.dir)
    }
}

/// What lean-core's level-1 keepers set aside goes here (the clean layout's BC6H moments).
impl lean_core::pass::Scratch for Spill {
    fn write_at(&self, bytes: &[u8], offset: u64) -> Result<()> {
        Spill::write_at(self, bytes, offset)
    }

    fn read_at(&self, buf: &mut [u8], offset: u64) -> Result<()> {
        Spill::read_at(self, buf, offset)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Bands written out of order read back in order; the folder holds no file meanwhile;
    /// reading past what was written is an error naming the folder.
    #[test]
    fn bands_written_anywhere_read_back_and_leave_no_file() {
        let dir = tempfile::tempdir().unwrap();
        let spill = Spill::create_in(dir.path()).unwrap();
        spill.write_at(&[3; 100], 200).unwrap();
        spill.write_at(&[1; 200], 0).unwrap();
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
        let mut buf = vec![0; 300];
        spill.read_at(&mut buf, 0).unwrap();
        assert!(buf[..200].iter().all(|&b| b == 1) && buf[200..].iter().all(|&b| b == 3));
        let e = spill.read_at(&mut buf, 100).unwrap_err();
        assert!(
            e.to_string().contains(&dir.path().display().to_string()),
            "{e}"
        );
    }
}
