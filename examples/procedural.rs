//! Write the generated test assets into examples/assets (`leansss::procedural`):
//!
//! ```sh
//! cargo run --example procedural
//! ```
//!
//! `grooves_normals.png`, a 512 x 512 brushed-metal normal map whose slopes vary almost only
//! across its grooves, and `torus.obj`, a torus curved both ways. The shipped copies are
//! these files; the `procedural_assets` test checks they still are.

use std::path::Path;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/assets");
    let grooves = dir.join("grooves_normals.png");
    leansss::procedural::grooves().save(&grooves)?;
    let torus = dir.join("torus.obj");
    std::fs::write(&torus, leansss::procedural::torus_obj(64, 32))?;
    eprintln!("wrote {} and {}", grooves.display(), torus.display());
    Ok(())
}
