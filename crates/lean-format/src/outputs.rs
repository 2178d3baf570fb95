//! A bake's outputs on disk, in any layout, as one thing: its textures and the sidecar
//! beside the first, checked to come from one bake. POSIX cannot rename several files at
//! once, so a bake killed between its renames (or a set assembled by hand) can leave files
//! of two bakes under the final names; the bake id in every file and the digests in the
//! sidecar make that state detectable, and every reader here refuses it, naming the file
//! that does not belong (docs/FORMATS.md states the guarantee).

use std::path::{Path, PathBuf};

use lean_core::layout::Layout;
use lean_core::names::Named;
use lean_core::storage::StorageFormat;
use lean_core::{Error, Result};
use serde::Serialize;

use crate::bake_id::BakeId;
use crate::digest::FileDigest;
use crate::sidecar::{self, Sidecar};
use crate::texture::LoadedTexture;

/// What [`verify`] found consistent.
#[derive(Debug, Clone, Serialize)]
pub struct Verified {
    pub layout: Layout,
    /// Every texture, the first (the one the sidecar sits beside) first.
    pub textures: Vec<PathBuf>,
    pub sidecar: PathBuf,
    pub bake_id: String,
    /// The sidecar as read (callers need not read it again).
    #[serde(skip)]
    pub sidecar_contents: Sidecar,
}

/// A bake read whole: its sidecar and every texture, in the sidecar's order.
#[derive(Debug, Clone)]
pub struct Bake {
    pub sidecar: Sidecar,
    pub sidecar_path: PathBuf,
    /// The textures' paths, in the sidecar's order.
    pub paths: Vec<PathBuf>,
    pub textures: Vec<LoadedTexture>,
}

/// Check the textures of the bake whose first texture is `first` against the sidecar beside
/// it, without decoding them: ids (headers only) and digests (the whole files, read once).
/// `Err` names the file that does not belong: code `torn` (a file from another bake),
/// `corrupt` (changed since, or a sidecar edited), `unverifiable` (a pair from before bake
/// ids), or the reading error.
pub fn verify(first: &Path) -> Result<Verified> {
    let side_path = sidecar::path_for(first);
    verify_with(first, Sidecar::read(&side_path)?, side_path)
}

/// [`verify`] with the sidecar already read (from `side_path`).
pub(crate) fn verify_with(first: &Path, side: Sidecar, side_path: PathBuf) -> Result<Verified> {
    let textures = texture_paths(first, &side)?;
    for (path, record) in textures.iter().zip(&side.textures) {
        check_file(path, &record.digest, &side_path, &side.bake_id)?;
    }
    Ok(Verified {
        layout: side.layout,
        textures,
        sidecar: side_path,
        bake_id: side.bake_id.clone(),
        sidecar_contents: side,
    })
}

/// Read the bake whose first texture is `first` through the sidecar beside it, each texture
/// checked against the sidecar as it is read: its bake id, the digest of the bytes decoded,
/// its size and level count (and, for a pair, its texel format).
pub fn read(first: &Path) -> Result<Bake> {
    let side_path = sidecar::path_for(first);
    read_with(first, Sidecar::read(&side_path)?, side_path)
}

