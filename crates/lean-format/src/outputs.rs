//! A bake's outputs on disk in any layout, checked to be one bake's: the LEAN pair through
//! [`crate::pair`], the other layouts through their [`LayoutSidecar`]'s texture list. The
//! same guarantee as the pair's (docs/FORMATS.md): every texture carries the bake id its
//! sidecar names and the digest it records, or the reader is told which file does not
//! belong.

use std::path::{Path, PathBuf};

use lean_core::layout::Layout;
use lean_core::{Error, Result};
use serde::Serialize;

use crate::LoadedTexture;
use crate::pair::{self, check_digest, check_file, check_id};
use crate::sidecar::{self, AnySidecar, LayoutSidecar};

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
        AnySidecar::Lean(_) => {
            let v = pair::verify(first)?;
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

/// Read the bake whose first texture is `first` (a layout sidecar beside it), each texture
/// checked against the sidecar as it is read: its bake id, and the digest of the bytes
/// decoded (so a file replaced between a check and the read cannot slip through). A pair's
/// sidecar is refused: [`crate::pair::read`] reads pairs.
pub fn read_layout(first: &Path) -> Result<LayoutBake> {
    let side_path = sidecar::path_for(first);
    let side = match sidecar::read_any(&side_path)? {
        AnySidecar::Layout(side) => side,
        AnySidecar::Lean(_) => {
            return Err(Error::input(
                "bad-sidecar",
                "this is a LEAN pair's sidecar (read it with pair::read)",
            )
            .with_path(&side_path));
        }
    };
    let paths = layout_textures(first, &side, &side_path)?;
    let mut textures = Vec::with_capacity(paths.len());
    for (path, record) in paths.iter().zip(&side.textures) {
        let (texture, digest) = crate::read_texture_with_digest(path)?;
        check_id(path, texture.bake_id, &side_path, &side.bake_id)?;
        check_digest(path, &digest, &record.digest, &side_path)?;
        let top = texture.levels.first().map(|l| (l.0, l.1));
        if top != Some((side.width, side.height)) || texture.levels.len() as u32 != side.levels {
            return Err(Error::input(
                "torn",
                format!(
                    "does not match its sidecar {} ({} levels from {:?}; the sidecar says {} from {}x{})",
                    side_path.display(),
                    texture.levels.len(),
                    top,
                    side.levels,
                    side.width,
                    side.height
                ),
            )
            .with_path(path));
        }
        textures.push(texture);
    }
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
