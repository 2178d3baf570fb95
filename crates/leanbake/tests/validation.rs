//! Each finding code is triggered by an input that has the problem and not by one that does
//! not, on real maps from `../shared/data` and generated ones.

mod common;

use std::path::Path;

use common::*;
use lean_core::input;
use lean_core::mip::{EdgeMode, LeanChain, Precision};
use lean_core::normal::{DecodeOptions, NormalMap, decode_normals};
use lean_core::validate;

fn codes_of(input: &Path, extra: &[&str]) -> (i32, Vec<String>) {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a.dds"), dir.path().join("b.dds"));
    let mut args: Vec<&std::ffi::OsStr> = vec![
        input.as_os_str(),
        "--json".as_ref(),
        "-o".as_ref(),
        a.as_os_str(),
        b.as_os_str(),
    ];
    args.extend(extra.iter().map(std::ffi::OsStr::new));
    let out = leanbake(&args);
    let v: serde_json::Value =
        serde_json::from_str(&out.stdout).unwrap_or_else(|_| panic!("json: {}", out.stderr));
    let f = &v["files"][0];
    let mut codes: Vec<String> = f["findings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x["code"].as_str().unwrap().to_string())
        .collect();
    if let Some(c) = f["error"]["code"].as_str() {
        codes.push(c.to_string());
    }
    (out.code, codes)
}

fn has(codes: &[String], c: &str) -> bool {
    codes.iter().any(|x| x == c)
}

/// Crisp maps from ../shared/data that must not be called pre-softened (their measures are in
/// docs/VALIDATION.md).
const CRISP: [&str; 12] = [
    "normal_maps/NormalTangentTest_Normal.png",
    "normal_maps/water_normals.png",
    "normal_maps/ScratchedGold-Normal.png",
    "normal_maps/scifi_1_normal.png",
    "normal_maps/ninja_normal_16bit.png",
    "normal_maps/FlightHelmet_Materials_LeatherPartsMat_Normal.png",
    "pairs/bevy_parallax_cube/cube_normal.png",
    "pairs/stone_godot_rock/texture_rock_normal.png",
    "normal_maps/r_normal_map.png",
    "normal_maps/Ground054_1K-JPG_NormalGL.jpg",
    "pairs/marble_ambientcg_Marble006/Marble006_1K-JPG_NormalGL.jpg",
    "height_and_validation/ntp_heightfield_normalmap_online.png",
];

fn softness(map: NormalMap, bits: u8) -> validate::Softness {
    let chain = LeanChain::from_normals(map, EdgeMode::Wrap, Precision::F64);
    validate::softness(&chain, &Default::default(), bits).expect("measurable")
}

/// A crisp procedural map: value noise with a power-law octave sum (no blur anywhere).
fn crisp_map(size: u32, seed: u64) -> NormalMap {
    let hash = |x: i64, y: i64, o: u64| {
        let mut h = (x as u64).wrapping_mul(0x9E3779B97F4A7C15)
            ^ (y as u64).wrapping_mul(0xC2B2AE3D27D4EB4F)
            ^ (o + seed).wrapping_mul(0x165667B19E3779F9);
        h ^= h >> 29;
        h = h.wrapping_mul(0xBF58476D1CE4E5B9);
        h ^= h >> 32;
        (h >> 40) as f32 / (1u64 << 24) as f32 - 0.5
    };
    let mut height = vec![0.0f32; (size * size) as usize];
    for o in 0..7u32 {
        let cell = 1i64 << o; // texels per noise cell: octave o
        let amp = cell as f32; // height amplitude grows with wavelength: slopes equal per octave
        for y in 0..size as i64 {
            for x in 0..size as i64 {
                height[(y * size as i64 + x) as usize] +=
                    amp * hash(x / cell, y / cell, o as u64) * 0.3;
            }
        }
    }
    NormalMap::from_fn(size, size, |x, y| {
        let at = |x: u32, y: u32| height[((y % size) * size + (x % size)) as usize];
        glam::Vec3::new(at(x, y) - at(x + 1, y), at(x, y + 1) - at(x, y), 1.0)
    })
}

/// Separable Gaussian blur of the normals, then renormalised (what an artist's "soften" does).
fn blurred(map: &NormalMap, sigma: f32) -> NormalMap {
    let (w, h) = (map.width() as i64, map.height() as i64);
    let r = (3.0 * sigma).ceil() as i64;
    let k: Vec<f32> = (-r..=r)
        .map(|i| (-(i * i) as f32 / (2.0 * sigma * sigma)).exp())
        .collect();
    let pass = |src: &dyn Fn(i64, i64) -> glam::Vec3, dx: i64, dy: i64| -> Vec<glam::Vec3> {
        (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .map(|(x, y)| {
                (-r..=r)
                    .map(|i| {
                        src((x + i * dx).rem_euclid(w), (y + i * dy).rem_euclid(h))
                            * k[(i + r) as usize]
                    })
                    .sum()
            })
            .collect()
    };
    let a = pass(&|x, y| map.get(x as u32, y as u32), 1, 0);
    let b = pass(&|x, y| a[(y * w + x) as usize], 0, 1);
    NormalMap::new(
        map.width(),
        map.height(),
        b.into_iter().map(|v| v.normalize()).collect(),
    )
    .unwrap()
}

#[test]
fn pre_softened_separates_generated_crisp_from_blurred_and_spares_real_crisp_maps() {
    for seed in 0..3 {
        let crisp = crisp_map(256, seed);
        let s = softness(crisp.clone(), 32);
        assert!(!s.pre_softened(), "seed {seed}: crisp {s:?}");
        for sigma in [1.0, 2.0, 3.0] {
            let s = softness(blurred(&crisp, sigma), 32);
            assert!(s.pre_softened(), "seed {seed}: sigma {sigma}: {s:?}");
        }
    }
    for f in CRISP {
        let (code, codes) = codes_of(&shared(f), &["--assume-linear"]);
        assert_eq!(code, 0, "{f}");
        assert!(!has(&codes, "pre-softened"), "{f}: {codes:?}");
    }
}

/// What an artist's tool does to a crisp map, saved as an 8-bit PNG in `dir`: a Gaussian blur
/// of `sigma` and a 2x Catmull-Rom upscale. The baker must warn `pre-softened` on both, and
/// only warn.
fn assert_softened_copies_are_caught(src: &Path, sigma: f32, dir: &Path) {
    let src = image::open(src).unwrap().to_rgb8();
    let (w, h) = src.dimensions();
    let blurred = dir.join("blurred.png");
    image::imageops::blur(&src, sigma).save(&blurred).unwrap();
    let upscaled = dir.join("upscaled.png");
    image::imageops::resize(&src, w * 2, h * 2, image::imageops::FilterType::CatmullRom)
        .save(&upscaled)
        .unwrap();
    for f in [&blurred, &upscaled] {
        let (code, codes) = codes_of(f, &[]);
        assert_eq!(code, 0, "a warning, not an error: {codes:?}");
        assert!(has(&codes, "pre-softened"), "{}: {codes:?}", f.display());
    }
}

#[test]
fn pre_softened_catches_a_blurred_and_an_upscaled_real_map_end_to_end() {
    // A blur of sigma 2 is the case the first measure missed.
    let dir = tempfile::tempdir().unwrap();
    let src = shared("normal_maps/ScratchedGold-Normal.png");
    assert_softened_copies_are_caught(&src, 2.0, dir.path());
}

#[test]
fn pre_softened_holds_on_a_map_the_thresholds_were_not_tuned_on() {
    // The grooved map (examples/assets, generated after the thresholds were set; anisotropic,
    // unlike every map above): crisp as shipped, softened once blurred or upscaled.
    let dir = tempfile::tempdir().unwrap();
    let shipped =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/assets/grooves_normals.png");
    let (code, codes) = codes_of(&shipped, &[]);
    assert_eq!(code, 0, "{codes:?}");
    assert!(!has(&codes, "pre-softened"), "as shipped: {codes:?}");
    assert_softened_copies_are_caught(&shipped, 1.5, dir.path());
}

#[test]
fn y_convention_warns_only_when_the_flag_does_not_match() {
    // The stated-DirectX maps (SOURCES.md) and their OpenGL twins: the PNG pair of the USD
    // working group and ambientCG's JPEG pair (whose block noise needs the coarser levels).
    for (dx, gl) in [
        ("r_normal_map_reversed_y.png", "r_normal_map.png"),
        (
            "Ground054_1K-JPG_NormalDX.jpg",
            "Ground054_1K-JPG_NormalGL.jpg",
        ),
    ] {
        let codes = |f: &str, y_down: bool| {
            let mut extra = vec!["--assume-linear"];
            if y_down {
                extra.push("--y-down");
            }
            codes_of(&shared(&format!("normal_maps/{f}")), &extra).1
        };
        assert!(has(&codes(dx, false), "y-convention"), "{dx}");
        assert!(!has(&codes(dx, true), "y-convention"), "{dx} --y-down");
        assert!(!has(&codes(gl, false), "y-convention"), "{gl}");
        assert!(has(&codes(gl, true), "y-convention"), "{gl} --y-down");
    }
}

#[test]
fn not_unit_length_flags_pre_averaged_maps_only() {
    assert!(has(
        &codes_of(&shared("normal_maps/Ground054_1K-JPG_NormalGL.jpg"), &[]).1,
        "not-unit-length"
    ));
    assert!(!has(
        &codes_of(&shared("normal_maps/water_normals.png"), &[]).1,
        "not-unit-length"
    ));
}

#[test]
fn invalid_z_flags_the_zero_bias_encoding() {
    let bad = shared("height_and_validation/r_normal_map_reversed_x_0_bias_z.png");
    assert!(has(&codes_of(&bad, &["--assume-linear"]).1, "invalid-z"));
    assert!(!has(
        &codes_of(
            &shared("normal_maps/r_normal_map.png"),
            &["--assume-linear"]
        )
        .1,
        "invalid-z"
    ));
}

#[test]
fn a_colour_tag_is_a_warning_and_the_values_are_read_as_linear() {
    let tagged = shared("normal_maps/r_normal_map.png");
    let (code, codes) = codes_of(&tagged, &[]);
    assert_eq!(code, 0, "{codes:?}");
    assert!(has(&codes, "srgb-tagged"));
    let (code, codes) = codes_of(&tagged, &["--assume-linear"]);
    assert_eq!(code, 0);
    assert!(!has(&codes, "srgb-tagged"), "--assume-linear silences it");
    // Refused only where warnings are.
    assert_eq!(codes_of(&tagged, &["--deny-warnings"]).0, 1);
    assert!(!has(
        &codes_of(&shared("normal_maps/water_normals.png"), &[]).1,
        "srgb-tagged"
    ));
}

/// The sRGB encoding curve, written here from IEC 61966-2-1 (independent of lean-core's
/// decoding curve), for making sRGB-encoded copies of real maps.
fn srgb_encode(linear: f64) -> f64 {
    if linear <= 0.003_130_8 {
        12.92 * linear
    } else {
        1.055 * linear.powf(1.0 / 2.4) - 0.055
    }
}

/// Calibration of `srgb-encoded` (docs/VALIDATION.md quotes what this prints, with
/// `-- --nocapture`): no real map fires it; an sRGB-encoded copy of each 8-bit RGB one does,
/// and `--decode-srgb` bakes that copy to the slopes of the original.
#[test]
fn srgb_encoded_content_is_found_on_copies_and_never_on_the_real_maps() {
    let dir = tempfile::tempdir().unwrap();
    let mut real = 0;
    let mut copies = 0;
    let mut entries: Vec<_> = std::fs::read_dir(shared("normal_maps"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    entries.sort();
    for path in entries {
        let raw = match input::load(&path) {
            Ok((_, raw)) => raw,
            Err(_) => continue,
        };
        let e = lean_core::srgb::evidence(&raw);
        let (code, codes) = codes_of(&path, &["--assume-linear"]);
        assert!(!has(&codes, "srgb-encoded"), "{}: {e:?}", path.display());
        real += 1;
        eprintln!("real {}: {e:?} -> exit {code}", path.display());
        let input::Samples::U8(samples) = &raw.samples else {
            continue;
        };
        if raw.channels != 3 && raw.channels != 4 {
            continue;
        }
        let encoded: Vec<u8> = samples
            .iter()
            .map(|&q| (srgb_encode(q as f64 / 255.0) * 255.0).round() as u8)
            .collect();
        let copy = dir.path().join(format!("srgb_{copies}.png"));
        let color = if raw.channels == 3 {
            image::ExtendedColorType::Rgb8
        } else {
            image::ExtendedColorType::Rgba8
        };
        image::save_buffer(&copy, &encoded, raw.width, raw.height, color).unwrap();
        let (code, codes) = codes_of(&copy, &[]);
        let e2 = lean_core::srgb::evidence(&input::load(&copy).unwrap().1);
        eprintln!("  sRGB-encoded copy: {e2:?} -> {codes:?}");
        assert_eq!(code, 1, "{}: {codes:?}", path.display());
        assert!(has(&codes, "srgb-encoded"), "{}: {codes:?}", path.display());
        assert!(
            !has(&codes, "not-unit-length"),
            "the diagnosis is the curve"
        );
        // Decoded through the curve, the copy bakes to the original's slopes (8-bit
        // round trips through the curve lose up to a code in the dark end).
        let out = |name: &str| dir.path().join(name);
        let bake = |input: &Path, extra: &[&str], a: &str, b: &str| {
            let mut args: Vec<&std::ffi::OsStr> = vec![
                input.as_os_str(),
                "-o".as_ref(),
                out(a).leak().as_os_str(),
                out(b).leak().as_os_str(),
                "--assume-linear".as_ref(),
            ];
            args.extend(extra.iter().map(std::ffi::OsStr::new));
            let o = leanbake(&args);
            assert_eq!(o.code, 0, "{}", o.stderr);
        };
        bake(&path, &[], "o1.dds", "o2.dds");
        bake(&copy, &["--decode-srgb"], "c1.dds", "c2.dds");
        let level0 = |a: &str, b: &str| {
            let (t1, t2) = (
                lean_format::read_texture(&out(a)).unwrap(),
                lean_format::read_texture(&out(b)).unwrap(),
            );
            lean_core::storage::StorageFormat::Rgba16F.decode_level(
                1.0,
                &t1.levels[0].2,
                &t2.levels[0].2,
            )
        };
        let (orig, fixed) = (level0("o1.dds", "o2.dds"), level0("c1.dds", "c2.dds"));
        let mean_error = orig
            .iter()
            .zip(&fixed)
            .map(|(a, b)| ((a.n[0] - b.n[0]).abs() + (a.n[1] - b.n[1]).abs()) as f64)
            .sum::<f64>()
            / orig.len() as f64;
        eprintln!("  --decode-srgb: mean |dN.xy| against the original {mean_error:.5}");
        assert!(mean_error < 0.01, "{}: {mean_error}", path.display());
        copies += 1;
    }
    assert!(
        real >= 8 && copies >= 6,
        "{real} real maps, {copies} copies"
    );
}

#[test]
fn height_maps_are_refused_and_converted_with_from_height() {
    let bump = shared("height_and_validation/r_bump_map.png");
    let (code, codes) = codes_of(&bump, &[]);
    assert_eq!(code, 1);
    assert!(has(&codes, "height-map"), "{codes:?}");
    let (code, _) = codes_of(&bump, &["--from-height", "--height-scale", "4"]);
    assert_eq!(code, 0);
    // Constant grey is not a normal map at all.
    let (code, codes) = codes_of(
        &shared("height_and_validation/gray.png"),
        &["--assume-linear"],
    );
    assert_eq!(code, 1);
    assert!(has(&codes, "not-a-normal-map"));
}

#[test]
fn from_height_matches_the_reference_normal_map_of_the_same_bump() {
    // usd-wg made r_normal_map.png from r_bump_map.png: the converted slopes must point the
    // same way (correlation of slope components well above 0).
    let (_, bump) = input::load(&shared("height_and_validation/r_bump_map.png")).unwrap();
    let ours = lean_core::height::normals_from_height(&bump, 4.0, EdgeMode::Clamp).unwrap();
    let (_, theirs_raw) = input::load(&shared("normal_maps/r_normal_map.png")).unwrap();
    let (theirs, _) = decode_normals(&theirs_raw, &DecodeOptions::default()).unwrap();
    for c in 0..2 {
        let a: Vec<f64> = ours.data().iter().map(|n| n[c] as f64).collect();
        let b: Vec<f64> = theirs.data().iter().map(|n| n[c] as f64).collect();
        let corr = correlation(&a, &b);
        assert!(corr > 0.8, "component {c}: correlation {corr}");
    }
}

fn correlation(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let cov: f64 = a.iter().zip(b).map(|(x, y)| (x - ma) * (y - mb)).sum();
    let va: f64 = a.iter().map(|x| (x - ma).powi(2)).sum();
    let vb: f64 = b.iter().map(|y| (y - mb).powi(2)).sum();
    cov / (va * vb).sqrt()
}

#[test]
fn grazing_and_non_finite_texels_are_repaired_and_reported() {
    let dir = tempfile::tempdir().unwrap();
    // EXR (signed normals) with NaN, Inf and a grazing normal among flat ones.
    let exr = dir.path().join("bad.exr");
    let (w, h) = (8usize, 8usize);
    let px = move |x: usize, y: usize| -> (f32, f32, f32) {
        match (x, y) {
            (0, 0) => (f32::NAN, 0.0, 1.0),
            (1, 0) => (0.0, f32::INFINITY, 1.0),
            (2, 0) => (0.999, 0.0, 0.01), // below z_min
            _ => (0.1, -0.1, 1.0),
        }
    };
    exr::prelude::write_rgb_file(&exr, w, h, px).unwrap();
    let (code, codes) = codes_of(&exr, &[]);
    assert_eq!(code, 0);
    assert!(has(&codes, "non-finite"), "{codes:?}");
    assert!(has(&codes, "grazing-clamped"), "{codes:?}");
    // No NaN reaches an output: every stored value is finite.
    let (a, b) = (dir.path().join("o1.exr"), dir.path().join("o2.exr"));
    assert_eq!(
        leanbake(&[exr.as_os_str(), "-o".as_ref(), a.as_os_str(), b.as_os_str()]).code,
        0
    );
    for t in [a, b] {
        let tex = lean_format::read_texture(&t).unwrap();
        for (_, _, bytes) in &tex.levels {
            for v in bytes.chunks_exact(2) {
                assert!(half::f16::from_le_bytes([v[0], v[1]]).is_finite());
            }
        }
    }
    // A clean map reports neither.
    let (_, codes) = codes_of(&shared("normal_maps/water_normals.png"), &[]);
    assert!(!has(&codes, "non-finite") && !has(&codes, "grazing-clamped"));
}

#[test]
fn deny_warnings_refuses_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a.dds"), dir.path().join("b.dds"));
    let input = shared("normal_maps/Ground054_1K-JPG_NormalGL.jpg");
    let out = leanbake(&[
        input.as_os_str(),
        "--deny-warnings".as_ref(),
        "-o".as_ref(),
        a.as_os_str(),
        b.as_os_str(),
    ]);
    assert_eq!(out.code, 1, "{}", out.stderr);
    assert!(
        out.stderr.contains("error[not-unit-length]"),
        "{}",
        out.stderr
    );
    assert!(!a.exists() && !b.exists());
    assert_no_temporaries(dir.path());
}

#[test]
fn the_real_upscaled_map_is_flagged_and_its_source_is_not() {
    // ntp_resize_512 is the 256^2 online map upscaled 2x by an image editor.
    let measure = |f: &str| {
        let (_, raw) = input::load(&shared(f)).unwrap();
        let (map, _) = decode_normals(&raw, &DecodeOptions::default()).unwrap();
        softness(map, raw.info.bit_depth)
    };
    let source = measure("height_and_validation/ntp_heightfield_normalmap_online.png");
    let upscaled = measure("height_and_validation/ntp_resize_512.png");
    assert!(!source.pre_softened(), "source {source:?}");
    assert!(upscaled.pre_softened(), "upscaled {upscaled:?}");
}

/// The library's findings name the option that answers them (`remedy` in `--json`); the
/// command line says it with its flags, on the finding and on the error it stops a bake with.
#[test]
fn remedies_are_said_with_flags_on_the_command_line_and_named_in_json() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a.dds"), dir.path().join("b.dds"));
    let bake = |input: &Path, extra: &[&str]| {
        let mut args: Vec<&std::ffi::OsStr> = vec![
            input.as_os_str(),
            "-o".as_ref(),
            a.as_os_str(),
            b.as_os_str(),
        ];
        args.extend(extra.iter().map(std::ffi::OsStr::new));
        leanbake(&args)
    };
    let dx = shared("normal_maps/r_normal_map_reversed_y.png");
    let out = bake(&dx, &["--assume-linear"]);
    assert!(
        out.stderr.contains("warning[y-convention]")
            && out.stderr.contains("; bake it with --y-down"),
        "{}",
        out.stderr
    );
    let out = bake(&dx, &["--assume-linear", "--json"]);
    let v: serde_json::Value = serde_json::from_str(&out.stdout).unwrap();
    let y = v["files"][0]["findings"]
        .as_array()
        .unwrap()
        .iter()
        .find(|f| f["code"] == "y-convention")
        .unwrap()
        .clone();
    assert_eq!(y["remedy"], "y-down");
    assert!(!y["message"].as_str().unwrap().contains("--"), "{y}");
    let gl = shared("normal_maps/r_normal_map.png");
    let out = bake(&gl, &["--assume-linear", "--y-down"]);
    assert!(
        out.stderr.contains("; bake it without --y-down"),
        "{}",
        out.stderr
    );
    // An error finding: the failure's message carries the remedy too.
    let grey = dir.path().join("bump.png");
    image::GrayImage::from_fn(32, 32, |x, y| image::Luma([((x * 7 + y * 3) % 256) as u8]))
        .save(&grey)
        .unwrap();
    let out = bake(&grey, &[]);
    assert_eq!(out.code, 1, "{}", out.stderr);
    assert!(
        out.stderr.contains("error[height-map]")
            && out.stderr.contains("bake it with --from-height"),
        "{}",
        out.stderr
    );
}
