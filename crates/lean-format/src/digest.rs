//! Content digests of the written textures, recorded in the sidecar and checked by
//! `leanbake verify` and the pair readers. XXH3-128 (not a cryptographic hash: it detects
//! corruption, truncation and files from another bake, not tampering) because it runs at
//! memory speed: reading a 4096^2 pair back from the page cache and hashing it costs a few
//! percent of the bake.

use std::io::Read;
use std::path::Path;

use serde::{Deserialize, Serialize};
use xxhash_rust::xxh3::Xxh3;

/// A file's length and digest.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FileDigest {
    pub bytes: u64,
    /// XXH3-128 of the whole file, 32 hex digits.
    pub xxh3_128: String,
}

impl FileDigest {
    /// The digest of bytes in memory.
    pub fn of_bytes(bytes: &[u8]) -> Self {
        Self {
            bytes: bytes.len() as u64,
            xxh3_128: format!("{:032x}", xxhash_rust::xxh3::xxh3_128(bytes)),
        }
    }

    /// The digest of a file, read in blocks.
    pub fn of_file(path: &Path) -> std::io::Result<Self> {
        Self::of_reader(std::fs::File::open(path)?)
    }

    /// The digest of everything `reader` yields.
    pub fn of_reader(mut file: impl Read) -> std::io::Result<Self> {
        let mut hasher = Xxh3::new();
        let mut buf = vec![0u8; 1 << 20];
        let mut bytes = 0u64;
        loop {
            let n = match file.read(&mut buf) {
                Ok(0) => break,
                Ok(n) => n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                Err(e) => return Err(e),
            };
            hasher.update(&buf[..n]);
            bytes += n as u64;
        }
        Ok(Self {
            bytes,
            xxh3_128: format!("{:032x}", hasher.digest128()),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_and_its_bytes_have_one_digest_and_a_flipped_bit_changes_it() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("f");
        // Over two read blocks, so the streamed hash is exercised across a boundary.
        let mut data: Vec<u8> = (0..(3 << 19) as u32)
            .map(|i| (i * 31 % 251) as u8)
            .collect();
        std::fs::write(&p, &data).unwrap();
        let d = FileDigest::of_file(&p).unwrap();
        assert_eq!(d, FileDigest::of_bytes(&data));
        assert_eq!(d.bytes, data.len() as u64);
        data[1 << 20] ^= 1;
        assert_ne!(d, FileDigest::of_bytes(&data));
    }
}
