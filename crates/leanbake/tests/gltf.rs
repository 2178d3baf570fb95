//! `leanbake gltf` on an asset made here (two materials sharing a normal texture, one with a
//! constant roughness, a clamped sampler, `normalTexture.scale`, `roughnessFactor`, and
//! fields and an extension the baker does not know), as `.gltf` and as `.glb`. The output is
//! read by readers nobody here wrote: the Khronos glTF validator and glTF-Transform (npm,
//! which `.ci/run` installs into `target/node`), ktx-parse for the KTX2 containers, and
//! Binomial's UASTC transcoder for the texels. The texels are held against the single-map
//! bake of the same inputs and against the scaled normals computed here in f64.

mod common;

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::Command;

use common::leanbake;
use serde_json::{Value, json};

const SIZE: u32 = 64;

fn node_module(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../target/node/node_modules")
        .join(rel)
}

/// The npm readers, or `None` after saying the test is skipped (a failure under CI).
fn readers() -> Option<(PathBuf, PathBuf, PathBuf)> {
    let found = (
        node_module("gltf-validator"),
        node_module(".bin/gltf-transform"),
    );
    let node = Command::new("node").arg("--version").output().is_ok();
    if let Some(ktx_parse) = common::ktx_parse()
        && node
        && found.0.exists()
        && found.1.exists()
    {
        return Some((found.0, found.1, ktx_parse));
    }
    let what = "node, gltf-validator, @gltf-transform/cli or ktx-parse is missing (.ci/run installs them into target/node)";
    if std::env::var_os("CI").is_some() {
        panic!("{what}");
    }
    eprintln!("SKIPPED: {what}");
    None
}

/// A normal map with bumps in both directions and a metallic-roughness map, `SIZE` square.
fn images(dir: &Path) -> (Vec<u8>, Vec<u8>) {
    let normal = image::RgbImage::from_fn(SIZE, SIZE, |x, y| {
        let (u, v) = (x as f64 / SIZE as f64, y as f64 / SIZE as f64);
        let (sx, sy) = (
            0.5 * (u * 12.0).sin() * (v * 5.0).cos(),
            0.4 * (v * 9.0).sin(),
        );
        let n = [-sx, -sy, 1.0];
        let l = (n[0] * n[0] + n[1] * n[1] + 1.0f64).sqrt();
        image::Rgb(n.map(|c| ((c / l * 0.5 + 0.5) * 255.0).round() as u8))
    });
    let mr = image::RgbImage::from_fn(SIZE, SIZE, |x, y| {
        image::Rgb([
            200,
            (60 + (x * 2 + y) % 150) as u8,
            if x < SIZE / 2 { 0 } else { 255 },
        ])
    });
    let png = |im: &image::RgbImage| {
        let mut out = std::io::Cursor::new(Vec::new());
        im.write_to(&mut out, image::ImageFormat::Png).unwrap();
        out.into_inner()
    };
    let (n, m) = (png(&normal), png(&mr));
    std::fs::write(dir.join("rock_n.png"), &n).unwrap();
    std::fs::write(dir.join("rock_mr.png"), &m).unwrap();
    (n, m)
}

/// One triangle with normals, UVs and tangents, and its index buffer.
fn mesh() -> Vec<u8> {
    let mut b = Vec::new();
    let floats: [&[f32]; 4] = [
        &[0., 0., 0., 1., 0., 0., 0., 1., 0.],
        &[0., 0., 1., 0., 0., 1., 0., 0., 1.],
        &[0., 0., 1., 0., 0., 1.],
        &[1., 0., 0., 1., 1., 0., 0., 1., 1., 0., 0., 1.],
    ];
    for f in floats.iter().flat_map(|a| a.iter()) {
        b.extend_from_slice(&f.to_le_bytes());
    }
    for i in [0u16, 1, 2, 0] {
        b.extend_from_slice(&i.to_le_bytes());
    }
    b
}

