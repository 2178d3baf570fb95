//! A bake's outputs on disk in any layout, checked to be one bake's: the LEAN pair through
//! [`crate::pair`], the other layouts through their [`LayoutSidecar`]'s texture list. The
//! same guarantee as the pair's (docs/FORMATS.md): every texture carries the bake id its
//! sidecar names and the digest it records, or the reader is told which file does not
//! belong.

use std::path::{Path, PathBuf};

use lean_core::layout::Layout;
use lean_core::{Error, Result};
use serde::Serialize;

use crate::pair::{self, check_file};
use crate::sidecar::{self, AnySidecar, LayoutSidecar};
use crate::texture::LoadedTexture;

/// What [`verify`] found consistent.
#[derive(Debug, Clone, Serialize)]
pub struct Verified {
    pub layout: Layout,
    /// Every texture, the first (the one the sidecar sits beside) first.
    pub textures: Vec<PathBuf>,
    pub sidecar: PathBuf,
    pub bake_id: String,
    /// The sidecar as read.
    #[serde(skip)]
    pub sidecar_contents: AnySidecar,
}

/// Check the textures of the bake whose first texture is `first` against the sidecar beside
/// it, without decoding them: ids (headers only) and digests (the whole files). `Err` names
/// the file that does not belong, with the codes of [`pair::verify`].
pub fn verify(first: &Path) -> Result<Verified> {
    let side_path = sidecar::path_for(first);
    match sidecar::read_any(&side_path)? {
        AnySidecar::Lean(side) => {
            let v = pair::verify_with(first, side, side_path)?;
            Ok(Verified {
                layout: Layout::Lean,
                textures: vec![v.lean1, v.lean2],
                sidecar: v.sidecar,
                bake_id: v.bake_id,
                sidecar_contents: AnySidecar::Lean(v.sidecar_contents),
            })
        }
        AnySidecar::Layout(side) => {
            let textures = layout_textures(first, &side, &side_path)?;
            for (path, record) in textures.iter().zip(&side.textures) {
                check_file(path, &record.digest, &side_path, &side.bake_id)?;
            }
            Ok(Verified {
                layout: side.layout,
                textures,
                sidecar: side_path,
                bake_id: side.bake_id.clone(),
                sidecar_contents: AnySidecar::Layout(side),
            })
        }
    }
}

/// A bake of a layout other than the pair, read whole: its sidecar and every texture, in the
/// sidecar's order.
#[derive(Debug, Clone)]
pub struct LayoutBake {
    pub sidecar: LayoutSidecar,
    pub textures: Vec<LoadedTexture>,
}

/// A bake read whole, in any layout.
#[derive(Debug, Clone)]
pub enum Bake {
    Pair(pair::Pair),
    Layout(LayoutBake),
}

/// Read the bake whose first texture is `first` through the sidecar beside it, read once:
/// a LEAN pair ([`pair::read`]) or another layout ([`read_layout`]), with their checks.
pub fn read(first: &Path) -> Result<Bake> {
    let side_path = sidecar::path_for(first);
    match sidecar::read_any(&side_path)? {
        AnySidecar::Lean(side) => pair::read_with(first, side, side_path).map(Bake::Pair),
        AnySidecar::Layout(side) => read_layout_with(first, side, side_path).map(Bake::Layout),
    }
}

/// Read the bake whose first texture is `first` (a layout sidecar beside it), each texture
/// checked against the sidecar as it is read: its bake id, the digest of the bytes decoded,
/// its size and level count. A pair's sidecar is refused: [`crate::pair::read`] reads pairs.
pub fn read_layout(first: &Path) -> Result<LayoutBake> {
    let side_path = sidecar::path_for(first);
    match sidecar::read_any(&side_path)? {
        AnySidecar::Layout(side) => read_layout_with(first, side, side_path),
        AnySidecar::Lean(_) => Err(Error::input(
            "bad-sidecar",
            "this is a LEAN pair's sidecar (read it with pair::read)",
        )
        .with_path(&side_path)),
    }
}

fn read_layout_with(first: &Path, side: LayoutSidecar, side_path: PathBuf) -> Result<LayoutBake> {
    let paths = layout_textures(first, &side, &side_path)?;
    let textures = paths
        .iter()
        .zip(&side.textures)
        .map(|(path, record)| {
            pair::read_described(
                path,
                &pair::Described {
                    side_path: &side_path,
                    bake_id: &side.bake_id,
                    digest: &record.digest,
                    // A layout's textures differ in type (a normal and a roughness texture).
                    format: None,
                    size: (side.width, side.height),
                    levels: side.levels,
                },
            )
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(LayoutBake {
        sidecar: side,
        textures,
    })
}

/// The paths of a layout sidecar's textures, the first checked to be `first`.
fn layout_textures(first: &Path, side: &LayoutSidecar, side_path: &Path) -> Result<Vec<PathBuf>> {
    let named = first.file_name().map(|n| n.to_string_lossy().into_owned());
    match side.textures.first() {
        Some(t) if named.as_deref() == Some(t.file.as_str()) => {}
        Some(t) => {
            return Err(Error::input(
                "torn",
                format!("the sidecar belongs to '{}', not to this file", t.file),
            )
            .with_path(first));
        }
        None => {
            return Err(
                Error::input("bad-sidecar", "the sidecar lists no textures").with_path(side_path)
            );
        }
    }
    // A name with a folder in it would point the check at a file outside the bake's folder.
    if let Some(t) = side
        .textures
        .iter()
        .find(|t| Path::new(&t.file).file_name() != Some(std::ffi::OsStr::new(&t.file)))
    {
        return Err(Error::input(
            "bad-sidecar",
            format!("texture file name '{}' is not a plain file name", t.file),
        )
        .with_path(side_path));
    }
    let listed: Vec<&str> = side.textures.iter().map(|t| t.role.as_str()).collect();
    let sets = side.layout.role_sets();
    if !sets.iter().any(|roles| *roles == listed) {
        let expected: Vec<String> = sets.iter().map(|r| r.join(", ")).collect();
        return Err(Error::input(
            "bad-sidecar",
            format!(
                "a {} bake has the textures {}, but the sidecar lists {}",
                lean_core::names::Named::name(side.layout),
                expected.join(" or "),
                listed.join(", ")
            ),
        )
        .with_path(side_path));
    }
    Ok(side
        .textures
        .iter()
        .map(|t| first.with_file_name(&t.file))
        .collect())
}
