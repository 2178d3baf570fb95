//! KTX2 outputs, read by an independent parser (the npm package `ktx-parse`, which `.ci/run`
//! installs into `target/node`) and by lean-format's reader: every layout and storage format,
//! with and without zstd supercompression. The Vulkan formats and the descriptor's values are
//! written out here from the Vulkan and Khronos Data Format specifications; the level data
//! must equal the DDS bake's, level for level (zstd levels inflated here with the `zstd`
//! crate).

mod common;

use std::ffi::OsStr;
use std::path::{Path, PathBuf};

use common::{bake_ok, ktx_parse, leanbake, parsed, unhex};
use serde_json::Value;

/// The Vulkan format of a texel type (VkFormat enumerants of the Vulkan specification).
fn vk_format(texel: &str) -> u64 {
    match texel {
        "r8" => 9,        // VK_FORMAT_R8_UNORM
        "rgba8" => 37,    // VK_FORMAT_R8G8B8A8_UNORM
        "r16" => 70,      // VK_FORMAT_R16_UNORM
        "r16f" => 76,     // VK_FORMAT_R16_SFLOAT
        "rgba16" => 91,   // VK_FORMAT_R16G16B16A16_UNORM
        "rgba16f" => 97,  // VK_FORMAT_R16G16B16A16_SFLOAT
        "r32f" => 100,    // VK_FORMAT_R32_SFLOAT
        "rgba32f" => 109, // VK_FORMAT_R32G32B32A32_SFLOAT
        other => panic!("no texel type {other}"),
    }
}

/// A small map with odd sizes and slopes a unorm scale can hold.
fn input(dir: &Path) -> PathBuf {
    let path = dir.join("in.png");
    let (w, h) = (37u32, 20u32);
    image::ImageBuffer::<image::Rgb<u8>, _>::from_fn(w, h, |x, y| {
        image::Rgb([
            (128 + (x * 7 % 60)) as u8 - 30,
            (128 + (y * 11 % 50)) as u8 - 25,
            230,
        ])
    })
    .save(&path)
    .unwrap();
    path
}

/// [`ktx_parse`], or `None` after saying the test is skipped (a failure under CI).
fn require_ktx_parse() -> Option<PathBuf> {
    let parser = ktx_parse();
    if parser.is_none() {
        if std::env::var_os("CI").is_some() {
            panic!("node or ktx-parse is missing (.ci/run installs ktx-parse into target/node)");
        }
        eprintln!(
            "SKIPPED: node or ktx-parse is missing (npm install --prefix target/node ktx-parse@2.0.0)"
        );
    }
    parser
}

