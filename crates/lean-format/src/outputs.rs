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
