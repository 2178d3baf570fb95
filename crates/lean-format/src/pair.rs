//! The thesis pair as its readers want it: [`crate::outputs`]' bake, refused unless its layout
//! is `lean`, with the two textures by name.

use std::path::{Path, PathBuf};

use lean_core::layout::Layout;
use lean_core::names::Named;
use lean_core::{Error, Result};
use serde::Serialize;

use crate::outputs;
use crate::sidecar::{self, Sidecar};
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

/// The sidecar beside `lean1`, refused (`not-a-pair`) where it describes another layout.
fn pair_sidecar(lean1: &Path) -> Result<(Sidecar, PathBuf)> {
    let side_path = sidecar::path_for(lean1);
    let side = Sidecar::read(&side_path)?;
    if side.layout != Layout::Lean {
        let roles: Vec<&str> = side.textures.iter().map(|t| t.role.as_str()).collect();
        return Err(Error::input(
            "not-a-pair",
            format!(
                "the sidecar describes a {} bake ({}), not a LEAN pair",
                side.layout.name(),
                roles.join(" and ")
            ),
        )
        .with_path(&side_path));
    }
    Ok((side, side_path))
}

/// Check a pair against its sidecar without decoding it ([`outputs::verify`], for a pair).
pub fn verify(lean1: &Path) -> Result<Verified> {
    let (side, side_path) = pair_sidecar(lean1)?;
    let v = outputs::verify_with(lean1, side, side_path)?;
    let [lean1, lean2]: [PathBuf; 2] = v.textures.try_into().expect("a pair has two textures");
    Ok(Verified {
        lean1,
        lean2,
        sidecar: v.sidecar,
        bake_id: v.bake_id,
        sidecar_contents: v.sidecar_contents,
    })
}

/// Read a pair through the sidecar beside `lean1` ([`outputs::read`], for a pair).
pub fn read(lean1: &Path) -> Result<Pair> {
    let (side, side_path) = pair_sidecar(lean1)?;
    let bake = outputs::read_with(lean1, side, side_path)?;
    let [lean1, lean2]: [LoadedTexture; 2] =
        bake.textures.try_into().expect("a pair has two textures");
    Ok(Pair {
        sidecar: bake.sidecar,
        sidecar_path: bake.sidecar_path,
        lean1,
        lean2,
        lean2_path: bake.paths[1].clone(),
    })
}
