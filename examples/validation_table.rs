//! Print the measured tables of docs/VALIDATION.md: the `pre-softened` measure and the
//! curl-test correlation of the real maps in ../shared/data, and the `pre-softened`
//! calibration on softened copies of them (Gaussian blurs and upscales made with the `image`
//! crate's filters, re-quantised to 8 bits as an export would), with the rates.
//!
//! ```sh
//! cargo run --release --example validation_table
//! ```

use std::path::Path;

use image::imageops::{self, FilterType};
use lean_core::input;
use lean_core::mip::{EdgeMode, LeanChain, Precision};
use lean_core::normal::{DecodeOptions, NormalMap, decode_normals};
use lean_core::validate::{self, Softness};

/// The maps, and whether SOURCES.md says they are crisp (`Some(true)`), softened
/// (`Some(false)`), or neither is known (`None`).
const MAPS: [(&str, Option<bool>); 16] = [
    ("normal_maps/NormalTangentTest_Normal.png", Some(true)),
    ("normal_maps/water_normals.png", Some(true)),
    ("normal_maps/ScratchedGold-Normal.png", Some(true)),
    ("normal_maps/scifi_1_normal.png", Some(true)),
    ("normal_maps/r_normal_map.png", Some(true)),
    ("normal_maps/ninja_normal_16bit.png", Some(true)),
    (
        "normal_maps/FlightHelmet_Materials_LeatherPartsMat_Normal.png",
        Some(true),
    ),
    ("normal_maps/Ground054_1K-JPG_NormalGL.jpg", Some(true)),
    ("normal_maps/Ground054_1K-JPG_NormalDX.jpg", Some(true)),
    ("normal_maps/r_normal_map_reversed_y.png", Some(true)),
    ("pairs/bevy_parallax_cube/cube_normal.png", Some(true)),
    ("pairs/stone_godot_rock/texture_rock_normal.png", Some(true)),
    (
        "pairs/marble_ambientcg_Marble006/Marble006_1K-JPG_NormalGL.jpg",
        Some(true),
    ),
    (
        "height_and_validation/ntp_heightfield_normalmap_online.png",
        Some(true),
    ),
    ("height_and_validation/ntp_resize_512.png", Some(false)),
    ("height_and_validation/ntp_resize_128.png", None),
];

/// The softness, the `y-convention` correlation, and the curl test of level 0 alone.
fn measure(map: NormalMap, bits: u8) -> (Option<Softness>, Option<f64>, Option<f64>) {
    let chain = LeanChain::from_normals(map, EdgeMode::Wrap, Precision::F64);
    // Every level is held: the checks read them (no sums from a pass over level 0).
    let sums = validate::PassSums::default();
    (
        validate::softness(&chain, &sums, bits),
        validate::y_test(&chain, &sums),
        validate::y_correlation_at(&chain, &sums, 0),
    )
}

fn to_rgb8(map: &NormalMap) -> image::RgbImage {
    image::RgbImage::from_fn(map.width(), map.height(), |x, y| {
        let n = map.get(x, y);
        image::Rgb([n.x, n.y, n.z].map(|c| ((c * 0.5 + 0.5) * 255.0).round() as u8))
    })
}

fn from_rgb8(img: &image::RgbImage) -> NormalMap {
    NormalMap::from_fn(img.width(), img.height(), |x, y| {
        let p = img.get_pixel(x, y).0.map(|c| c as f32 / 127.5 - 1.0);
        glam::Vec3::new(p[0], p[1], p[2].max(0.05))
    })
}

/// Softened copies: what artists' tools do to a map.
fn softened(img: &image::RgbImage) -> Vec<(String, image::RgbImage)> {
    let mut out: Vec<(String, image::RgbImage)> = [1.0f32, 2.0, 3.0]
        .into_iter()
        .map(|s| (format!("blur sigma {s}"), imageops::blur(img, s)))
        .collect();
    let (w, h) = img.dimensions();
    for (name, f) in [
        ("triangle", FilterType::Triangle),
        ("Catmull-Rom", FilterType::CatmullRom),
        ("Lanczos3", FilterType::Lanczos3),
    ] {
        out.push((
            format!("2x upscale, {name}"),
            imageops::resize(img, w * 2, h * 2, f),
        ));
    }
    out.push((
        "1.5x upscale, Catmull-Rom".into(),
        imageops::resize(img, w * 3 / 2, h * 3 / 2, FilterType::CatmullRom),
    ));
    out
}

fn cells(s: Option<Softness>) -> String {
    match s {
        Some(s) => format!(
            "{:.2} | {:.2} | {}",
            s.fine_slope,
            s.kink,
            if s.pre_softened() { "**yes**" } else { "no" }
        ),
        None => "- | - | -".into(),
    }
}

fn main() {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data");
    let mut calibration = Vec::new();
    // (crisp maps flagged, crisp maps), (softened flagged, softened) by parent kind.
    let (mut fp, mut crisp) = (0, 0);
    let mut caught = std::collections::BTreeMap::<&str, (u32, u32)>::new();
    println!(
        "| map | fine slope | kink | pre-softened | y corr. | y corr., level 0 only |\n|---|---|---|---|---|---|"
    );
    for (f, truth) in MAPS {
        let (_, raw) = match input::load(&data.join(f)) {
            Ok(r) => r,
            Err(e) => {
                eprintln!("{e}");
                continue;
            }
        };
        let (map, _) = decode_normals(&raw, &DecodeOptions::default()).expect("decodes");
        let name = f.rsplit('/').next().unwrap();
        let (s, y, y0) = measure(map.clone(), raw.info.bit_depth);
        let flagged = s.is_some_and(|s| s.pre_softened());
        match truth {
            Some(true) => {
                crisp += 1;
                fp += flagged as u32;
            }
            Some(false) => {
                let e = caught.entry("real").or_default();
                e.0 += flagged as u32;
                e.1 += 1;
            }
            None => {}
        }
        let corr = |c: Option<f64>| c.map_or("-".into(), |c| format!("{c:+.2}"));
        println!("| {name} | {} | {} | {} |", cells(s), corr(y), corr(y0));
        if truth == Some(true) && raw.info.bit_depth == 8 && map.width() <= 1024 {
            // Smooth content measures like a softened map; count those parents apart.
            let smooth = s.is_some_and(|s| s.fine_slope >= validate::FINE_SLOPE_THRESHOLD);
            for (what, img) in softened(&to_rgb8(&map)) {
                let (s, _, _) = measure(from_rgb8(&img), 8);
                let kind = if smooth {
                    "of smooth crisp maps"
                } else {
                    "of rough crisp maps"
                };
                let e = caught.entry(kind).or_default();
                e.0 += s.is_some_and(|s| s.pre_softened()) as u32;
                e.1 += 1;
                calibration.push(format!("| {name}: {what} | {} |", cells(s)));
            }
        }
    }
    println!("\n| softened copy | fine slope | kink | pre-softened |\n|---|---|---|---|");
    for row in calibration {
        println!("{row}");
    }
    println!(
        "\nThresholds: fine slope >= {}, kink >= {}.",
        validate::FINE_SLOPE_THRESHOLD,
        validate::KINK_THRESHOLD
    );
    println!("False positives: {fp} of {crisp} crisp real maps.");
    for (kind, (hit, n)) in caught {
        println!("Softened maps caught ({kind}): {hit} of {n}.");
    }
}