/// The asset's JSON: `images` as given (URIs or buffer views), three materials.
fn scene(images: Value, buffer: Value) -> Value {
    let view = |o: usize, l: usize, t: u32| json!({"buffer": 0, "byteOffset": o, "byteLength": l, "target": t});
    let primitive = |m: usize| json!({"attributes": {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2, "TANGENT": 3}, "indices": 4, "material": m});
    json!({
        "asset": {"version": "2.0", "generator": "leansss tests"},
        "extensionsUsed": ["EXT_leansss_unknown", "KHR_texture_transform"],
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0, "extras": {"keep": [1, 2, 3]}, "extensions": {"EXT_leansss_unknown": {"answer": 42}}}],
        "buffers": [buffer],
        "bufferViews": [view(0, 36, 34962), view(36, 36, 34962), view(72, 24, 34962), view(96, 48, 34962), view(144, 6, 34963)],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]},
            {"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC3"},
            {"bufferView": 2, "componentType": 5126, "count": 3, "type": "VEC2"},
            {"bufferView": 3, "componentType": 5126, "count": 3, "type": "VEC4"},
            {"bufferView": 4, "componentType": 5123, "count": 3, "type": "SCALAR"}
        ],
        "meshes": [{"primitives": [primitive(0), primitive(1), primitive(2)]}],
        "samplers": [{"wrapS": 33071, "wrapT": 33071, "magFilter": 9729}],
        "images": images,
        "textures": [{"source": 0, "sampler": 0}, {"source": 1}],
        "materials": [
            {"name": "rock", "normalTexture": {"index": 0, "scale": 0.8},
             "pbrMetallicRoughness": {"metallicRoughnessTexture": {"index": 1}, "metallicFactor": 0.5},
             "occlusionTexture": {"index": 1, "strength": 0.7}},
            {"name": "rock copy", "normalTexture": {"index": 0, "scale": 0.8},
             "pbrMetallicRoughness": {"metallicRoughnessTexture": {"index": 1}, "metallicFactor": 0.5}},
            {"name": "plain",
             "normalTexture": {"index": 0, "extensions": {"KHR_texture_transform": {"scale": [2, 2]}}},
             "pbrMetallicRoughness": {"roughnessFactor": 0.4}}
        ]
    })
}

/// `scene.gltf` with its files beside it in `dir`.
fn gltf_asset(dir: &Path) -> PathBuf {
    images(dir);
    let bin = mesh();
    std::fs::write(dir.join("scene.bin"), &bin).unwrap();
    let json = scene(
        json!([{"uri": "rock_n.png"}, {"uri": "rock_mr.png"}]),
        json!({"uri": "scene.bin", "byteLength": bin.len()}),
    );
    let path = dir.join("scene.gltf");
    std::fs::write(&path, serde_json::to_vec_pretty(&json).unwrap()).unwrap();
    path
}

/// `scene.glb`: the same asset, its images in the binary chunk.
fn glb_asset(dir: &Path) -> PathBuf {
    let (n, m) = images(dir);
    let mut bin = mesh();
    let mut views = Vec::new();
    for image in [&n, &m] {
        bin.resize(bin.len().next_multiple_of(4), 0);
        views.push(json!({"buffer": 0, "byteOffset": bin.len(), "byteLength": image.len()}));
        bin.extend_from_slice(image);
    }
    bin.resize(bin.len().next_multiple_of(4), 0);
    let mut json = scene(
        json!([{"bufferView": 5, "mimeType": "image/png"}, {"bufferView": 6, "mimeType": "image/png"}]),
        json!({"byteLength": bin.len()}),
    );
    json["bufferViews"].as_array_mut().unwrap().extend(views);
    let mut text = serde_json::to_vec(&json).unwrap();
    text.resize(text.len().next_multiple_of(4), b' ');
    let mut glb = Vec::new();
    let total = 12 + 8 + text.len() + 8 + bin.len();
    for w in [
        0x4654_6C67u32,
        2,
        total as u32,
        text.len() as u32,
        0x4E4F_534A,
    ] {
        glb.extend_from_slice(&w.to_le_bytes());
    }
    glb.extend_from_slice(&text);
    glb.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    glb.extend_from_slice(&0x004E_4942u32.to_le_bytes());
    glb.extend_from_slice(&bin);
    let path = dir.join("scene.glb");
    std::fs::write(&path, glb).unwrap();
    path
}

fn bake_gltf(asset: &Path, out: &Path, extra: &[&str]) -> Value {
    let mut args: Vec<&OsStr> = vec![OsStr::new("gltf"), asset.as_os_str()];
    args.extend([
        OsStr::new("--out-dir"),
        out.as_os_str(),
        OsStr::new("--json"),
    ]);
    args.extend(extra.iter().map(OsStr::new));
    let r = leanbake(&args);
    assert_eq!(r.code, 0, "{}", r.stderr);
    serde_json::from_str(&r.stdout).unwrap()
}

