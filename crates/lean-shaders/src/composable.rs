//! The shader pack's functions as a naga_oil composable module, for engines that compose WGSL
//! with naga_oil's `#define_import_path` and `#import` (Bevy before 0.20, and engines built
//! the same way). One module, `leansss::lean`: `functions.wgsl` as it is (it has no
//! bindings and no entry points), so that a material shader can
//! `#import leansss::lean::{lobe_from_moments, lobe_ndf_view, to_view_plane, ...}` the LEAN
//! lobe, the view-plane transform, the roughness layout's shading (`ggx_ndf`,
//! `geometric_aa_alpha2`), the pixel terms and the blur weights (`gauss`). The functions
//! and their guards are docs/SHADERS.md's; what naga validates in the passes is what ships
//! here, under an import path.

use std::path::{Path, PathBuf};

/// The import path a material shader names.
pub const IMPORT_PATH: &str = "leansss::lean";

/// One composable module: the file it is written to, and its source with its
/// `#define_import_path` line first.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Composable {
    pub file_name: &'static str,
    pub import_path: &'static str,
    pub source: String,
}

/// Every composable module of the pack.
pub fn modules() -> Vec<Composable> {
    vec![Composable {
        file_name: "leansss_lean.wgsl",
        import_path: IMPORT_PATH,
        source: format!("#define_import_path {IMPORT_PATH}\n\n{}", crate::FUNCTIONS),
    }]
}

/// Write [`modules`] into `dir` (created if needed); the paths written.
pub fn export(dir: &Path) -> Result<Vec<PathBuf>, String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    modules()
        .into_iter()
        .map(|m| {
            let path = dir.join(m.file_name);
            std::fs::write(&path, &m.source).map_err(|e| format!("{}: {e}", path.display()))?;
            Ok(path)
        })
        .collect()
}
