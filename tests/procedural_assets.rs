//! The shipped generated assets are what `leansss::procedural` makes (`cargo run --example
//! procedural` rewrites them): a change to the generator without the files, or the reverse,
//! fails here. The PNG is compared decoded, by an independent decoder (`image`).

use std::path::Path;

fn assets() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/examples/assets"))
}

#[test]
fn the_shipped_grooves_are_the_generators() {
    let shipped = image::open(assets().join("grooves_normals.png"))
        .unwrap()
        .to_rgb8();
    let made = leansss::procedural::grooves();
    assert_eq!(shipped.dimensions(), made.dimensions());
    assert!(
        shipped.as_raw() == made.as_raw(),
        "run: cargo run --example procedural"
    );
}

#[test]
fn the_shipped_torus_is_the_generators() {
    let shipped = std::fs::read_to_string(assets().join("torus.obj")).unwrap();
    assert!(
        shipped == leansss::procedural::torus_obj(64, 32),
        "run: cargo run --example procedural"
    );
}