/// The Khronos validator's issues: no errors, and none but the ones an unknown extension's
/// images cause (the validator does not know `KHR_texture_basisu`) and unused objects.
fn assert_valid(validator: &Path, asset: &Path) {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/support/gltf_validate.cjs");
    let out = Command::new("node")
        .arg(script)
        .arg(validator)
        .arg(asset)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let issues: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(issues["numErrors"], 0, "{issues:#}");
    for m in issues["messages"].as_array().unwrap() {
        let code = m["code"].as_str().unwrap();
        assert!(
            [
                "UNSUPPORTED_EXTENSION",
                "VALUE_NOT_IN_LIST",
                "IMAGE_UNRECOGNIZED_FORMAT",
                "UNUSED_OBJECT"
            ]
            .contains(&code),
            "{m:#}"
        );
    }
}

/// glTF-Transform's `inspect` reads the asset and sees the KTX2 textures as UASTC.
fn assert_inspects(cli: &Path, asset: &Path) {
    let out = Command::new(cli)
        .args(["inspect", "--format", "csv"])
        .arg(asset)
        .env("NO_COLOR", "1")
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let uastc = text
        .lines()
        .filter(|l| l.contains("image/ktx2") && l.contains("UASTC"));
    assert_eq!(uastc.count(), 4, "{text}");
}

/// A KTX2 file's levels as RGBA8, decoded by Binomial's transcoder from the blocks
/// ktx-parse found, after checking what the container says.
fn decoded_levels(ktx_parse: &Path, file: &Path) -> Vec<(u32, u32, Vec<u8>)> {
    let parsed = common::parsed(ktx_parse, &[file.to_path_buf()]);
    let k = &parsed[0];
    // VK_FORMAT_UNDEFINED, typeSize 1, KHR_DF_MODEL_UASTC with 4x4 blocks and one 128-bit
    // sample of channel UASTC_RGB, linear: what KHR_texture_basisu asks of UASTC data.
    assert_eq!(k["vkFormat"], 0);
    assert_eq!(k["typeSize"], 1);
    assert_eq!(k["dfd"]["colorModel"], 166);
    assert_eq!(k["dfd"]["transferFunction"], 1);
    assert_eq!(k["dfd"]["texelBlockDimension"], json!([3, 3, 0, 0]));
    assert_eq!(k["dfd"]["samples"][0]["bitLength"], 127);
    assert_eq!(k["dfd"]["samples"][0]["channelType"], 0);
    let zstd = k["supercompressionScheme"] == 2;
    let (w0, h0) = (
        k["pixelWidth"].as_u64().unwrap() as u32,
        k["pixelHeight"].as_u64().unwrap() as u32,
    );
    let transcoder = basis_universal::LowLevelUastcTranscoder::new();
    k["levels"]
        .as_array()
        .unwrap()
        .iter()
        .enumerate()
        .map(|(i, l)| {
            let raw = common::unhex(l["data"].as_str().unwrap());
            let blocks = if zstd {
                zstd::decode_all(&raw[..]).unwrap()
            } else {
                raw
            };
            let (w, h) = ((w0 >> i).max(1), (h0 >> i).max(1));
            // Transcoded to BC7, as a desktop viewer does, and the BC7 blocks decoded by
            // bcdec (the transcoder's own RGBA32 path crashes in basis-universal 0.3.1).
            let (bx, by) = (w.div_ceil(4), h.div_ceil(4));
            let params = basis_universal::SliceParametersUastc {
                num_blocks_x: bx,
                num_blocks_y: by,
                has_alpha: false,
                original_width: w,
                original_height: h,
            };
            let bc7 = transcoder
                .transcode_slice(
                    &blocks,
                    params,
                    basis_universal::DecodeFlags::empty(),
                    basis_universal::TranscoderBlockFormat::BC7,
                )
                .unwrap();
            let mut rgba = vec![0u8; (w * h * 4) as usize];
            let mut texels = [0u8; 64];
            for (b, block) in bc7.chunks(16).enumerate() {
                bcdec_rs::bc7(block, &mut texels, 16);
                let (x0, y0) = ((b as u32 % bx) * 4, (b as u32 / bx) * 4);
                for (i, t) in texels.chunks(4).enumerate() {
                    let (x, y) = (x0 + i as u32 % 4, y0 + i as u32 / 4);
                    if x < w && y < h {
                        let at = ((y * w + x) * 4) as usize;
                        rgba[at..at + 4].copy_from_slice(t);
                    }
                }
            }
            (w, h, rgba)
        })
        .collect()
}

