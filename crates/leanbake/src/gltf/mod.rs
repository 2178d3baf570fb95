//! `leanbake gltf`: a whole glTF asset in, a whole asset out. Every material's normal map is
//! baked into the roughness layout with its metallic-roughness texture (or its
//! `roughnessFactor`) as the base (`plan` decides the bakes), and the new asset's normal
//! and metallic-roughness textures are the baked ones with every MIP level: UASTC in KTX2
//! through `KHR_texture_basisu` (the levels as baked, which viewers transcode), with level 0
//! as a PNG fallback for viewers without the extension (`texture` bakes and encodes them,
//! `rewrite` puts them in the new asset). Everything else of the asset passes through as it
//! was (`asset` keeps the JSON as a tree). Nothing is written unless every bake succeeds:
//! the asset and its textures are staged and committed together; `freshness` knows when
//! an output is up to date.

mod asset;
mod freshness;
mod plan;
mod rewrite;
mod texture;

use std::path::{Path, PathBuf};

use lean_core::names::Named;
use lean_core::{Error, Result};
use serde::Serialize;

pub use asset::Asset;
use freshness::{asset_id, stamp, up_to_date};
use plan::{Base, material_name};
use rewrite::{
    add_texture, copy_resources, declare_extension, image_entry, image_label, point_material,
    unique_stem,
};
use texture::bake_unit;

use crate::atomic::Staged;
use crate::bake;
use crate::lock::OutputLock;

/// What a glTF bake is asked for beyond the asset.
#[derive(Debug, Clone)]
pub struct GltfOptions {
    /// zstd-supercompress the KTX2 textures at this level.
    pub zstd: Option<i32>,
    /// Each texture bake's memory budget ([`crate::bake::BakeOptions::memory_budget`]).
    pub memory_budget: u64,
    /// Refuse normal maps with warnings.
    pub deny_warnings: bool,
    /// Called when another bake holds the output asset ([`crate::bake::BakeOptions::on_wait`]).
    pub on_wait: Option<fn(&Path)>,
    /// Leave an output asset alone that this version baked from the same files with the same
    /// options, and whose files beside it are as it wrote them.
    pub skip_unchanged: bool,
}

impl Default for GltfOptions {
    fn default() -> Self {
        Self {
            zstd: None,
            memory_budget: bake::DEFAULT_MEMORY_BUDGET,
            deny_warnings: false,
            on_wait: None,
            skip_unchanged: false,
        }
    }
}

/// What one asset's bake did.
#[derive(Debug, Serialize)]
pub struct GltfReport {
    pub input: PathBuf,
    /// The asset written.
    pub output: PathBuf,
    /// Every file written beside it (textures, and a `.gltf`'s resources copied over).
    pub files: Vec<PathBuf>,
    pub bakes: Vec<GltfBake>,
    /// Choices a user should know of, and the bakes' warnings.
    pub notes: Vec<String>,
    /// Every file the bake read: the asset, then its buffers and images.
    pub read: Vec<PathBuf>,
    /// The asset bake's id: of the files read, the options and this version.
    pub bake_id: String,
    /// Nothing was written: the output was up to date (`skip_unchanged`).
    pub skipped: bool,
}

/// One texture bake of an asset.
#[derive(Debug, Serialize)]
pub struct GltfBake {
    /// The materials that use it (names as messages give them).
    pub materials: Vec<String>,
    pub normal_image: usize,
    /// `metallicRoughnessTexture image N x F` or `roughnessFactor R`.
    pub base: String,
    pub scale: f32,
    pub edge: &'static str,
    pub width: u32,
    pub height: u32,
    pub levels: u32,
    pub bake_id: String,
    /// The KTX2 textures' URIs in the new asset (normal, metallic-roughness), or their
    /// images' indices in a `.glb`.
    pub textures: [String; 2],
}