#[test]
fn every_layout_and_format_parses_independently_and_holds_the_dds_levels() {
    let Some(parser) = require_ktx_parse() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let input = input(d);
    const ALL_FORMATS: &[&str] = &["rgba8", "rgba16", "rgba16f", "rgba32f"];
    type Case<'a> = (&'a str, &'a [&'a str], &'a [&'a str], &'a [&'a str]);
    let layouts: [Case; 3] = [
        ("lean", &[], &["lean1", "lean2"], ALL_FORMATS),
        (
            "roughness",
            &["--layout", "roughness", "--base-roughness", "0.3"],
            &["normal", "roughness"],
            ALL_FORMATS,
        ),
        // CLEAN is float only (docs/FORMATS.md).
        (
            "clean",
            &["--layout", "clean"],
            &["clean"],
            &["rgba16f", "rgba32f"],
        ),
    ];
    let mut files = Vec::new();
    let mut cases = Vec::new();
    for (layout, flags, roles, formats) in layouts {
        for &format in formats {
            let name = |role: &str, ext: &str| d.join(format!("{layout}_{format}_{role}.{ext}"));
            let mut f: Vec<&str> = flags.to_vec();
            f.extend(["--format", format]);
            let dds: Vec<PathBuf> = roles.iter().map(|r| name(r, "dds")).collect();
            bake_ok(&input, &dds, &f);
            for zstd in [None, Some("3")] {
                let tag = if zstd.is_some() { "z" } else { "" };
                let ktx: Vec<PathBuf> = roles
                    .iter()
                    .map(|r| name(&format!("{r}{tag}"), "ktx2"))
                    .collect();
                let mut f = f.clone();
                if let Some(level) = zstd {
                    f.extend(["--zstd", level]);
                }
                bake_ok(&input, &ktx, &f);
                let v = leanbake(&[OsStr::new("verify"), ktx[0].as_os_str()]);
                assert_eq!(v.code, 0, "{}", v.stderr);
                for i in 0..roles.len() {
                    files.push(ktx[i].clone());
                    cases.push((
                        layout,
                        format,
                        roles[i],
                        zstd.is_some(),
                        dds[i].clone(),
                        ktx[i].clone(),
                    ));
                }
            }
        }
    }
    let parsed = parsed(&parser, &files);
    assert_eq!(parsed.len(), cases.len());
    for (p, (layout, format, role, zstd, dds, ktx)) in parsed.iter().zip(&cases) {
        let what = format!("{}", ktx.display());
        let one_channel = *role == "roughness";
        let texel = match (one_channel, *format) {
            (true, "rgba8") => "r8",
            (true, "rgba16") => "r16",
            (true, "rgba16f") => "r16f",
            (true, _) => "r32f",
            (false, f) => f,
        };
        let channel_bytes: u64 = match *format {
            "rgba8" => 1,
            "rgba32f" => 4,
            _ => 2,
        };
        let channels = if one_channel { 1 } else { 4 };
        assert_eq!(p["vkFormat"], vk_format(texel), "{what}");
        assert_eq!(p["typeSize"], channel_bytes, "{what}");
        assert_eq!(
            (p["pixelWidth"].as_u64(), p["pixelHeight"].as_u64()),
            (Some(37), Some(20))
        );
        assert_eq!(
            (
                p["pixelDepth"].as_u64(),
                p["layerCount"].as_u64(),
                p["faceCount"].as_u64()
            ),
            (Some(0), Some(0), Some(1))
        );
        assert_eq!(
            p["supercompressionScheme"],
            if *zstd { 2 } else { 0 },
            "{what}"
        );
        // The basic descriptor: RGBSDA, BT.709, linear; one sample a channel.
        let dfd = &p["dfd"];
        assert_eq!(
            (
                dfd["colorModel"].as_u64(),
                dfd["colorPrimaries"].as_u64(),
                dfd["transferFunction"].as_u64()
            ),
            (Some(1), Some(1), Some(1)),
            "{what}"
        );
        let plane0 = if *zstd { 0 } else { channel_bytes * channels };
        assert_eq!(
            dfd["bytesPlane"][0], plane0,
            "{what}: unsized when supercompressed"
        );
        let samples = dfd["samples"].as_array().unwrap();
        assert_eq!(samples.len() as u64, channels);
        let float = format.ends_with('f');
        for (c, s) in samples.iter().enumerate() {
            let id = if c == 3 { 15 } else { c as u64 };
            let qualifiers = if float { 0xC0 } else { 0 };
            assert_eq!(s["channelType"], id | qualifiers, "{what} sample {c}");
            assert_eq!(s["bitOffset"], c as u64 * channel_bytes * 8);
            assert_eq!(s["bitLength"], channel_bytes * 8 - 1);
            let (lo, hi) = if float {
                (0xBF80_0000u64, 0x3F80_0000u64)
            } else {
                (0, (1u64 << (channel_bytes * 8)) - 1)
            };
            assert_eq!(
                (s["lower"].as_u64(), s["upper"].as_u64()),
                (Some(lo), Some(hi)),
                "{what}"
            );
        }
        // The sidecar's essentials and the bake id.
        let kv = &p["keyValue"];
        let side: Value = serde_json::from_str(
            &std::fs::read_to_string(lean_format::sidecar::path_for(&{
                let first = match *layout {
                    "lean" => "lean1",
                    "clean" => "clean",
                    _ => "normal",
                };
                let tag = if *zstd { "z" } else { "" };
                ktx.with_file_name(format!("{layout}_{format}_{first}{tag}.ktx2"))
            }))
            .unwrap(),
        )
        .unwrap();
        let id = side["bake_id"].as_str().unwrap();
        assert_eq!(kv["leanbake.bakeId"], id, "{what}");
        assert_eq!(kv["leanbake.layout"], *layout);
        assert_eq!(kv["leanbake.role"], *role);
        assert_eq!(kv["KTXorientation"], "rd");
        assert!(kv["KTXwriter"].as_str().unwrap().starts_with("leanbake "));
        // Level for level, the DDS bake's bytes.
        let want = lean_format::read_texture(dds).unwrap();
        let levels = p["levels"].as_array().unwrap();
        assert_eq!(levels.len(), want.levels.len(), "{what}: a full chain");
        for (k, (l, (_, _, bytes))) in levels.iter().zip(&want.levels).enumerate() {
            let stored = unhex(l["data"].as_str().unwrap());
            let data = if *zstd {
                zstd::bulk::decompress(&stored, bytes.len()).unwrap()
            } else {
                stored
            };
            assert_eq!(&data, bytes, "{what} level {k}");
            assert_eq!(l["uncompressedByteLength"], bytes.len() as u64);
        }
        // Smallest level first in the file, each on a multiple of lcm(texel size, 4) unless
        // supercompressed (KTX2 section 3.9).
        let offsets: Vec<u64> = levels
            .iter()
            .map(|l| l["byteOffset"].as_u64().unwrap())
            .collect();
        assert!(
            offsets.windows(2).all(|o| o[1] < o[0]),
            "{what}: {offsets:?}"
        );
        if !*zstd {
            let texel = channel_bytes * channels;
            let align = if texel.is_multiple_of(4) { texel } else { 4 };
            assert!(
                offsets.iter().all(|o| o % align == 0),
                "{what}: {offsets:?}"
            );
        }
        // And lean-format's own reader agrees.
        let back = lean_format::read_texture(ktx).unwrap();
        assert_eq!(back.levels, want.levels, "{what}");
        assert_eq!((back.format, back.channels), (want.format, want.channels));
    }
}