/// The single-map bake's levels as RGBA8 (its roughness texture's one channel in G, with
/// occlusion and metallic 255, as the asset's texture holds it).
fn reference_levels(input: &Path, dir: &Path, flags: &[&str]) -> [Vec<(u32, u32, Vec<u8>)>; 2] {
    let (a, b) = (dir.join("ref_n.dds"), dir.join("ref_r.dds"));
    let mut args: Vec<&str> = vec![
        "--layout",
        "roughness",
        "--format",
        "rgba8",
        "--wrap",
        "clamp",
    ];
    args.extend(flags);
    common::bake_ok(input, &[a.clone(), b.clone()], &args);
    [a, b].map(|p| {
        let t = lean_format::read_texture(&p).unwrap();
        t.levels
            .iter()
            .map(|(w, h, bytes)| {
                let rgba = match t.channels {
                    4 => bytes
                        .chunks(4)
                        .flat_map(|c| [c[0], c[1], c[2], 255])
                        .collect(),
                    _ => bytes.iter().flat_map(|&r| [255, r, 255, 255]).collect(),
                };
                (*w, *h, rgba)
            })
            .collect()
    })
}

/// Largest and mean |a - b| over RGB of every level (levels must match in number and size).
fn level_error(a: &[(u32, u32, Vec<u8>)], b: &[(u32, u32, Vec<u8>)]) -> (u8, f64) {
    assert_eq!(a.len(), b.len(), "level counts");
    let (mut max, mut sum, mut n) = (0u8, 0u64, 0u64);
    for ((wa, ha, ta), (wb, hb, tb)) in a.iter().zip(b) {
        assert_eq!((wa, ha), (wb, hb));
        for (pa, pb) in ta.chunks(4).zip(tb.chunks(4)) {
            for c in 0..3 {
                let d = pa[c].abs_diff(pb[c]);
                max = max.max(d);
                sum += d as u64;
                n += 1;
            }
        }
    }
    (max, sum as f64 / n as f64)
}

fn material<'a>(asset: &'a Value, name: &str) -> &'a Value {
    asset["materials"]
        .as_array()
        .unwrap()
        .iter()
        .find(|m| m["name"] == name)
        .unwrap()
}

/// The KTX2 image of a texture's `KHR_texture_basisu` source.
fn ktx2_of(asset: &Value, texture: &Value) -> Value {
    let t = &asset["textures"][texture["index"].as_u64().unwrap() as usize];
    asset["images"][t["extensions"]["KHR_texture_basisu"]["source"]
        .as_u64()
        .unwrap() as usize]
        .clone()
}

