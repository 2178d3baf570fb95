//! The shader pack's functions as a module other shaders import, in the two module systems
//! engines compose WGSL with:
//! - **naga_oil** (`#define_import_path`, `#import`: Bevy before 0.20, and engines built the
//!   same way): [`modules`], one module `leansss::lean`;
//! - **WESL** (`import`: Bevy 0.20's shader system, through the `wesl` crate):
//!   [`wesl_modules`], one file `leansss/lean.wesl`, the module `<where it is put>::leansss::lean`.
//!
//! Both are `functions.wgsl` as it is (it has no bindings and no entry points), so that a
//! material shader can import the LEAN lobe (`lobe_from_moments`, `lobe_ndf_view`), the
//! view-plane transform (`to_view_plane`), the roughness layout's shading (`ggx_ndf`,
//! `geometric_aa_alpha2`), the pixel terms and the blur weights (`gauss`). The functions
//! and their guards are docs/SHADERS.md's; what naga validates in the passes is what ships.

use std::path::{Path, PathBuf};

/// The import path a material shader names.
pub const IMPORT_PATH: &str = "leansss::lean";

/// One composable module: the file it is written to, the path other modules import it by,
/// and its source (naga_oil's with its `#define_import_path` line first).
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

/// Every WESL module of the pack: the file (relative to the export folder, which becomes
/// the modules' parent: `package::leansss::lean` where the folder is the package root) and
/// its source. The module path is the file's, so it carries no import-path line.
pub fn wesl_modules() -> Vec<Composable> {
    vec![Composable {
        file_name: "leansss/lean.wesl",
        import_path: "leansss::lean",
        source: crate::FUNCTIONS.to_string(),
    }]
}

/// Write [`modules`] into `dir` (created if needed); the paths written.
pub fn export(dir: &Path) -> Result<Vec<PathBuf>, String> {
    write(dir, modules())
}

/// Write [`wesl_modules`] into `dir` (created if needed); the paths written.
pub fn export_wesl(dir: &Path) -> Result<Vec<PathBuf>, String> {
    write(dir, wesl_modules())
}

fn write(dir: &Path, modules: Vec<Composable>) -> Result<Vec<PathBuf>, String> {
    modules
        .into_iter()
        .map(|m| {
            let path = dir.join(m.file_name);
            let parent = path.parent().unwrap_or(dir);
            std::fs::create_dir_all(parent).map_err(|e| format!("{}: {e}", parent.display()))?;
            std::fs::write(&path, &m.source).map_err(|e| format!("{}: {e}", path.display()))?;
            Ok(path)
        })
        .collect()
}