#[test]
fn block_compressed_textures_parse_independently_and_hold_the_dds_blocks() {
    let Some(parser) = require_ktx_parse() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let input = input(d);
    let flags = [
        "--layout",
        "roughness",
        "--base-roughness",
        "0.3",
        "--format",
        "bc",
    ];
    let dds = [d.join("n.dds"), d.join("r.dds")];
    bake_ok(&input, &dds, &flags);
    let mut cases = Vec::new();
    for zstd in [None, Some("5")] {
        let tag = if zstd.is_some() { "z" } else { "" };
        let ktx = [
            d.join(format!("n{tag}.ktx2")),
            d.join(format!("r{tag}.ktx2")),
        ];
        let mut f = flags.to_vec();
        f.extend(zstd.iter().flat_map(|l| ["--zstd", l]));
        bake_ok(&input, &ktx, &f);
        // BC5 (VK_FORMAT_BC5_UNORM_BLOCK 141, KHR_DF_MODEL_BC5 132, two 64-bit samples) for
        // the normal, BC4 (139, 131, one) for the roughness.
        cases.push((
            ktx[0].clone(),
            dds[0].clone(),
            zstd.is_some(),
            141,
            132,
            16u64,
        ));
        cases.push((
            ktx[1].clone(),
            dds[1].clone(),
            zstd.is_some(),
            139,
            131,
            8u64,
        ));
    }
    // BC7 (VK_FORMAT_BC7_UNORM_BLOCK 145, KHR_DF_MODEL_BC7 134, one 128-bit sample) for an
    // ORM texture.
    let orm = d.join("orm.png");
    image::RgbImage::from_fn(37, 20, |x, y| {
        image::Rgb([200, (60 + 4 * y) as u8, (x * 6) as u8])
    })
    .save(&orm)
    .unwrap();
    let orm_flags = [
        "--layout",
        "roughness",
        "--orm",
        orm.to_str().unwrap(),
        "--format",
        "bc",
    ];
    let orm_dds = [d.join("on.dds"), d.join("orm.dds")];
    bake_ok(&input, &orm_dds, &orm_flags);
    let orm_ktx = [d.join("on.ktx2"), d.join("orm.ktx2")];
    bake_ok(&input, &orm_ktx, &orm_flags);
    cases.push((
        orm_ktx[1].clone(),
        orm_dds[1].clone(),
        false,
        145,
        134,
        16u64,
    ));
    // BC6H (VK_FORMAT_BC6H_UFLOAT_BLOCK 143, KHR_DF_MODEL_BC6H 133, one 128-bit sample, its
    // channel qualified FLOAT) for the clean texture, with the slope offset as a key.
    let clean_dds = d.join("clean.dds");
    bake_ok(
        &input,
        std::slice::from_ref(&clean_dds),
        &["--layout", "clean", "--format", "bc"],
    );
    let clean_ktx = d.join("clean.ktx2");
    bake_ok(
        &input,
        std::slice::from_ref(&clean_ktx),
        &["--layout", "clean", "--format", "bc"],
    );
    cases.push((clean_ktx.clone(), clean_dds, false, 143, 133, 16u64));
    let files: Vec<PathBuf> = cases.iter().map(|c| c.0.clone()).collect();
    let parsed = parsed(&parser, &files);
    for (p, (ktx, dds, zstd, vk, model, block)) in parsed.iter().zip(&cases) {
        let what = format!("{}", ktx.display());
        assert_eq!(p["vkFormat"], *vk, "{what}");
        assert_eq!(p["typeSize"], 1, "{what}: 1 for block-compressed formats");
        let dfd = &p["dfd"];
        assert_eq!(dfd["colorModel"], *model, "{what}");
        assert_eq!(dfd["texelBlockDimension"], serde_json::json!([3, 3, 0, 0]));
        let plane0 = if *zstd { 0 } else { *block };
        assert_eq!(dfd["bytesPlane"][0], plane0, "{what}");
        let samples = dfd["samples"].as_array().unwrap();
        // BC4/BC5: a 64-bit sample per channel; BC6H and BC7: one 128-bit sample, channel 0.
        let (count, length) = if *model >= 133 {
            (1, 127)
        } else {
            (block / 8, 63)
        };
        // Unsigned normalised: lower 0, upper all ones; BC6H's floats: FLOAT (0x80), 0.0
        // and 1.0.
        let (qualifiers, lower, upper) = if *model == 133 {
            (0x80, 0, 1.0f32.to_bits() as u64)
        } else {
            (0, 0, u32::MAX as u64)
        };
        assert_eq!(samples.len() as u64, count, "{what}: samples");
        for (c, s) in samples.iter().enumerate() {
            assert_eq!(
                (
                    s["bitOffset"].as_u64(),
                    s["bitLength"].as_u64(),
                    s["channelType"].as_u64()
                ),
                (
                    Some(64 * c as u64),
                    Some(length),
                    Some(c as u64 | qualifiers)
                ),
                "{what} sample {c}"
            );
            assert_eq!(
                (s["lower"].as_u64(), s["upper"].as_u64()),
                (Some(lower), Some(upper)),
                "{what} sample {c}"
            );
        }
        let want = lean_format::read_texture(dds).unwrap();
        let levels = p["levels"].as_array().unwrap();
        assert_eq!(levels.len(), want.levels.len(), "{what}: a full chain");
        for (k, (l, (w, h, bytes))) in levels.iter().zip(&want.levels).enumerate() {
            // Whole blocks: a 37x20 level 0 is 10x5 blocks, a 1x1 level one block.
            let size = (w.div_ceil(4) * h.div_ceil(4)) as u64 * block;
            assert_eq!(bytes.len() as u64, size, "{what} level {k}");
            let stored = unhex(l["data"].as_str().unwrap());
            let data = if *zstd {
                zstd::bulk::decompress(&stored, bytes.len()).unwrap()
            } else {
                stored
            };
            assert_eq!(&data, bytes, "{what} level {k}");
            if !*zstd {
                assert_eq!(l["byteOffset"].as_u64().unwrap() % block, 0, "{what}");
            }
        }
        let back = lean_format::read_texture(ktx).unwrap();
        assert_eq!((back.block, &back.levels), (want.block, &want.levels));
    }
    // The clean file's keys carry the offset its sidecar records.
    let clean = parsed.last().unwrap();
    let side =
        lean_format::sidecar::Sidecar::read(&lean_format::sidecar::path_for(&clean_ktx)).unwrap();
    let key = |k: &str| {
        clean["keyValue"][k]
            .as_str()
            .unwrap()
            .parse::<f64>()
            .unwrap()
    };
    assert_eq!(key("leanbake.slopeOffset"), side.slope_offset.unwrap());
    assert_eq!(key("leanbake.momentOffset"), side.moment_offset.unwrap());
}