#[test]
fn a_gltf_asset_bakes_into_uastc_levels_that_independent_readers_take() {
    let Some((validator, transform, ktx_parse)) = readers() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let asset = gltf_asset(dir.path());
    let out = dir.path().join("baked");
    let report = bake_gltf(&asset, &out, &[]);
    let bakes = report["assets"][0]["report"]["bakes"].as_array().unwrap();
    // The two rock materials share one bake; the plain material's base differs.
    assert_eq!(bakes.len(), 2, "{report:#}");
    assert_eq!(bakes[0]["materials"].as_array().unwrap().len(), 2);

    let written = out.join("scene.gltf");
    assert_valid(&validator, &written);
    assert_inspects(&transform, &written);
    let baked: Value = serde_json::from_slice(&std::fs::read(&written).unwrap()).unwrap();
    let source: Value = serde_json::from_slice(&std::fs::read(&asset).unwrap()).unwrap();
    // What the baker does not know passes through; the mesh's bytes are copied as they were.
    assert_eq!(baked["nodes"], source["nodes"]);
    assert_eq!(baked["accessors"], source["accessors"]);
    assert!(
        baked["extensionsUsed"]
            .as_array()
            .unwrap()
            .contains(&json!("EXT_leansss_unknown"))
    );
    assert!(
        baked["extensionsUsed"]
            .as_array()
            .unwrap()
            .contains(&json!("KHR_texture_basisu"))
    );
    assert_eq!(std::fs::read(out.join("scene.bin")).unwrap(), mesh());

    let (rock, copy, plain) = (
        material(&baked, "rock"),
        material(&baked, "rock copy"),
        material(&baked, "plain"),
    );
    assert_eq!(rock["normalTexture"], copy["normalTexture"]);
    // The scale and the roughness factor are in the textures now; the metallic factor stays.
    assert!(rock["normalTexture"].get("scale").is_none());
    assert!(
        plain["pbrMetallicRoughness"]
            .get("roughnessFactor")
            .is_none()
    );
    assert_eq!(rock["pbrMetallicRoughness"]["metallicFactor"], 0.5);
    // The packed occlusion reads the new texture (its R, filtered with the rest), with its
    // strength; a new metallic-roughness texture is read where its normal texture is.
    assert_eq!(
        rock["occlusionTexture"]["index"],
        rock["pbrMetallicRoughness"]["metallicRoughnessTexture"]["index"]
    );
    assert_eq!(rock["occlusionTexture"]["strength"], 0.7);
    assert_eq!(
        plain["pbrMetallicRoughness"]["metallicRoughnessTexture"]["extensions"],
        json!({"KHR_texture_transform": {"scale": [2, 2]}})
    );
    // The baked textures keep the clamped sampler.
    let tex = &baked["textures"][rock["normalTexture"]["index"].as_u64().unwrap() as usize];
    assert_eq!(tex["sampler"], 0);

    let file = |t: &Value| out.join(ktx2_of(&baked, t)["uri"].as_str().unwrap());
    let rock_levels = [
        decoded_levels(&ktx_parse, &file(&rock["normalTexture"])),
        decoded_levels(
            &ktx_parse,
            &file(&rock["pbrMetallicRoughness"]["metallicRoughnessTexture"]),
        ),
    ];
    let plain_levels = [
        decoded_levels(&ktx_parse, &file(&plain["normalTexture"])),
        decoded_levels(
            &ktx_parse,
            &file(&plain["pbrMetallicRoughness"]["metallicRoughnessTexture"]),
        ),
    ];
    assert_eq!(rock_levels[0].len(), 7, "a full chain from 64x64");
    let n = dir.path().join("rock_n.png");
    let mr = dir.path().join("rock_mr.png");
    let rock_ref = reference_levels(
        &n,
        dir.path(),
        &["--normal-scale", "0.8", "--orm", mr.to_str().unwrap()],
    );
    let plain_ref = reference_levels(&n, dir.path(), &["--base-roughness", "0.4"]);
    // UASTC is lossy: every level within a few steps of the single-map bake's, on average
    // well under one.
    for (got, want) in rock_levels
        .iter()
        .chain(&plain_levels)
        .zip(rock_ref.iter().chain(&plain_ref))
    {
        let (max, mean) = level_error(got, want);
        eprintln!("UASTC against the single-map bake: max {max}, mean {mean:.3}");
        assert!(max <= 16 && mean <= 1.0, "max {max}, mean {mean}");
    }
    // The scale reached the normals: level 0 against normalize((2c - 1) * (0.8, 0.8, 1)) in f64,
    // closer than to the unscaled map.
    let input = image::open(&n).unwrap().into_rgb8();
    let (mut scaled_err, mut unscaled_err) = (0.0f64, 0.0f64);
    for (p, got) in input.pixels().zip(rock_levels[0][0].2.chunks(4)) {
        let c = p.0.map(|v| v as f64 / 255.0 * 2.0 - 1.0);
        for (s, err) in [(0.8, &mut scaled_err), (1.0, &mut unscaled_err)] {
            let v = [c[0] * s, c[1] * s, c[2]];
            let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            for k in 0..2 {
                *err += ((v[k] / l * 0.5 + 0.5) * 255.0 - got[k] as f64).abs();
            }
        }
    }
    assert!(
        scaled_err * 3.0 < unscaled_err,
        "{scaled_err} vs {unscaled_err}"
    );
}

#[test]
fn a_glb_asset_bakes_into_its_binary_chunk() {
    let Some((validator, transform, _)) = readers() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let asset = glb_asset(dir.path());
    let out = dir.path().join("baked");
    let report = bake_gltf(&asset, &out, &["--zstd", "5"]);
    assert_eq!(
        report["assets"][0]["report"]["bakes"]
            .as_array()
            .unwrap()
            .len(),
        2
    );
    let written = out.join("scene.glb");
    assert_valid(&validator, &written);
    assert_inspects(&transform, &written);
    // Nothing but the asset: the textures are in it.
    let names: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| !n.starts_with(".leanbake-lock"))
        .collect();
    assert_eq!(names, ["scene.glb"]);
}

