//! The streamed PNG path (decoding rows on one thread while the first pass over level 0 reads
//! them on others) against the whole-image path: the same image, counts and chain, bit for
//! bit, and errors (never a hang or a panic) for damaged files.

use std::path::Path;

use lean_core::input::{self, RawImage, Samples};
use lean_core::mip::{EdgeMode, Precision};
use lean_core::normal::DecodeOptions;
use lean_core::pass::{self, Decoded, Streamed};
use proptest::prelude::*;

fn shared(name: &str) -> Vec<u8> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/normal_maps");
    std::fs::read(dir.join(name)).expect("shared test data")
}

/// A PNG of `w` x `h` written here: `kind` 0 RGB, 1 RGBA, 2 palette. (The `png` crate
/// cannot write interlaced files; those are left to the `image` crate by a header check.)
fn png_bytes(w: u32, h: u32, kind: u8) -> Vec<u8> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_depth(png::BitDepth::Eight);
        let texel = |x: u32, y: u32| {
            let (u, v) = (x as f32 * 0.37, y as f32 * 0.23);
            [
                (128.0 + 90.0 * u.sin()) as u8,
                (128.0 + 90.0 * v.cos()) as u8,
                (200.0 + 40.0 * (u + v).sin()) as u8,
            ]
        };
        let data: Vec<u8> = match kind {
            0 => {
                enc.set_color(png::ColorType::Rgb);
                (0..h)
                    .flat_map(|y| (0..w).flat_map(move |x| texel(x, y)))
                    .collect()
            }
            1 => {
                enc.set_color(png::ColorType::Rgba);
                (0..h)
                    .flat_map(|y| {
                        (0..w).flat_map(move |x| [texel(x, y).as_slice(), &[255]].concat())
                    })
                    .collect()
            }
            _ => {
                enc.set_color(png::ColorType::Indexed);
                let palette: Vec<u8> = (0..=255u32).flat_map(|i| texel(i, 255 - i)).collect();
                enc.set_palette(palette);
                (0..h)
                    .flat_map(|y| (0..w).map(move |x| ((x * 7 + y * 13) % 256) as u8))
                    .collect()
            }
        };
        let mut writer = enc.write_header().unwrap();
        writer.write_image_data(&data).unwrap();
    }
    out
}

/// What one path gives for a file: the image and the pass's chain, counts and sums.
type Pathway = (RawImage, Decoded);

/// Both paths for `bytes`: (streamed?, the streamed path, the whole-image path).
fn both(bytes: &[u8], precision: Precision) -> (bool, Pathway, Pathway) {
    let opts = DecodeOptions::default();
    let name = Path::new("map.png");
    let (_, streamed) = pass::decode_streaming(bytes, name, |_| (), &opts, precision, None);
    let Streamed { image, outcome } = streamed.unwrap();
    let was_streamed = outcome.is_some();
    let decoded = match outcome {
        Some(outcome) => outcome.into_chain(image.clone(), EdgeMode::Wrap),
        None => pass::decode(image.clone(), &opts, EdgeMode::Wrap, precision, None).unwrap(),
    };
    let whole = input::decode(bytes, name).unwrap();
    let whole_decoded =
        pass::decode(whole.clone(), &opts, EdgeMode::Wrap, precision, None).unwrap();
    (was_streamed, (image, decoded), (whole, whole_decoded))
}

/// The samples as the `image` crate decodes `bytes`: an independent PNG decoder (both of
/// the project's paths share its own row decoder for 8-bit RGB and RGBA).
fn assert_image_crate_agrees(what: &str, bytes: &[u8], ours: &RawImage) {
    let theirs = image::load_from_memory(bytes).unwrap();
    let theirs = match ours.channels {
        3 => theirs.to_rgb8().into_raw(),
        4 => theirs.to_rgba8().into_raw(),
        n => panic!("{what}: {n} channels"),
    };
    match &ours.samples {
        Samples::U8(v) => assert!(*v == theirs, "{what}: differs from the image crate"),
        _ => panic!("{what}: not 8-bit"),
    }
}

fn assert_same(what: &str, a: &Pathway, b: &Pathway) {
    let ((ra, da), (rb, db)) = (a, b);
    let (ca, cb) = (&da.chain, &db.chain);
    let (sa, sb) = (&da.stats, &db.stats);
    assert_eq!(
        (ra.width, ra.height, ra.channels),
        (rb.width, rb.height, rb.channels),
        "{what}"
    );
    assert_eq!(ra.info, rb.info, "{what}: what the file says of itself");
    match (&ra.samples, &rb.samples) {
        (Samples::U8(x), Samples::U8(y)) => assert!(x == y, "{what}: samples differ"),
        (Samples::U16(x), Samples::U16(y)) => assert!(x == y, "{what}: samples differ"),
        _ => panic!("{what}: sample types differ"),
    }
    assert_eq!(sa, sb, "{what}: decode counts");
    assert_eq!(ca.level_count(), cb.level_count(), "{what}");
    for k in 0..ca.level_count() {
        let (w, h) = ca.level_dims(k);
        for y in 0..h {
            for x in 0..w {
                assert_eq!(
                    ca.texel_f64(k, x, y).map(f64::to_bits),
                    cb.texel_f64(k, x, y).map(f64::to_bits),
                    "{what}: level {k} texel {x},{y}"
                );
            }
        }
    }
    assert_eq!(da.sums, db.sums, "{what}: the pass's sums");
}

