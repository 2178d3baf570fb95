//! One texture bake of an asset: its images put in a scratch folder, baked there by the
//! roughness layout into RGBA8 KTX2, read back and encoded as UASTC KTX2 (every level as
//! baked) and a PNG of level 0.

use std::path::Path;

use lean_core::layout::Layout;
use lean_core::mip::Precision;
use lean_core::normal::DecodeOptions;
use lean_core::storage::{StorageFormat, TextureFormat};
use lean_core::validate::Severity;
use lean_core::{Error, Result};
use lean_format::bake_id::BakeId;
use lean_format::ktx2::{Ktx2Options, UastcChannels};

use super::GltfOptions;
use super::asset::Asset;
use super::plan::{Base, Unit, material_name};
use crate::bake::{self, BakeOptions, Outputs, RoughnessBase};

/// One baked texture as it goes into the asset: UASTC KTX2 and level 0 as PNG.
pub(super) struct Encoded {
    pub(super) ktx2: Vec<u8>,
    pub(super) png: Vec<u8>,
}

/// A unit's two textures, with what the report says of the bake.
pub(super) struct Baked {
    pub(super) normal: Encoded,
    pub(super) orm: Encoded,
    pub(super) width: u32,
    pub(super) height: u32,
    pub(super) levels: u32,
    pub(super) id: BakeId,
}

/// Bake one unit: its images put in `scratch`, baked there by the roughness layout into
/// RGBA8 KTX2, read back and encoded.
pub(super) fn bake_unit(
    asset: &Asset,
    unit: &Unit,
    i: usize,
    scratch: &Path,
    opts: &GltfOptions,
    notes: &mut Vec<String>,
) -> Result<Baked> {
    let who = material_name(asset, unit.materials[0]);
    let what = format!("{who}: normalTexture image {}", unit.normal_image);
    let (bytes, ext) = asset.image_bytes(unit.normal_image, &what)?;
    let normal_in = scratch.join(format!("{i}.normal-in.{ext}"));
    write(&normal_in, &bytes)?;
    let roughness = match unit.base {
        Base::Constant(r) => RoughnessBase::Constant(r),
        Base::Texture { image, factor } => {
            let what = format!("{who}: metallicRoughnessTexture image {image}");
            let (base, ext) = asset.image_bytes(image, &what)?;
            let path = scratch.join(format!("{i}.orm-in.{ext}"));
            let size = |b: &[u8], p: &Path| {
                lean_core::input::dimensions(b, p)
                    .map(|d| (d.width, d.height))
                    .ok()
            };
            let (normal_size, base_size) = (size(&bytes, &normal_in), size(&base, &path));
            // The layout combines the two texel by texel: a base of another size is resampled
            // to the normal map's (an unreadable one is left to the bake to report).
            let resize = normal_size.filter(|n| base_size.is_some_and(|b| b != *n));
            if let (Some((w, h)), Some((bw, bh))) = (resize, base_size) {
                notes.push(format!(
                    "{what} is {bw}x{bh} and the normal map {w}x{h}: it is resampled (bilinear) to the normal map's size"
                ));
            }
            if factor == 1.0 && resize.is_none() {
                write(&path, &base)?;
                RoughnessBase::Orm(path)
            } else {
                let path = path.with_extension("png");
                prepared_base(&base, &path, factor, resize).map_err(|e| asset.about(&what, e))?;
                RoughnessBase::Orm(path)
            }
        }
    };
    let constant = matches!(roughness, RoughnessBase::Constant(_));
    let bake_opts = BakeOptions {
        layout: Layout::Roughness,
        roughness: Some(roughness.clone()),
        decode: DecodeOptions {
            xy_scale: unit.scale,
            ..DecodeOptions::default()
        },
        edge: unit.edge,
        format: TextureFormat::Plain(StorageFormat::Rgba8Unorm),
        precision: Precision::F64,
        memory_budget: opts.memory_budget,
        deny_warnings: opts.deny_warnings,
        ..BakeOptions::default()
    };
    let outs = Outputs::pair(
        scratch.join(format!("{i}.normal.ktx2")),
        scratch.join(format!("{i}.orm.ktx2")),
    );
    let report = bake::bake_file(&normal_in, &outs, &bake_opts).map_err(|f| {
        let on_base = f.error.path().is_some_and(|p| Some(p) == roughness.file());
        let what = match unit.base {
            Base::Texture { image, .. } if on_base => {
                format!("{who}: metallicRoughnessTexture image {image}")
            }
            _ => what.clone(),
        };
        asset.about(&what, f.error)
    })?;
    for f in report
        .findings
        .iter()
        .filter(|f| f.severity >= Severity::Warning)
    {
        notes.push(format!("{what}: warning[{}]: {}", f.code, f.message));
    }
    let normal = lean_format::read_texture(&outs.textures()[0])?;
    let orm = lean_format::read_texture(&outs.textures()[1])?;
    let id = normal
        .bake_id
        .ok_or_else(|| Error::Unsupported("a bake without an id".into()))?;
    let normal_levels = rgba_levels(&normal, |t| [t[0], t[1], t[2], 255]);
    let orm_levels = if constant {
        // The one-channel roughness: occlusion and metallic 1, so that the material's
        // metallicFactor is what it was.
        rgba_levels(&orm, |t| [255, t[0], 255, 255])
    } else {
        rgba_levels(&orm, |t| [t[0], t[1], t[2], 255])
    };
    let ktx2 = Ktx2Options {
        zstd: opts.zstd,
        metadata: vec![("leanbake.layout".into(), "roughness".into())],
        writer: bake::generator(),
    };
    let encode = |levels: &[(u32, u32, Vec<u8>)], role: &str| -> Result<Encoded> {
        let borrowed: Vec<(u32, u32, &[u8])> =
            levels.iter().map(|(w, h, t)| (*w, *h, &t[..])).collect();
        let mut options = ktx2.clone();
        options.metadata.push(("leanbake.role".into(), role.into()));
        let mut bytes = Vec::new();
        lean_format::ktx2::write_uastc(&borrowed, UastcChannels::Rgb, &id, &options, &mut bytes)
            .map_err(|e| asset.about(&what, e))?;
        Ok(Encoded {
            ktx2: bytes,
            png: png_rgb(&levels[0]),
        })
    };
    Ok(Baked {
        normal: encode(&normal_levels, "normal")?,
        orm: encode(&orm_levels, "orm")?,
        width: report.width,
        height: report.height,
        levels: report.levels,
        id,
    })
}