#[test]
fn an_asset_bakes_to_the_same_bytes_on_any_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let asset = glb_asset(dir.path());
    let baked: Vec<Vec<u8>> = ["1", "3"]
        .iter()
        .map(|threads| {
            let out = dir.path().join(format!("baked{threads}"));
            bake_gltf(&asset, &out, &["--zstd", "5", "--threads", threads]);
            std::fs::read(out.join("scene.glb")).unwrap()
        })
        .collect();
    assert!(
        baked[0] == baked[1],
        "the asset depends on the thread count"
    );
}

/// A broken asset: what is broken, how, and what the error must say.
type Case = (
    &'static str,
    Box<dyn Fn(&mut Value)>,
    &'static [&'static str],
);

#[test]
fn a_bad_asset_names_the_material_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let asset = gltf_asset(dir.path());
    let source: Value = serde_json::from_slice(&std::fs::read(&asset).unwrap()).unwrap();
    let cases: [Case; 7] = [
        (
            "missing image",
            Box::new(|j| j["images"][0]["uri"] = json!("gone.png")),
            &["material 'rock' (0)", "normalTexture image 0"],
        ),
        (
            "data URI",
            Box::new(|j| j["images"][1]["uri"] = json!("data:image/png;base64,AAAA")),
            &[
                "material 'rock' (0)",
                "metallicRoughnessTexture",
                "data URI",
            ],
        ),
        (
            "no such texture",
            Box::new(|j| j["materials"][2]["normalTexture"]["index"] = json!(9)),
            &["material 'plain' (2)", "no texture 9"],
        ),
        (
            "transforms differ",
            Box::new(|j| {
                j["materials"][0]["normalTexture"]["extensions"] =
                    json!({"KHR_texture_transform": {"offset": [0.5, 0]}})
            }),
            &[
                "bad.gltf",
                "material 'rock' (0)",
                "different KHR_texture_transform",
            ],
        ),
        (
            "missing buffer",
            Box::new(|j| j["buffers"][0]["uri"] = json!("gone.bin")),
            &["bad.gltf", "buffer gone.bin", "no such file"],
        ),
        (
            "corrupt image",
            Box::new(|j| j["images"][1]["uri"] = json!("cut.png")),
            &[
                "bad.gltf",
                "material 'rock' (0)",
                "metallicRoughnessTexture image 1",
            ],
        ),
        (
            "not a normal map",
            Box::new(|j| j["images"][0]["uri"] = json!("grey.png")),
            &[
                "bad.gltf",
                "material 'rock' (0)",
                "normalTexture image 0",
                "height (bump) map",
            ],
        ),
    ];
    image::GrayImage::from_fn(SIZE, SIZE, |x, _| image::Luma([(x * 4) as u8]))
        .save(dir.path().join("grey.png"))
        .unwrap();
    let png = std::fs::read(dir.path().join("rock_mr.png")).unwrap();
    std::fs::write(dir.path().join("cut.png"), &png[..png.len() / 2]).unwrap();
    for (what, edit, says) in cases {
        let mut json = source.clone();
        edit(&mut json);
        let bad = dir.path().join("bad.gltf");
        std::fs::write(&bad, serde_json::to_vec(&json).unwrap()).unwrap();
        let out = dir.path().join(format!("out-{}", what.replace(' ', "-")));
        let r = leanbake(&[
            OsStr::new("gltf"),
            bad.as_os_str(),
            OsStr::new("--out-dir"),
            out.as_os_str(),
        ]);
        assert_eq!(r.code, 1, "{what}: {}", r.stderr);
        for s in says {
            assert!(r.stderr.contains(s), "{what}: {s:?} not in {}", r.stderr);
        }
        let left: Vec<_> = std::fs::read_dir(&out)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| !n.starts_with(".leanbake-lock"))
            .collect();
        assert!(left.is_empty(), "{what}: left {left:?}");
    }
}