/// [`read`] with the sidecar already read (from `side_path`).
pub(crate) fn read_with(first: &Path, side: Sidecar, side_path: PathBuf) -> Result<Bake> {
    let paths = texture_paths(first, &side)?;
    // A pair's two textures share the sidecar's format; the other layouts' differ in type
    // (a normal and a roughness texture), which their records name.
    let format = (side.layout == Layout::Lean)
        .then(|| side.storage_format())
        .flatten();
    let textures = paths
        .iter()
        .zip(&side.textures)
        .map(|(path, record)| {
            read_described(
                path,
                &Described {
                    side_path: &side_path,
                    bake_id: &side.bake_id,
                    digest: &record.digest,
                    format,
                    size: (side.width, side.height),
                    levels: side.levels,
                },
            )
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(Bake {
        sidecar: side,
        sidecar_path: side_path,
        paths,
        textures,
    })
}

/// The paths of a sidecar's textures, the first checked to be `first` (the sidecar's
/// fields were checked as it was read: roles, plain names).
fn texture_paths(first: &Path, side: &Sidecar) -> Result<Vec<PathBuf>> {
    let named = first.file_name().map(|n| n.to_string_lossy().into_owned());
    let listed = side.textures.first().map(|t| t.file.as_str());
    if named.as_deref() != listed {
        return Err(Error::input(
            "torn",
            format!(
                "the sidecar belongs to '{}', not to this file",
                listed.unwrap_or_default()
            ),
        )
        .with_path(first));
    }
    Ok(side
        .textures
        .iter()
        .map(|t| first.with_file_name(&t.file))
        .collect())
}

/// The id check of one texture against its sidecar.
fn check_id(path: &Path, found: Option<BakeId>, side_path: &Path, want: &str) -> Result<()> {
    match found {
        Some(id) if id.to_hex() == want => Ok(()),
        Some(id) => Err(Error::input(
            "torn",
            format!(
                "this texture is from another bake (bake id {id}, {} says {want})",
                side_path.display()
            ),
        )
        .with_path(path)),
        None => Err(Error::input(
            "torn",
            format!(
                "this texture carries no bake id ({} says {want}): it is not from this bake",
                side_path.display()
            ),
        )
        .with_path(path)),
    }
}

fn check_digest(path: &Path, found: &FileDigest, want: &FileDigest, side: &Path) -> Result<()> {
    if found == want {
        return Ok(());
    }
    let what = if found.bytes != want.bytes {
        format!(
            "{} bytes, {} says {}",
            found.bytes,
            side.display(),
            want.bytes
        )
    } else {
        format!(
            "its content hash differs from the one in {}",
            side.display()
        )
    };
    Err(Error::input(
        "corrupt",
        format!("the texture changed after its bake: {what}"),
    )
    .with_path(path))
}

/// Check one texture against its sidecar without decoding it: its bake id (header only),
/// then its digest (the whole file, read once).
fn check_file(path: &Path, want: &FileDigest, side_path: &Path, bake_id: &str) -> Result<()> {
    // One open for the id, the length and the hash: a regular file only; a file of another
    // length than the sidecar records is refused without being read (a sparse file of
    // gigabytes costs nothing), and the hash reads at most one byte more than it records.
    let (mut file, len) = crate::io::open_regular(path)?;
    let container = crate::Container::from_path(path)?;
    let id = crate::container::bake_id_of(container, &mut file).map_err(|e| e.with_path(path))?;
    check_id(path, id, side_path, bake_id)?;
    std::io::Seek::rewind(&mut file).map_err(|e| Error::Io(e).with_path(path))?;
    let found = if len != want.bytes {
        FileDigest {
            bytes: len,
            xxh3_128: String::new(),
        }
    } else {
        FileDigest::of_reader(std::io::Read::take(file, want.bytes + 1))
            .map_err(|e| Error::Io(e).with_path(path))?
    };
    check_digest(path, &found, want, side_path)
}

/// One texture of a bake as its sidecar describes it.
struct Described<'a> {
    side_path: &'a Path,
    bake_id: &'a str,
    digest: &'a FileDigest,
    /// Its texel format, where the sidecar names it (a pair's two textures share one).
    format: Option<StorageFormat>,
    size: (u32, u32),
    levels: u32,
}

/// Read `path`, checked against its sidecar as it is read: the bake id, the digest of the
/// very bytes decoded (a file replaced between a check and the read cannot slip through),
/// the texel format where known, the size and the level count.
fn read_described(path: &Path, want: &Described) -> Result<LoadedTexture> {
    let (texture, digest) = crate::read_texture_with_digest(path)?;
    check_id(path, texture.bake_id, want.side_path, want.bake_id)?;
    check_digest(path, &digest, want.digest, want.side_path)?;
    let top = texture.levels.first().map_or((0, 0), |l| (l.0, l.1));
    let levels = texture.levels.len() as u32;
    if want.format.is_some_and(|f| f != texture.format) || top != want.size || levels != want.levels
    {
        let format =
            |f: Option<StorageFormat>| f.map_or(String::new(), |f| format!("{} ", f.name()));
        return Err(Error::input(
            "torn",
            format!(
                "does not match its sidecar {} ({}{}x{}, {levels} levels; the sidecar says {}{}x{}, {} levels)",
                want.side_path.display(),
                format(want.format.map(|_| texture.format)),
                top.0,
                top.1,
                format(want.format),
                want.size.0,
                want.size.1,
                want.levels
            ),
        )
        .with_path(path));
    }
    Ok(texture)
}
