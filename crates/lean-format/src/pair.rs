//! A LEAN pair as one thing: two textures and the sidecar beside the first, checked to come
//! from one bake. POSIX cannot rename three files at once, so a bake killed between its
//! renames (or a pair assembled by hand) can leave files of two bakes under the final names;
//! the bake id in every file and the digests in the sidecar make that state detectable, and
//! every reader here refuses it (docs/FORMATS.md states the guarantee).

use std::path::{Path, PathBuf};

use lean_core::names::Named;
use lean_core::storage::StorageFormat;
use lean_core::{Error, Result};
use serde::Serialize;

use crate::bake_id::BakeId;
use crate::digest::FileDigest;
use crate::sidecar::{self, AnySidecar, Integrity, Sidecar};
use crate::texture::LoadedTexture;

/// A pair read whole and found consistent.
#[derive(Debug, Clone)]
pub struct Pair {
    pub sidecar: Sidecar,
    pub sidecar_path: PathBuf,
    pub lean1: LoadedTexture,
    pub lean2: LoadedTexture,
    pub lean2_path: PathBuf,
}

/// What [`verify`] found consistent.
#[derive(Debug, Clone, Serialize)]
pub struct Verified {
    pub lean1: PathBuf,
    pub lean2: PathBuf,
    pub sidecar: PathBuf,
    pub bake_id: String,
    /// The sidecar as read (callers need not read it again).
    #[serde(skip)]
    pub sidecar_contents: Sidecar,
}

/// The sidecar of `lean1` and the path of its lean2, checked to name `lean1`.
fn sidecar_of(lean1: &Path) -> Result<(Sidecar, PathBuf, PathBuf, Integrity)> {
    let side_path = sidecar::path_for(lean1);
    let side = match sidecar::read_any(&side_path)? {
        AnySidecar::Lean(side) => side,
        AnySidecar::Layout(other) => {
            return Err(Error::input(
                "not-a-pair",
                format!(
                    "the sidecar describes a {} bake ({}), not a LEAN pair",
                    other.layout.name(),
                    other
                        .textures
                        .iter()
                        .map(|t| t.role.as_str())
                        .collect::<Vec<_>>()
                        .join(" and ")
                ),
            )
            .with_path(&side_path));
        }
    };
    let (lean2, integrity) = pair_of(lean1, &side, &side_path)?;
    Ok((side, side_path, lean2, integrity))
}

/// The path of lean2 and the integrity record of a pair's sidecar `side` (read from
/// `side_path`), checked to name `lean1`.
fn pair_of(lean1: &Path, side: &Sidecar, side_path: &Path) -> Result<(PathBuf, Integrity)> {
    let named = lean1.file_name().map(|n| n.to_string_lossy().into_owned());
    if named.as_deref() != Some(side.lean1.as_str()) {
        return Err(Error::input(
            "torn",
            format!("the sidecar belongs to '{}', not to this file", side.lean1),
        )
        .with_path(lean1));
    }
    let lean2 = lean1.with_file_name(&side.lean2);
    let Some(integrity) = side.integrity.clone() else {
        return Err(Error::input(
            "unverifiable",
            "the sidecar has no bake id (written by a leanbake before bake ids): bake the pair again",
        )
        .with_path(side_path));
    };
    Ok((lean2, integrity))
}

/// The id check of one texture against its sidecar.
pub(crate) fn check_id(
    path: &Path,
    found: Option<BakeId>,
    side_path: &Path,
    want: &str,
) -> Result<()> {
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

pub(crate) fn check_digest(
    path: &Path,
    found: &FileDigest,
    want: &FileDigest,
    side: &Path,
) -> Result<()> {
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
pub(crate) fn check_file(
    path: &Path,
    want: &FileDigest,
    side_path: &Path,
    bake_id: &str,
) -> Result<()> {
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

/// Check a pair against its sidecar without decoding it: both textures' bake ids (headers
/// only) and digests (the whole files, read once). `Err` names the file that does not
/// belong: code `torn` (a file from another bake), `corrupt` (changed since), `unverifiable`
/// (no ids), or the reading error.
pub fn verify(lean1: &Path) -> Result<Verified> {
    let (side, side_path, ..) = sidecar_of(lean1)?;
    verify_with(lean1, side, side_path)
}

/// [`verify`] with the pair's sidecar already read (from `side_path`).
pub(crate) fn verify_with(lean1: &Path, side: Sidecar, side_path: PathBuf) -> Result<Verified> {
    let (lean2, integrity) = pair_of(lean1, &side, &side_path)?;
    for (path, want) in [
        (lean1, &integrity.lean1),
        (lean2.as_path(), &integrity.lean2),
    ] {
        check_file(path, want, &side_path, &integrity.bake_id)?;
    }
    Ok(Verified {
        lean1: lean1.to_path_buf(),
        lean2,
        sidecar: side_path,
        bake_id: integrity.bake_id,
        sidecar_contents: side,
    })
}

/// Read a pair through the sidecar beside `lean1`, refusing one whose files are not all from
/// one bake (the same errors as [`verify`]) or do not match the sidecar's description.
pub fn read(lean1: &Path) -> Result<Pair> {
    let (side, side_path, ..) = sidecar_of(lean1)?;
    read_with(lean1, side, side_path)
}

/// [`read`] with the pair's sidecar already read (from `side_path`).
pub(crate) fn read_with(lean1: &Path, side: Sidecar, side_path: PathBuf) -> Result<Pair> {
    let (lean2, integrity) = pair_of(lean1, &side, &side_path)?;
    let texture = |path: &Path, digest: &FileDigest| {
        read_described(
            path,
            &Described {
                side_path: &side_path,
                bake_id: &integrity.bake_id,
                digest,
                format: Some(side.format),
                size: (side.width, side.height),
                levels: side.levels,
            },
        )
    };
    let lean1_texture = texture(lean1, &integrity.lean1)?;
    let lean2_texture = texture(&lean2, &integrity.lean2)?;
    Ok(Pair {
        sidecar: side,
        sidecar_path: side_path,
        lean1: lean1_texture,
        lean2: lean2_texture,
        lean2_path: lean2,
    })
}

/// One texture of a bake as its sidecar describes it.
pub(crate) struct Described<'a> {
    pub side_path: &'a Path,
    pub bake_id: &'a str,
    pub digest: &'a FileDigest,
    /// Its texel format, where the sidecar names it (a pair's two textures share one).
    pub format: Option<StorageFormat>,
    pub size: (u32, u32),
    pub levels: u32,
}

/// Read `path`, checked against its sidecar as it is read: the bake id, the digest of the
/// very bytes decoded (a file replaced between a check and the read cannot slip through),
/// the texel format where known, the size and the level count.
pub(crate) fn read_described(path: &Path, want: &Described) -> Result<LoadedTexture> {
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