#[test]
fn skip_unchanged_leaves_a_baked_asset_until_a_file_it_read_or_wrote_changes() {
    let dir = tempfile::tempdir().unwrap();
    let asset = gltf_asset(dir.path());
    let out = dir.path().join("baked");
    let skipped = |r: &Value| r["assets"][0]["report"]["skipped"].as_bool().unwrap();
    let first = bake_gltf(&asset, &out, &["--skip-unchanged"]);
    assert!(!skipped(&first));
    let written = out.join("scene.gltf");
    let before = std::fs::read(&written).unwrap();
    let again = bake_gltf(&asset, &out, &["--skip-unchanged"]);
    assert!(skipped(&again), "{again:#}");
    assert_eq!(
        first["assets"][0]["report"]["bake_id"],
        again["assets"][0]["report"]["bake_id"]
    );
    // Options that change the output re-bake.
    assert!(!skipped(&bake_gltf(
        &asset,
        &out,
        &["--skip-unchanged", "--zstd", "3"]
    )));
    assert!(!skipped(&bake_gltf(&asset, &out, &["--skip-unchanged"])));
    assert_eq!(
        std::fs::read(&written).unwrap(),
        before,
        "bakes are deterministic"
    );
    // A texture beside the asset edited since: re-baked.
    let baked: Value = serde_json::from_slice(&before).unwrap();
    let ktx2 = ktx2_of(&baked, &material(&baked, "plain")["normalTexture"]);
    let texture = out.join(ktx2["uri"].as_str().unwrap());
    let mut bytes = std::fs::read(&texture).unwrap();
    let last = bytes.len() - 1;
    bytes[last] ^= 0xFF;
    std::fs::write(&texture, &bytes).unwrap();
    assert!(!skipped(&bake_gltf(&asset, &out, &["--skip-unchanged"])));
    assert_ne!(std::fs::read(&texture).unwrap(), bytes);
    // An input the asset names edited since: re-baked.
    let mr = dir.path().join("rock_mr.png");
    image::RgbImage::from_pixel(SIZE, SIZE, image::Rgb([255, 90, 0]))
        .save(&mr)
        .unwrap();
    assert!(!skipped(&bake_gltf(&asset, &out, &["--skip-unchanged"])));
}

#[test]
fn the_depfile_names_every_file_an_asset_bake_read_and_is_checked_like_an_output() {
    let dir = tempfile::tempdir().unwrap();
    let asset = gltf_asset(dir.path());
    let out = dir.path().join("baked");
    let depfile = dir.path().join("scene.d");
    bake_gltf(&asset, &out, &["--depfile", depfile.to_str().unwrap()]);
    let text = std::fs::read_to_string(&depfile).unwrap();
    let (targets, read) = text.trim_end().split_once(": ").unwrap();
    assert_eq!(targets, out.join("scene.gltf").to_str().unwrap());
    let mut read: Vec<&str> = read.split(' ').collect();
    read.sort();
    let d = |n: &str| dir.path().join(n).to_string_lossy().into_owned();
    let mut want = [
        d("rock_mr.png"),
        d("rock_n.png"),
        d("scene.bin"),
        d("scene.gltf"),
    ];
    want.sort();
    assert_eq!(read, want);
    // The depfile may not be the asset, nor the output asset: usage errors, nothing made.
    let fresh = dir.path().join("fresh");
    for bad in [asset.clone(), fresh.join("scene.gltf")] {
        let r = leanbake(&[
            OsStr::new("gltf"),
            asset.as_os_str(),
            OsStr::new("--out-dir"),
            fresh.as_os_str(),
            OsStr::new("--depfile"),
            bad.as_os_str(),
        ]);
        assert_eq!(r.code, 2, "{}", r.stderr);
        assert!(!fresh.exists());
    }
    assert!(
        std::fs::read(&asset).unwrap().starts_with(b"{"),
        "the asset is intact"
    );
}

#[test]
fn a_smaller_metallic_roughness_texture_is_resampled_and_its_factor_applied() {
    let Some((_, _, ktx_parse)) = readers() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let asset = gltf_asset(dir.path());
    // A quarter-size base, roughness 200/255 and metallic 1 everywhere, times a factor of 0.5.
    image::RgbImage::from_pixel(SIZE / 2, SIZE / 2, image::Rgb([255, 200, 255]))
        .save(dir.path().join("rock_mr.png"))
        .unwrap();
    let mut json: Value = serde_json::from_slice(&std::fs::read(&asset).unwrap()).unwrap();
    json["materials"][0]["pbrMetallicRoughness"]["roughnessFactor"] = json!(0.5);
    std::fs::write(&asset, serde_json::to_vec(&json).unwrap()).unwrap();
    let out = dir.path().join("baked");
    let report = bake_gltf(&asset, &out, &[]);
    let notes = report["assets"][0]["report"]["notes"].to_string();
    assert!(notes.contains("32x32 and the normal map 64x64"), "{notes}");
    let baked: Value =
        serde_json::from_slice(&std::fs::read(out.join("scene.gltf")).unwrap()).unwrap();
    let rock = material(&baked, "rock");
    assert!(
        rock["pbrMetallicRoughness"]
            .get("roughnessFactor")
            .is_none()
    );
    let mr = ktx2_of(
        &baked,
        &rock["pbrMetallicRoughness"]["metallicRoughnessTexture"],
    );
    let levels = decoded_levels(&ktx_parse, &out.join(mr["uri"].as_str().unwrap()));
    let (w, h, texels) = &levels[0];
    assert_eq!((*w, *h), (SIZE, SIZE));
    // Level 0 holds the base itself: 200 * 0.5 = 100, metallic 255, within UASTC's error.
    let n = texels.len() as f64 / 4.0;
    let mean = |c: usize, v: f64| {
        texels
            .chunks(4)
            .map(|t| (t[c] as f64 - v).abs())
            .sum::<f64>()
            / n
    };
    assert!(mean(1, 100.0) < 2.0, "G off by {}", mean(1, 100.0));
    assert!(mean(2, 255.0) < 2.0, "B off by {}", mean(2, 255.0));
}

