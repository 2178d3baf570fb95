//! Print the measured table of docs/VALIDATION.md: the pre-softened deficit and the curl-test
//! correlation of the real maps in ../shared/data.
//!
//! ```sh
//! cargo run --release --example validation_table
//! ```

use std::path::Path;

use lean_core::input;
use lean_core::mip::{EdgeMode, LeanChain, Precision};
use lean_core::normal::{DecodeOptions, decode_normals};
use lean_core::validate;

const MAPS: [&str; 14] = [
    "normal_maps/NormalTangentTest_Normal.png",
    "normal_maps/water_normals.png",
    "normal_maps/ScratchedGold-Normal.png",
    "normal_maps/scifi_1_normal.png",
    "normal_maps/r_normal_map.png",
    "normal_maps/ninja_normal_16bit.png",
    "normal_maps/FlightHelmet_Materials_LeatherPartsMat_Normal.png",
    "normal_maps/Ground054_1K-JPG_NormalGL.jpg",
    "pairs/bevy_parallax_cube/cube_normal.png",
    "pairs/stone_godot_rock/texture_rock_normal.png",
    "pairs/marble_ambientcg_Marble006/Marble006_1K-JPG_NormalGL.jpg",
    "height_and_validation/ntp_heightfield_normalmap_online.png",
    "height_and_validation/ntp_resize_512.png",
    "height_and_validation/ntp_resize_128.png",
];

fn main() {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data");
    println!("| map | deficit | y corr. |\n|---|---|---|");
    for f in MAPS {
        let (_, raw) = match input::load(&data.join(f)) {
            Ok(r) => r,
            Err(e) => {
                eprintln!("{e}");
                continue;
            }
        };
        let (map, _) = decode_normals(&raw, &DecodeOptions::default()).expect("decodes");
        let chain = LeanChain::from_normals(map, EdgeMode::Wrap, Precision::F64);
        let s = validate::softness(&chain, raw.info.bit_depth);
        let y = validate::y_correlation(chain.normals());
        let name = f.rsplit('/').next().unwrap();
        println!(
            "| {name} | {} | {} |",
            s.map_or("-".into(), |s| format!("{:.2}", s.deficit)),
            y.map_or("-".into(), |y| format!("{y:+.2}"))
        );
    }
}
