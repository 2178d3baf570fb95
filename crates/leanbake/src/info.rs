//! `leanbake info`: what a texture file is (from its header alone) and whether the bake it
//! belongs to is whole. The bake is found through the sidecar beside the file
//! (`<file>.json`) or a sidecar in its folder that lists it (the pair's second texture, a
//! layout's later ones).

use std::path::{Path, PathBuf};

use lean_core::Result;
use lean_core::names::Named;
use lean_core::storage::texel_type_name;
use lean_format::describe::{self, Description};
use lean_format::outputs;
use lean_format::sidecar::{self, Sidecar};
use serde::Serialize;

/// How many files of a folder are looked at for a sidecar naming the file: a folder of
/// thousands is not read whole for one `info`.
const MAX_FOLDER_ENTRIES: usize = 4096;

/// One described file.
#[derive(Debug, Clone, Serialize)]
pub struct Info {
    pub container: &'static str,
    /// The texel type (`rgba16f`, `r8`, `bc7`, ...).
    pub texel: String,
    pub width: u32,
    pub height: u32,
    pub levels: u32,
    /// Whether the levels make a full chain down to 1x1.
    pub full_chain: bool,
    pub compression: Option<String>,
    pub bake_id: Option<String>,
    /// The role in its bake: `lean1`/`lean2` for the pair, the layout's role names.
    pub role: Option<String>,
    /// The bake's layout, where a sidecar lists the file.
    pub layout: Option<&'static str>,
    /// The sidecar that lists the file.
    pub sidecar: Option<PathBuf>,
    /// `ok`, the verification error's code, or `none` (no sidecar lists it).
    pub bake: String,
    /// Why the bake is not whole, where it is not.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bake_error: Option<String>,
    pub bytes: u64,
}

/// Describe `path`. `Err` only where the file itself cannot be described (unreadable,
/// corrupt, unsupported); a torn bake is reported in [`Info::bake`].
pub fn info(path: &Path) -> Result<Info> {
    let Description {
        container,
        facts,
        file_length,
    } = describe::describe(path)?;
    let (format, channels, block) = facts.texel;
    let texel = match block {
        Some(b) => b.name().to_string(),
        None => texel_type_name(format, channels).to_string(),
    };
    let full = lean_core::mip::level_count(facts.width.max(1), facts.height.max(1));
    let mut out = Info {
        container: container.name(),
        texel,
        width: facts.width,
        height: facts.height,
        levels: facts.levels,
        full_chain: facts.levels == full,
        compression: facts.compression,
        bake_id: facts.bake_id.map(|id| id.to_hex()),
        role: facts.role,
        layout: None,
        sidecar: None,
        bake: "none".into(),
        bake_error: None,
        bytes: file_length,
    };
    if let Some(found) = find_bake(path) {
        out.role = out.role.or(Some(found.role));
        out.layout = Some(found.layout);
        match outputs::verify(&found.first) {
            Ok(_) => out.bake = "ok".into(),
            Err(e) => {
                out.bake = e.code().into();
                out.bake_error = Some(e.to_string());
            }
        }
        out.sidecar = Some(found.sidecar);
    }
    Ok(out)
}

/// The bake a file belongs to: its first texture, sidecar, layout and the file's role.
struct Found {
    first: PathBuf,
    sidecar: PathBuf,
    layout: &'static str,
    role: String,
}

fn find_bake(path: &Path) -> Option<Found> {
    let name = path.file_name()?.to_string_lossy().into_owned();
    let beside = sidecar::path_for(path);
    if let Some(found) = listed(&beside, &name) {
        return Some(found);
    }
    let folder = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let entries = std::fs::read_dir(&folder).ok()?;
    let mut sidecars: Vec<PathBuf> = entries
        .take(MAX_FOLDER_ENTRIES)
        .filter_map(|e| e.ok().map(|e| path.with_file_name(e.file_name())))
        .filter(|p| p.extension().is_some_and(|e| e == "json") && *p != beside)
        .collect();
    sidecars.sort();
    sidecars.iter().find_map(|s| listed(s, &name))
}

/// The bake of the sidecar at `side` if it lists the file named `name`.
fn listed(side: &Path, name: &str) -> Option<Found> {
    if !side.is_file() {
        return None;
    }
    let first = side.with_extension("");
    let found = |layout: &'static str, role: &str| Found {
        first: first.clone(),
        sidecar: side.to_path_buf(),
        layout,
        role: role.to_string(),
    };
    let s = Sidecar::read(side).ok()?;
    s.textures
        .iter()
        .find(|t| t.file == name)
        .map(|t| found(s.layout.name(), &t.role))
}