/// Bake `input` (`.gltf` or `.glb`) into `out_dir`, the new asset taking the input's file
/// name.
pub fn bake_asset(input: &Path, out_dir: &Path, opts: &GltfOptions) -> Result<GltfReport> {
    let mut asset = Asset::read(input)?;
    let name = input
        .file_name()
        .ok_or_else(|| Error::Parameter(format!("{} is not a file", input.display())))?;
    let output = out_dir.join(name);
    crate::identity::check_distinct(&[input], &[("asset", &output)])?;
    crate::atomic::check_destination(&output)?;
    let mut notes = Vec::new();
    let units = plan::plan(&asset, &mut notes)?;
    let read = asset.resources()?;
    let id = asset_id(&read, opts);

    let _lock = OutputLock::acquire(&[output.as_path()], |p| {
        if let Some(f) = opts.on_wait {
            f(p)
        }
    })?;
    if opts.skip_unchanged && up_to_date(&output, &id) {
        return Ok(GltfReport {
            input: input.to_path_buf(),
            output,
            files: Vec::new(),
            bakes: Vec::new(),
            notes,
            read,
            bake_id: id.to_hex(),
            skipped: true,
        });
    }
    let scratch = tempfile::Builder::new()
        .prefix(".leanbake-gltf-")
        .tempdir_in(out_dir)
        .map_err(|e| Error::Io(e).with_path(out_dir))?;
    let mut staged = Staged::new();
    let mut files = Vec::new();
    let mut bakes = Vec::new();
    let mut stems = Vec::new();
    for (i, unit) in units.iter().enumerate() {
        let baked = bake_unit(&asset, unit, i, scratch.path(), opts, &mut notes)?;
        let stem = unique_stem(&asset, unit.normal_image, &mut stems);
        let mut uris = Vec::new();
        let mut textures = Vec::new();
        for (role, t) in [("normal", &baked.normal), ("orm", &baked.orm)] {
            let ktx2 = image_entry(
                &mut asset,
                &format!("{stem}.{role}.ktx2"),
                "image/ktx2",
                &t.ktx2,
                out_dir,
                &mut staged,
                &mut files,
            )?;
            let png = image_entry(
                &mut asset,
                &format!("{stem}.{role}.png"),
                "image/png",
                &t.png,
                out_dir,
                &mut staged,
                &mut files,
            )?;
            uris.push(image_label(&asset, ktx2));
            textures.push(add_texture(&mut asset, unit.sampler, png, ktx2));
        }
        for &m in &unit.materials {
            point_material(&mut asset, m, textures[0], textures[1], unit.tex_coord);
        }
        bakes.push(GltfBake {
            materials: unit
                .materials
                .iter()
                .map(|&m| material_name(&asset, m))
                .collect(),
            normal_image: unit.normal_image,
            base: match unit.base {
                Base::Texture { image, factor } => {
                    format!("metallicRoughnessTexture image {image} x roughnessFactor {factor}")
                }
                Base::Constant(r) => format!("roughnessFactor {r}"),
            },
            scale: unit.scale,
            edge: unit.edge.name(),
            width: baked.width,
            height: baked.height,
            levels: baked.levels,
            bake_id: baked.id.to_hex(),
            textures: [uris[0].clone(), uris[1].clone()],
        });
    }
    if !units.is_empty() {
        declare_extension(&mut asset);
    }
    if !asset.glb {
        copy_resources(&asset, out_dir, &mut staged, &mut files)?;
    }
    stamp(&mut asset, &id, out_dir, &files);
    let bytes = if asset.glb {
        asset.glb_bytes()
    } else {
        let mut text = serde_json::to_vec_pretty(&asset.json).expect("JSON serialises");
        text.push(b'\n');
        text
    };
    staged.stage(&output, |w| Ok(std::io::Write::write_all(w, &bytes)?))?;
    staged.commit()?;
    Ok(GltfReport {
        input: input.to_path_buf(),
        output,
        files: files.into_iter().map(|(p, _)| p).collect(),
        bakes,
        notes,
        read,
        bake_id: id.to_hex(),
        skipped: false,
    })
}
