//! The assets each stage of the example scene is dressed in.

use std::path::{Path, PathBuf};

use lean_runtime::scene::Stage;

/// The shipped example assets.
pub const ASSETS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/assets");
/// The thesis's mesh, from the shared data (no verified licence: not shipped).
const TEAPOT: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../shared/data/models/teapot.obj"
);

/// The mesh and colour map of `stage`: the showcase's spot with its own colour map; the
/// thesis's teapot (spot where ../shared is absent) with the black marble.
pub fn dressing(stage: Stage) -> (PathBuf, PathBuf) {
    let assets = Path::new(ASSETS);
    match stage {
        Stage::Showcase => (assets.join("spot.obj"), assets.join("spot_texture.png")),
        Stage::Thesis => {
            let teapot = PathBuf::from(TEAPOT);
            let mesh = if teapot.exists() {
                teapot
            } else {
                assets.join("spot.obj")
            };
            (mesh, assets.join("Marble006_1K-JPG_Color.jpg"))
        }
    }
}
