//! Which bakes an asset needs: every material with a `normalTexture`, grouped by what
//! decides the baked textures (the normal image, its `scale`, the base roughness and the
//! sampler's edges), so that a texture shared between materials is baked once and a texture
//! used with two bases is baked twice.

use lean_core::mip::EdgeMode;
use lean_core::{Error, Result};
use serde_json::Value;

use super::asset::Asset;

/// glTF's sampler wrap modes (WebGL enums).
const REPEAT: u64 = 10497;

/// Where a bake's base roughness comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum Base {
    /// The material's `metallicRoughnessTexture` (its image), roughness in G times
    /// `roughnessFactor`.
    Texture { image: usize, factor: f32 },
    /// `roughnessFactor` alone (glTF's default 1).
    Constant(f32),
}

/// One bake: a normal image with what decides its textures, and the materials using it.
#[derive(Debug, Clone, PartialEq)]
pub struct Unit {
    pub normal_image: usize,
    /// `normalTexture.scale`.
    pub scale: f32,
    pub base: Base,
    pub edge: EdgeMode,
    /// The sampler of the normal texture, kept by the baked textures.
    pub sampler: Option<u64>,
    /// `normalTexture.texCoord`.
    pub tex_coord: u64,
    /// Indices of the materials that use it.
    pub materials: Vec<usize>,
}

/// A material's name as messages give it: `'name' (material 3)`, or `material 3`.
pub fn material_name(asset: &Asset, index: usize) -> String {
    match asset.array("materials")[index]
        .get("name")
        .and_then(Value::as_str)
    {
        Some(n) => format!("material '{n}' ({index})"),
        None => format!("material {index}"),
    }
}

/// The bakes `asset` needs, in the order of their first material; `notes` gets what a user
/// should know about choices made (mixed wrap modes, a texture baked twice).
pub fn plan(asset: &Asset, notes: &mut Vec<String>) -> Result<Vec<Unit>> {
    let mut units: Vec<Unit> = Vec::new();
    for (m, material) in asset.array("materials").iter().enumerate() {
        let Some(normal) = material.get("normalTexture") else {
            continue;
        };
        let name = material_name(asset, m);
        let what = format!("{name}: normalTexture");
        let (image, sampler) = texture_source(asset, normal, &what)?;
        let scale = normal.get("scale").and_then(Value::as_f64).unwrap_or(1.0) as f32;
        if !(scale.is_finite() && scale > 0.0) {
            return Err(invalid(
                asset,
                format!("{what}: scale {scale} must be positive"),
            ));
        }
        let tex_coord = normal.get("texCoord").and_then(Value::as_u64).unwrap_or(0);
        let pbr = material.get("pbrMetallicRoughness");
        let factor = pbr
            .and_then(|p| p.get("roughnessFactor"))
            .and_then(Value::as_f64)
            .unwrap_or(1.0) as f32;
        let base = match pbr.and_then(|p| p.get("metallicRoughnessTexture")) {
            Some(mr) => {
                let what = format!("{name}: metallicRoughnessTexture");
                let (image, _) = texture_source(asset, mr, &what)?;
                let coord = mr.get("texCoord").and_then(Value::as_u64).unwrap_or(0);
                if coord != tex_coord {
                    return Err(invalid(
                        asset,
                        format!(
                            "{what} uses TEXCOORD_{coord} and the normalTexture TEXCOORD_{tex_coord}: the roughness layout combines them texel by texel, so they must share one"
                        ),
                    ));
                }
                // The layout combines the two textures texel by texel: they must be read at
                // the same place.
                let transform = |t: &Value| t.pointer("/extensions/KHR_texture_transform").cloned();
                if transform(mr) != transform(normal) {
                    return Err(invalid(
                        asset,
                        format!(
                            "{what} and the normalTexture have different KHR_texture_transform: the roughness layout combines them texel by texel, so they must share one"
                        ),
                    ));
                }
                Base::Texture { image, factor }
            }
            None => Base::Constant(factor),
        };
        let edge = edge_mode(asset, sampler, &what, notes);
        let unit = Unit {
            normal_image: image,
            scale,
            base,
            edge,
            sampler,
            tex_coord,
            materials: vec![m],
        };
        match units.iter_mut().find(|u| same_bake(u, &unit)) {
            Some(u) => u.materials.push(m),
            None => units.push(unit),
        }
    }
    for (i, u) in units.iter().enumerate() {
        if let Some(first) = units[..i].iter().find(|o| o.normal_image == u.normal_image) {
            notes.push(format!(
                "image {} is baked more than once: {} and {} use it with a different scale, base roughness or sampler",
                u.normal_image,
                material_name(asset, first.materials[0]),
                material_name(asset, u.materials[0])
            ));
        }
    }
    Ok(units)
}

/// Two units that bake the same textures (the materials' own texture coordinates and
/// samplers may differ only where the textures would not).
fn same_bake(a: &Unit, b: &Unit) -> bool {
    a.normal_image == b.normal_image
        && a.scale.to_bits() == b.scale.to_bits()
        && a.base == b.base
        && a.edge == b.edge
        && a.sampler == b.sampler
        && a.tex_coord == b.tex_coord
}

/// The image and sampler of a texture reference (`{"index": t}`): the texture's PNG or JPEG
/// `source`.
fn texture_source(asset: &Asset, info: &Value, what: &str) -> Result<(usize, Option<u64>)> {
    let t = info
        .get("index")
        .and_then(Value::as_u64)
        .ok_or_else(|| invalid(asset, format!("{what} has no texture index")))?;
    let texture = asset
        .array("textures")
        .get(t as usize)
        .ok_or_else(|| invalid(asset, format!("{what}: there is no texture {t}")))?;
    let source = texture
        .get("source")
        .and_then(Value::as_u64)
        .ok_or_else(|| {
            Error::input(
                "unsupported-format",
                format!("{what}: texture {t} has no PNG or JPEG source (only extensions' images)"),
            )
            .with_path(&asset.path)
        })?;
    Ok((
        source as usize,
        texture.get("sampler").and_then(Value::as_u64),
    ))
}

/// The bake's edges from the sampler's: repeating both ways wraps; anything else clamps
/// (a mirrored edge repeats its last texel as a clamped one does, which is all a box filter
/// reads across an edge). Mixed modes are said.
fn edge_mode(asset: &Asset, sampler: Option<u64>, what: &str, notes: &mut Vec<String>) -> EdgeMode {
    let s = sampler.and_then(|s| asset.array("samplers").get(s as usize));
    let wrap = |k: &str| {
        s.and_then(|s| s.get(k))
            .and_then(Value::as_u64)
            .unwrap_or(REPEAT)
    };
    match (wrap("wrapS") == REPEAT, wrap("wrapT") == REPEAT) {
        (true, true) => EdgeMode::Wrap,
        (false, false) => EdgeMode::Clamp,
        _ => {
            notes.push(format!(
                "{what}: its sampler repeats along one axis only; the bake clamps both"
            ));
            EdgeMode::Clamp
        }
    }
}

fn invalid(asset: &Asset, message: String) -> Error {
    Error::input("corrupt", message).with_path(&asset.path)
}