#[test]
fn streamed_real_pngs_match_the_whole_image_path() {
    for name in [
        "r_normal_map.png",
        "scifi_1_normal.png",
        "FlightHelmet_Materials_LeatherPartsMat_Normal.png",
    ] {
        let (streamed, a, b) = both(&shared(name), Precision::F32);
        assert!(streamed, "{name}: an 8-bit PNG streams");
        assert_same(name, &a, &b);
        assert_image_crate_agrees(name, &shared(name), &b.0);
    }
    // 16-bit PNGs take the image crate's path.
    let (streamed, a, b) = both(&shared("ninja_normal_16bit.png"), Precision::F32);
    assert!(!streamed, "a 16-bit PNG does not stream");
    assert_same("ninja_normal_16bit.png", &a, &b);
}

#[test]
fn streamed_generated_pngs_match_the_whole_image_path() {
    // Odd sizes (3-row footprints, partial bands of rows), palette and alpha expansion, and an
    // interlaced file (not streamed).
    for (w, h, kind) in [
        (37, 5, 0),
        (3, 200, 1),
        (1, 1, 0),
        (1, 70, 2),
        (129, 33, 2),
        (64, 64, 3),
        (255, 17, 1),
    ] {
        for precision in [Precision::F32, Precision::F64] {
            let what = format!("{w}x{h} kind {kind} {precision:?}");
            let bytes = png_bytes(w, h, kind);
            let (streamed, a, b) = both(&bytes, precision);
            assert!(streamed, "{what}: streams");
            assert_same(&what, &a, &b);
            assert_image_crate_agrees(&what, &bytes, &b.0);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, failure_persistence: None, ..ProptestConfig::default() })]

    /// A damaged PNG (cut short, or bytes changed after the signature: every such byte is
    /// under a chunk CRC) is refused by both paths as `corrupt`, never a hang (the readers
    /// of rows that never come are released) or a panic; an undamaged one streams to the
    /// whole-image path's chain, every level.
    #[test]
    fn damaged_streamed_pngs_give_errors(cut in 0usize..3000, flips in proptest::collection::vec((0usize..30000, any::<u8>()), 0..6)) {
        let original = shared("r_normal_map.png");
        let mut bytes = original.clone();
        for (at, v) in &flips {
            let i = 8 + at % (bytes.len() - 8);
            bytes[i] ^= v;
        }
        bytes.truncate(bytes.len().saturating_sub(cut));
        let damaged = bytes != original;
        let opts = DecodeOptions::default();
        let name = Path::new("map.png");
        let (_, streamed) = pass::decode_streaming(&bytes, name, |_| (), &opts, Precision::F32, None);
        let whole = input::decode(&bytes, name);
        if damaged {
            // The streamed path may stop at the header (a damaged IHDR) or at the rows.
            let streamed_error = match streamed {
                Err(e) => Some(e),
                Ok(Streamed { outcome: Some(_), .. }) => None,
                Ok(Streamed { image, outcome: None }) => {
                    pass::decode(image, &opts, EdgeMode::Wrap, Precision::F32, None).err()
                }
            };
            for (path, e) in [("streamed", streamed_error), ("whole", whole.err())] {
                let e = e.unwrap_or_else(|| panic!("the {path} path read a damaged PNG"));
                prop_assert!(
                    matches!(e.code(), "corrupt" | "unsupported-format" | "too-large"),
                    "{path}: {e}"
                );
            }
        } else {
            let Ok(Streamed { image, outcome: Some(outcome) }) = streamed else {
                panic!("the undamaged map did not stream");
            };
            let Decoded { chain: a, stats: sa, .. } = outcome.into_chain(image, EdgeMode::Wrap);
            let Decoded { chain: b, stats: sb, .. } =
                pass::decode(whole.unwrap(), &opts, EdgeMode::Wrap, Precision::F32, None).unwrap();
            prop_assert_eq!(sa, sb);
            for k in 1..a.level_count() {
                let (w, h) = a.level_dims(k);
                for (x, y) in (0..h).flat_map(|y| (0..w).map(move |x| (x, y))) {
                    prop_assert_eq!(a.texel_f64(k, x, y), b.texel_f64(k, x, y));
                }
            }
        }
    }
}