#[test]
fn concurrent_bakes_of_one_asset_take_turns_and_leave_it_whole() {
    let dir = tempfile::tempdir().unwrap();
    let asset = gltf_asset(dir.path());
    let out = dir.path().join("baked");
    let runs: Vec<_> = (0..3)
        .map(|_| {
            Command::new(env!("CARGO_BIN_EXE_leanbake"))
                .args(["gltf", "-q", "--out-dir"])
                .arg(&out)
                .arg(&asset)
                .spawn()
                .unwrap()
        })
        .collect();
    for mut r in runs {
        assert!(r.wait().unwrap().success());
    }
    // Whole: every file beside the asset holds what the asset recorded (what
    // --skip-unchanged checks), and no temporary is left.
    let again = bake_gltf(&asset, &out, &["--skip-unchanged"]);
    assert_eq!(again["assets"][0]["report"]["skipped"], true, "{again:#}");
    common::assert_no_temporaries(&out);
}

#[test]
fn a_clamped_texture_is_filtered_without_its_opposite_edge() {
    let Some((_, _, ktx_parse)) = readers() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let asset = gltf_asset(dir.path());
    // 60x60: levels 15 and 7 wide filter three texels at their edges; slopes that ramp across
    // x make the left and right edges as unlike as can be.
    let (w, h) = (60u32, 60u32);
    image::RgbImage::from_fn(w, h, |x, _| {
        let s = 1.6 * (x as f64 / (w - 1) as f64 - 0.5);
        let l = (s * s + 1.0).sqrt();
        image::Rgb(
            [
                (-s / l * 0.5 + 0.5) * 255.0,
                127.5,
                (1.0 / l * 0.5 + 0.5) * 255.0,
            ]
            .map(|c| c.round() as u8),
        )
    })
    .save(dir.path().join("rock_n.png"))
    .unwrap();
    let mut json: Value = serde_json::from_slice(&std::fs::read(&asset).unwrap()).unwrap();
    json["materials"] = json!([
        {"name": "clamped", "normalTexture": {"index": 0}},
        {"name": "wrapped", "normalTexture": {"index": 2}}
    ]);
    json["textures"]
        .as_array_mut()
        .unwrap()
        .push(json!({"source": 0}));
    std::fs::write(&asset, serde_json::to_vec(&json).unwrap()).unwrap();
    let out = dir.path().join("baked");
    let report = bake_gltf(&asset, &out, &[]);
    let bakes = &report["assets"][0]["report"]["bakes"];
    assert_eq!(bakes[0]["edge"], "clamp");
    assert_eq!(bakes[1]["edge"], "wrap");
    let baked: Value =
        serde_json::from_slice(&std::fs::read(out.join("scene.gltf")).unwrap()).unwrap();
    // No level's filter reads across an edge (the odd levels' three-texel footprints
    // included): each level's left edge keeps the left side's tilt (red well above 128) and its
    // right edge the right side's. A filter that wrapped would pull both towards 128.
    for name in ["clamped", "wrapped"] {
        let file = out.join(
            ktx2_of(&baked, &material(&baked, name)["normalTexture"])["uri"]
                .as_str()
                .unwrap(),
        );
        let got = decoded_levels(&ktx_parse, &file);
        assert_eq!(
            got.iter().map(|l| l.0).collect::<Vec<_>>(),
            [60, 30, 15, 7, 3, 1]
        );
        for (lw, _, texels) in &got[..5] {
            let row = &texels[..*lw as usize * 4];
            let (left, right) = (row[0], row[row.len() - 4]);
            assert!(
                left > 170 && right < 85,
                "{name}, {lw} wide: edges {left} and {right}"
            );
        }
    }
}