#[test]
fn zstd_is_refused_without_a_ktx2_output_and_out_of_range() {
    let dir = tempfile::tempdir().unwrap();
    let input = input(dir.path());
    let (a, b) = (dir.path().join("a.dds"), dir.path().join("b.dds"));
    for (level, says) in [
        ("3", "--zstd applies to .ktx2 outputs only"),
        ("0", "--zstd 0 is not a zstd level"),
    ] {
        let out = leanbake(&[
            input.as_os_str(),
            OsStr::new("--zstd"),
            OsStr::new(level),
            OsStr::new("-o"),
            a.as_os_str(),
            b.as_os_str(),
        ]);
        assert_eq!(out.code, 2, "{}", out.stderr);
        assert!(out.stderr.contains(says), "{}", out.stderr);
    }
    // Batch mode takes the container by name.
    let out_dir = dir.path().join("baked");
    let out = leanbake(&[
        input.as_os_str(),
        OsStr::new("--out-dir"),
        out_dir.as_os_str(),
        OsStr::new("--ext"),
        OsStr::new("ktx2"),
    ]);
    assert_eq!(out.code, 0, "{}", out.stderr);
    assert!(out_dir.join("in.lean1.ktx2").exists() && out_dir.join("in.lean2.ktx2").exists());
}
