//! The new asset's JSON and files: the baked images added (files beside a `.gltf`, buffer
//! views of a `.glb`), textures that give them through `KHR_texture_basisu`, the materials
//! pointed at them, and a `.gltf`'s other files copied beside it.

use std::path::{Path, PathBuf};

use lean_core::{Error, Result};
use serde_json::{Value, json};

use super::asset::{self, Asset};
use crate::atomic::Staged;
use crate::identity::FileKey;

/// The extension the baked textures are given through.
pub(super) const BASISU: &str = "KHR_texture_basisu";

/// A file written beside the asset, with the SHA-256 of its bytes.
pub(super) type Written = (PathBuf, String);

/// Stage `dest` with `bytes`, recording it in `files`.
pub(super) fn stage_file(
    staged: &mut Staged,
    files: &mut Vec<Written>,
    dest: PathBuf,
    bytes: &[u8],
) -> Result<()> {
    staged.stage(&dest, |w| Ok(std::io::Write::write_all(w, bytes)?))?;
    files.push((dest, crate::bake::input_hash(bytes)));
    Ok(())
}

/// A file stem for a unit's textures: its normal image's name or URI stem, made unique.
pub(super) fn unique_stem(asset: &Asset, image: usize, taken: &mut Vec<String>) -> String {
    let entry = &asset.array("images")[image];
    let base = entry
        .get("uri")
        .and_then(Value::as_str)
        .and_then(|u| Path::new(u).file_stem()?.to_str().map(str::to_string))
        .or_else(|| {
            entry
                .get("name")
                .and_then(Value::as_str)
                .map(str::to_string)
        })
        .unwrap_or_else(|| format!("image{image}"));
    let clean: String = base
        .chars()
        .map(|c| {
            if c.is_alphanumeric() || "-_.".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    let mut stem = format!("{clean}.lean");
    let mut n = 2;
    while taken.contains(&stem) {
        stem = format!("{clean}-{n}.lean");
        n += 1;
    }
    taken.push(stem.clone());
    stem
}

/// Add an image holding `bytes`: a file beside a `.gltf` (staged), a buffer view of a
/// `.glb`'s binary chunk. Returns its index.
pub(super) fn image_entry(
    asset: &mut Asset,
    file: &str,
    mime: &str,
    bytes: &[u8],
    out_dir: &Path,
    staged: &mut Staged,
    files: &mut Vec<Written>,
) -> Result<usize> {
    let entry = if asset.glb {
        let bin = asset.bin.get_or_insert_with(Vec::new);
        bin.resize(bin.len().next_multiple_of(4), 0);
        let offset = bin.len();
        bin.extend_from_slice(bytes);
        let total = bin.len();
        let views = array_mut(&mut asset.json, "bufferViews");
        views.push(json!({"buffer": 0, "byteOffset": offset, "byteLength": bytes.len()}));
        let view = views.len() - 1;
        let buffers = array_mut(&mut asset.json, "buffers");
        if buffers.is_empty() {
            buffers.push(json!({}));
        }
        buffers[0]["byteLength"] = total.into();
        json!({"name": file, "bufferView": view, "mimeType": mime})
    } else {
        stage_file(staged, files, out_dir.join(file), bytes)?;
        json!({"uri": file, "mimeType": mime})
    };
    let images = array_mut(&mut asset.json, "images");
    images.push(entry);
    Ok(images.len() - 1)
}

/// How a report names an image: its URI, or `image N` in a `.glb`.
pub(super) fn image_label(asset: &Asset, image: usize) -> String {
    asset.array("images")[image]
        .get("uri")
        .and_then(Value::as_str)
        .map_or_else(|| format!("image {image}"), str::to_string)
}

/// A texture whose source is the PNG fallback and whose `KHR_texture_basisu` source is the
/// KTX2, with the original's sampler. Returns its index.
pub(super) fn add_texture(
    asset: &mut Asset,
    sampler: Option<u64>,
    png: usize,
    ktx2: usize,
) -> usize {
    let mut t = json!({"source": png, "extensions": {BASISU: {"source": ktx2}}});
    if let Some(s) = sampler {
        t["sampler"] = s.into();
    }
    let textures = array_mut(&mut asset.json, "textures");
    textures.push(t);
    textures.len() - 1
}

/// Point material `m` at the baked textures: the normal texture's scale and the roughness
/// factor are baked in (both 1 now); the metallic-roughness texture reads the normal's
/// texture coordinates (and, where it is new, its transform); an occlusion texture that read
/// the old metallic-roughness texture reads the new one. Other fields (the metallic factor,
/// the occlusion's strength) stay.
pub(super) fn point_material(
    asset: &mut Asset,
    m: usize,
    normal: usize,
    orm: usize,
    tex_coord: u64,
) {
    let material = &mut array_mut(&mut asset.json, "materials")[m];
    let transform = material
        .pointer("/normalTexture/extensions/KHR_texture_transform")
        .cloned();
    let old_mr = material
        .pointer("/pbrMetallicRoughness/metallicRoughnessTexture")
        .cloned();
    let n = &mut material["normalTexture"];
    n["index"] = normal.into();
    if let Some(o) = n.as_object_mut() {
        o.remove("scale");
    }
    let pbr = &mut material["pbrMetallicRoughness"];
    if !pbr.is_object() {
        *pbr = json!({});
    }
    let mr = &mut pbr["metallicRoughnessTexture"];
    if !mr.is_object() {
        // A new texture, read where the normal texture is (its transform too).
        *mr = json!({});
        if let Some(t) = &transform {
            mr["extensions"] = json!({"KHR_texture_transform": t});
        }
    }
    mr["index"] = orm.into();
    match tex_coord {
        0 => {
            mr.as_object_mut().map(|o| o.remove("texCoord"));
        }
        c => mr["texCoord"] = c.into(),
    }
    let new_mr = mr.clone();
    pbr.as_object_mut().map(|o| o.remove("roughnessFactor"));
    // An occlusion texture read from the old metallic-roughness texture, at the same place
    // (glTF's packed ORM), reads the new one: its R is the occlusion, filtered with the rest.
    let same_place = |a: &Value, b: &Value| {
        let coord = |t: &Value| t.get("texCoord").and_then(Value::as_u64).unwrap_or(0);
        let transform = |t: &Value| t.pointer("/extensions/KHR_texture_transform").cloned();
        coord(a) == coord(b) && transform(a) == transform(b)
    };
    if let (Some(old), Some(occlusion)) = (old_mr, material.get_mut("occlusionTexture"))
        && occlusion.get("index") == old.get("index")
        && same_place(occlusion, &old)
        && same_place(&old, &new_mr)
    {
        occlusion["index"] = orm.into();
    }
}

pub(super) fn declare_extension(asset: &mut Asset) {
    let used = array_mut(&mut asset.json, "extensionsUsed");
    if !used.iter().any(|e| e == BASISU) {
        used.push(BASISU.into());
    }
}

/// A `.gltf`'s buffers and images named by relative URIs, copied into `out_dir` under the
/// same URIs (staged with the rest), so that the new asset is whole where it is written.
pub(super) fn copy_resources(
    asset: &Asset,
    out_dir: &Path,
    staged: &mut Staged,
    files: &mut Vec<Written>,
) -> Result<()> {
    let written: Vec<PathBuf> = files.iter().map(|(p, _)| p.clone()).collect();
    let mut uris: Vec<(String, &'static str)> = Vec::new();
    for (kind, list) in [("buffer", "buffers"), ("image", "images")] {
        for entry in asset.array(list) {
            if let Some(uri) = entry.get("uri").and_then(Value::as_str)
                && !uri.starts_with("data:")
                && !written.contains(&out_dir.join(uri))
                && !uris.iter().any(|(u, _)| u == uri)
            {
                uris.push((uri.to_string(), kind));
            }
        }
    }
    for (uri, kind) in uris {
        let from = asset.resolve(&uri, &format!("{kind} {uri}"))?;
        let relative = Path::new(&uri);
        if relative.is_absolute()
            || relative
                .components()
                .any(|c| !matches!(c, std::path::Component::Normal(_)))
        {
            return Err(Error::input(
                "unsupported-format",
                format!(
                    "{kind} {uri} lies outside the asset's folder: the new asset could not name it"
                ),
            )
            .with_path(&asset.path));
        }
        let dest = out_dir.join(asset_path(&uri));
        if FileKey::of(&from).same(&FileKey::of(&dest)) {
            continue;
        }
        let bytes = lean_core::input::read_input(&from)
            .map_err(|e| asset.about(&format!("{kind} {uri}"), e))?;
        if let Some(parent) = dest.parent() {
            std::fs::create_dir_all(parent).map_err(|e| Error::Io(e).with_path(parent))?;
        }
        stage_file(staged, files, dest, &bytes)?;
    }
    Ok(())
}

/// A URI as a relative path (its escapes decoded).
pub(super) fn asset_path(uri: &str) -> PathBuf {
    PathBuf::from(asset::percent_decode(uri))
}

pub(super) fn array_mut<'a>(json: &'a mut Value, name: &str) -> &'a mut Vec<Value> {
    if !json[name].is_array() {
        json[name] = json!([]);
    }
    json[name].as_array_mut().expect("an array")
}
