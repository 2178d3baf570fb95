//! Materials: the LEAN pair (from the baker's DDS/EXR files and their sidecar) and a colour
//! texture, uploaded with every MIP level.

use std::path::Path;

use lean_core::mip::EdgeMode;
use lean_core::storage::{PackedChain, StorageFormat};
use lean_format::LoadedTexture;

use crate::gpu::Gpu;
use crate::{Error, Result};

/// A material ready to bind.
pub struct Material {
    pub lean1: wgpu::TextureView,
    pub lean2: wgpu::TextureView,
    pub color: wgpu::TextureView,
    pub sampler: wgpu::Sampler,
    /// `sc` of the packing.
    pub scale: f32,
    /// Unorm-packed LEAN data (the shader unpacks it).
    pub unorm: bool,
    /// Base variance already in the moments (0 if none was baked).
    pub baked_variance: f64,
}

impl Material {
    /// Load a LEAN pair through its sidecar (`<lean1>.json`, which names lean2) and a colour
    /// texture (sRGB). A missing or mismatched sidecar is an error naming the file.
    pub fn load(gpu: &Gpu, lean1: &Path, color: &Path) -> Result<Self> {
        // Refuses a pair that is not one bake's (torn by a crash, or mixed by hand).
        let pair = lean_format::pair::read(lean1).map_err(|e| Error::Asset(e.to_string()))?;
        let (t1, t2, side) = (&pair.lean1, &pair.lean2, &pair.sidecar);
        let color = image::open(color)
            .map_err(|e| Error::Asset(format!("{}: {e}", color.display())))?
            .to_rgba8();
        Ok(Self::from_textures(
            gpu,
            t1,
            t2,
            side.scale,
            side.base_variance_baked.unwrap_or(0.0),
            side.wrap,
            &color,
        ))
    }

    /// From a packed chain in memory (tests, run-time generated maps).
    pub fn from_packed(
        gpu: &Gpu,
        chain: &PackedChain,
        baked_variance: f64,
        edge: EdgeMode,
        color: &image::RgbaImage,
    ) -> Self {
        let tex = |first: bool| LoadedTexture {
            block: None,
            format: chain.format,
            channels: 4,
            levels: chain
                .levels
                .iter()
                .map(|l| {
                    (
                        l.width,
                        l.height,
                        if first {
                            l.lean1.clone()
                        } else {
                            l.lean2.clone()
                        },
                    )
                })
                .collect(),
            bake_id: None,
        };
        Self::from_textures(
            gpu,
            &tex(true),
            &tex(false),
            chain.scale,
            baked_variance,
            edge,
            color,
        )
    }

    fn from_textures(
        gpu: &Gpu,
        t1: &LoadedTexture,
        t2: &LoadedTexture,
        scale: f32,
        baked: f64,
        edge: EdgeMode,
        color: &image::RgbaImage,
    ) -> Self {
        let address = match edge {
            EdgeMode::Wrap => wgpu::AddressMode::Repeat,
            EdgeMode::Clamp => wgpu::AddressMode::ClampToEdge,
        };
        let sampler = gpu.device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("material"),
            address_mode_u: address,
            address_mode_v: address,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            mipmap_filter: wgpu::MipmapFilterMode::Linear,
            ..Default::default()
        });
        let color_levels = vec![(color.width(), color.height(), color.as_raw().clone())];
        Self {
            lean1: upload(gpu, "lean1", t1),
            lean2: upload(gpu, "lean2", t2),
            color: upload_raw(
                gpu,
                "color",
                wgpu::TextureFormat::Rgba8UnormSrgb,
                4,
                &color_levels,
            ),
            sampler,
            scale,
            unorm: !t1.format.is_float(),
            baked_variance: baked,
        }
    }
}

/// Upload a LEAN texture; rgba16 unorm becomes RGBA16F of its normalised values (wgpu needs
/// an optional feature for 16-bit unorm), which the shader unpacks the same way.
fn upload(gpu: &Gpu, label: &str, t: &LoadedTexture) -> wgpu::TextureView {
    match t.format {
        StorageFormat::Rgba16F => {
            upload_raw(gpu, label, wgpu::TextureFormat::Rgba16Float, 8, &t.levels)
        }
        StorageFormat::Rgba32F => {
            upload_raw(gpu, label, wgpu::TextureFormat::Rgba32Float, 16, &t.levels)
        }
        StorageFormat::Rgba8Unorm => {
            upload_raw(gpu, label, wgpu::TextureFormat::Rgba8Unorm, 4, &t.levels)
        }
        StorageFormat::Rgba16Unorm => {
            let levels: Vec<(u32, u32, Vec<u8>)> = t
                .levels
                .iter()
                .map(|(w, h, b)| {
                    let halves: Vec<u8> = b
                        .chunks_exact(2)
                        .flat_map(|c| {
                            half::f16::from_f32(u16::from_le_bytes([c[0], c[1]]) as f32 / 65535.0)
                                .to_le_bytes()
                        })
                        .collect();
                    (*w, *h, halves)
                })
                .collect();
            upload_raw(gpu, label, wgpu::TextureFormat::Rgba16Float, 8, &levels)
        }
    }
}

fn upload_raw(
    gpu: &Gpu,
    label: &str,
    format: wgpu::TextureFormat,
    bpt: u32,
    levels: &[(u32, u32, Vec<u8>)],
) -> wgpu::TextureView {
    let (w, h, _) = levels[0];
    let tex = gpu.device.create_texture(&crate::gpu::texture_2d(
        label,
        w,
        h,
        levels.len() as u32,
        format,
        wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
    ));
    for (k, (lw, lh, bytes)) in levels.iter().enumerate() {
        gpu.queue.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: &tex,
                mip_level: k as u32,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            bytes,
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(lw * bpt),
                rows_per_image: Some(*lh),
            },
            wgpu::Extent3d {
                width: *lw,
                height: *lh,
                depth_or_array_layers: 1,
            },
        );
    }
    tex.create_view(&wgpu::TextureViewDescriptor::default())
}