pub(super) fn write(path: &Path, bytes: &[u8]) -> Result<()> {
    std::fs::write(path, bytes).map_err(|e| Error::Io(e).with_path(path))
}

/// An ORM image resampled to `size` (bilinear) where given, its G multiplied by `factor`
/// (glTF's roughness is `G * roughnessFactor`; the bake takes G alone), as a 16-bit PNG.
pub(super) fn prepared_base(
    bytes: &[u8],
    path: &Path,
    factor: f32,
    size: Option<(u32, u32)>,
) -> Result<()> {
    let image = image::load_from_memory(bytes)
        .map_err(|e| Error::input("corrupt", format!("the image does not decode: {e}")))?;
    let mut rgb = image.into_rgb16();
    if let Some((w, h)) = size {
        rgb = image::imageops::resize(&rgb, w, h, image::imageops::FilterType::Triangle);
    }
    for p in rgb.pixels_mut() {
        p.0[1] = (p.0[1] as f32 * factor.clamp(0.0, 1.0)).round() as u16;
    }
    rgb.save_with_format(path, image::ImageFormat::Png)
        .map_err(|e| Error::Unsupported(format!("PNG: {e}")).with_path(path))
}

/// A texture's levels as RGBA8, each texel made by `texel` from its channels.
pub(super) fn rgba_levels(
    t: &lean_format::LoadedTexture,
    texel: impl Fn(&[u8]) -> [u8; 4],
) -> Vec<(u32, u32, Vec<u8>)> {
    let ch = t.channels as usize;
    t.levels
        .iter()
        .map(|(w, h, b)| (*w, *h, b.chunks_exact(ch).flat_map(&texel).collect()))
        .collect()
}

/// Level 0 as an 8-bit RGB PNG (the fallback image).
pub(super) fn png_rgb((w, h, rgba): &(u32, u32, Vec<u8>)) -> Vec<u8> {
    let rgb: Vec<u8> = rgba
        .chunks_exact(4)
        .flat_map(|t| [t[0], t[1], t[2]])
        .collect();
    let mut out = Vec::new();
    image::ImageEncoder::write_image(
        image::codecs::png::PngEncoder::new(&mut out),
        &rgb,
        *w,
        *h,
        image::ExtendedColorType::Rgb8,
    )
    .expect("PNG encodes into memory");
    out
}
