//! Materials: a bake in any layout (the LEAN pair, CLEAN's texture, or the roughness
//! layout's normal and roughness textures, from the baker's files and their sidecar) and a
//! colour texture, uploaded with every MIP level (the colour's averaged in linear light). The shaders rebuild LEAN moments from any
//! layout (functions.wgsl, `layout_sample`), so every mode renders every layout.

use std::path::Path;

use lean_core::layout::Layout;
use lean_core::mip::EdgeMode;
use lean_core::normal::YConvention;
use lean_core::storage::block::BlockFormat;
use lean_core::storage::{PackedChain, StorageFormat};
use lean_format::LoadedTexture;
use lean_format::sidecar::Sidecar;

use crate::gpu::Gpu;
use crate::{Error, Result};

/// A material ready to bind.
pub struct Material {
    /// The layout's first texture (lean1, the CLEAN texture, the normal texture).
    pub lean1: wgpu::TextureView,
    /// Its second (lean2, the roughness or ORM texture; CLEAN's one texture again).
    pub lean2: wgpu::TextureView,
    pub layout: Layout,
    /// The roughness layout's normal Y sign (-1: a DirectX-convention normal texture).
    pub normal_y_sign: f32,
    /// The roughness layout's roughness channel: 0 R (a roughness texture), 1 G (ORM).
    pub roughness_channel: u32,
    pub color: wgpu::TextureView,
    pub sampler: wgpu::Sampler,
    /// `sc` of the packing.
    pub scale: f32,
    /// Unorm-packed LEAN data (the shader unpacks it).
    pub unorm: bool,
    /// Base variance already in the moments (0 if none was baked).
    pub baked_variance: f64,
    /// The base lobe is in the data (a baked base power, or the roughness layout's base
    /// roughness): the renderer adds none.
    pub base_baked: bool,
    /// How the shaders read block-compressed textures sampled as they are: BC5 normals
    /// carry X and Y only (the shader rebuilds Z), and a BC6H CLEAN texture its offsets.
    pub blocks: BlockReading,
}

/// What the shaders undo of a block-compressed texture uploaded as it is (all zero where
/// the blocks were decoded on the CPU, or there are none).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct BlockReading {
    /// The first texture is BC5: rebuild Z from X and Y.
    pub normal_from_xy: bool,
    /// Subtracted from the first texture's R and G (the CLEAN texture in BC6H).
    pub slope_offset: f32,
    /// Subtracted from its B.
    pub moment_offset: f32,
}

/// How a material's block-compressed textures reach the GPU.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BlockUpload {
    /// As they are where the adapter samples BC formats and level 0 is whole blocks (what
    /// an engine does), decoded on the CPU otherwise.
    Native,
    /// Always decoded on the CPU (the comparison the tests make).
    Decoded,
}

impl Material {
    /// Load a bake in any layout through its sidecar (`<first texture>.json`, which names
    /// the others) and a colour texture (sRGB). A missing or mismatched sidecar, or textures
    /// that are not one bake's (torn by a crash, or mixed by hand), are an error naming the
    /// file.
    pub fn load(gpu: &Gpu, first: &Path, color: &Path) -> Result<Self> {
        Self::load_with(gpu, first, color, BlockUpload::Native)
    }

    /// [`Material::load`], choosing how block-compressed textures are uploaded.
    pub fn load_with(gpu: &Gpu, first: &Path, color: &Path, blocks: BlockUpload) -> Result<Self> {
        let color = image::open(color)
            .map_err(|e| Error::Asset(format!("{}: {e}", color.display())))?
            .to_rgba8();
        let bake = lean_format::outputs::read(first)?;
        let side = &bake.sidecar;
        Ok(match side.layout {
            Layout::Lean => Self::from_textures(
                gpu,
                (&bake.textures[0], &bake.textures[1]),
                side.scale(),
                side.base_variance_baked.unwrap_or(0.0),
                side.wrap,
                &color,
            ),
            Layout::Roughness | Layout::Clean => {
                Self::from_layout(gpu, side, &bake.textures, &color, blocks)
            }
        })
    }

    /// A CLEAN or roughness-layout bake. Block-compressed textures go to the GPU as they are
    /// where it samples them ([`BlockUpload::Native`]); otherwise they are decoded here (to
    /// the 8-bit texels their blocks hold, BC5's Z rebuilt; BC6H to floats, its offsets taken
    /// off), so no compression feature is needed.
    fn from_layout(
        gpu: &Gpu,
        side: &Sidecar,
        textures: &[LoadedTexture],
        color: &image::RgbaImage,
        blocks: BlockUpload,
    ) -> Self {
        let offsets = [
            side.slope_offset.unwrap_or(0.0) as f32,
            side.moment_offset.unwrap_or(0.0) as f32,
        ];
        // Level 0 in whole blocks, as WebGPU asks of a block-compressed texture.
        let native = blocks == BlockUpload::Native
            && gpu.block_compression
            && textures.iter().all(|t| {
                let (w, h, _) = t.levels[0];
                t.block.is_none() || (w % 4 == 0 && h % 4 == 0)
            });
        let plain: Vec<LoadedTexture> = if native {
            textures.to_vec()
        } else {
            textures.iter().map(|t| decode_blocks(t, offsets)).collect()
        };
        let (first, second) = (&plain[0], plain.get(1).unwrap_or(&plain[0]));
        let baked = side.base_variance_baked.unwrap_or(0.0);
        let mut m = Self::from_textures(gpu, (first, second), 1.0, baked, side.wrap, color);
        m.layout = side.layout;
        m.unorm = false;
        if native {
            m.blocks = BlockReading {
                normal_from_xy: first.block == Some(BlockFormat::Bc5),
                slope_offset: offsets[0],
                moment_offset: offsets[1],
            };
        }
        if side.layout == Layout::Roughness {
            m.base_baked = true;
            m.normal_y_sign = match side.normal_y_convention {
                YConvention::YUp => 1.0,
                YConvention::YDown => -1.0,
            };
            // An ORM texture has four channels (BC7's too).
            m.roughness_channel = (second.channels == 4) as u32;
        }
        m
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
            (&tex(true), &tex(false)),
            chain.scale,
            baked_variance,
            edge,
            color,
        )
    }

    fn from_textures(
        gpu: &Gpu,
        (t1, t2): (&LoadedTexture, &LoadedTexture),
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
        let lean1 = upload(gpu, "lean1", t1);
        // CLEAN binds its one texture twice: upload it once.
        let lean2 = if std::ptr::eq(t1, t2) {
            lean1.clone()
        } else {
            upload(gpu, "lean2", t2)
        };
        Self {
            lean1,
            lean2,
            color: color_texture(gpu, color),
            sampler,
            layout: Layout::Lean,
            normal_y_sign: 1.0,
            roughness_channel: 0,
            scale,
            unorm: !t1.format.is_float(),
            baked_variance: baked,
            base_baked: baked > 0.0,
            blocks: BlockReading::default(),
        }
    }
}

/// A colour map (sRGB) uploaded with its chain ([`color_chain`]), as [`Material::color`]
/// binds it.
pub fn color_texture(gpu: &Gpu, color: &image::RgbaImage) -> wgpu::TextureView {
    let levels = color_chain(color);
    upload_raw(
        gpu,
        "color",
        wgpu::TextureFormat::Rgba8UnormSrgb,
        4,
        &levels,
    )
}

/// The colour map's MIP chain, averaged in linear light (sRGB decoded, box-filtered with the
/// LEAN chain's exact weights, odd sizes included, encoded again); alpha averaged as it is.
/// Without it a minified colour map aliases, in every mode alike.
pub fn color_chain(color: &image::RgbaImage) -> Vec<(u32, u32, Vec<u8>)> {
    use lean_core::mip::{axis_weights, level_count, level_size};
    use lean_core::srgb;
    let (w0, h0) = color.dimensions();
    let decode: Vec<f32> = (0..=255)
        .map(|c| srgb::to_linear(c as f64 / 255.0) as f32)
        .collect();
    let mut level: Vec<[f32; 4]> = color
        .pixels()
        .map(|p| {
            let c = p.0;
            [
                decode[c[0] as usize],
                decode[c[1] as usize],
                decode[c[2] as usize],
                c[3] as f32 / 255.0,
            ]
        })
        .collect();
    let encode = |v: &[[f32; 4]]| -> Vec<u8> {
        v.iter()
            .flat_map(|c| {
                let e = |x: f32| (srgb::from_linear(x as f64) * 255.0).round() as u8;
                [
                    e(c[0]),
                    e(c[1]),
                    e(c[2]),
                    (c[3].clamp(0.0, 1.0) * 255.0).round() as u8,
                ]
            })
            .collect()
    };
    let mut out = vec![(w0, h0, color.as_raw().clone())];
    let (mut w, mut h) = (w0, h0);
    for k in 1..level_count(w0, h0) {
        let (dw, dh) = (level_size(w0, k), level_size(h0, k));
        let (xs, ys) = (axis_weights(w, dw), axis_weights(h, dh));
        // Rows first, then columns: the box filter is separable.
        let mut rows = vec![[0f32; 4]; (dw * h) as usize];
        for y in 0..h as usize {
            for (x, (first, weights)) in xs.iter().enumerate() {
                let mut acc = [0f32; 4];
                for (j, wt) in weights.iter().enumerate() {
                    let c = level[y * w as usize + first + j];
                    for i in 0..4 {
                        acc[i] += c[i] * *wt as f32;
                    }
                }
                rows[y * dw as usize + x] = acc;
            }
        }
        let mut next = vec![[0f32; 4]; (dw * dh) as usize];
        for (y, (first, weights)) in ys.iter().enumerate() {
            for x in 0..dw as usize {
                let mut acc = [0f32; 4];
                for (j, wt) in weights.iter().enumerate() {
                    let c = rows[(first + j) * dw as usize + x];
                    for i in 0..4 {
                        acc[i] += c[i] * *wt as f32;
                    }
                }
                next[y * dw as usize + x] = acc;
            }
        }
        out.push((dw, dh, encode(&next)));
        (w, h, level) = (dw, dh, next);
    }
    out
}

/// A block-compressed texture as the 8-bit texels its blocks decode to (BC4 one channel; BC5
/// four, X and Y stored, Z rebuilt as engines do, A 1; BC7 its four), BC6H as floats (the
/// CLEAN texture's slope offset taken off R and G, its moment offset off B, A 1); an
/// uncompressed one as it is.
fn decode_blocks(t: &LoadedTexture, [slope_offset, moment_offset]: [f32; 2]) -> LoadedTexture {
    let Some(block) = t.block else {
        return t.clone();
    };
    let code = |v: f32| (v.clamp(0.0, 1.0) * 255.0).round() as u8;
    let levels = t
        .levels
        .iter()
        .map(|(w, h, bytes)| {
            let values = block.decode(*w, *h, bytes);
            let texels = match block {
                BlockFormat::Bc4 | BlockFormat::Bc7 => values.iter().map(|&v| code(v)).collect(),
                BlockFormat::Bc5 => values
                    .chunks_exact(2)
                    .flat_map(|xy| {
                        let (x, y) = (2.0 * xy[0] - 1.0, 2.0 * xy[1] - 1.0);
                        let z = (1.0 - x * x - y * y).max(0.0).sqrt();
                        [code(xy[0]), code(xy[1]), code(0.5 * z + 0.5), 255]
                    })
                    .collect(),
                BlockFormat::Bc6h => values
                    .chunks_exact(3)
                    .flat_map(|c| {
                        [
                            c[0] - slope_offset,
                            c[1] - slope_offset,
                            c[2] - moment_offset,
                            1.0,
                        ]
                    })
                    .flat_map(f32::to_le_bytes)
                    .collect(),
            };
            (*w, *h, texels)
        })
        .collect();
    let (format, channels) = match block {
        BlockFormat::Bc4 => (StorageFormat::Rgba8Unorm, 1),
        BlockFormat::Bc6h => (StorageFormat::Rgba32F, 4),
        BlockFormat::Bc5 | BlockFormat::Bc7 => (StorageFormat::Rgba8Unorm, 4),
    };
    LoadedTexture {
        format,
        channels,
        block: None,
        levels,
        bake_id: t.bake_id,
    }
}

/// Upload an uncompressed texture of four channels or one; 16-bit unorm becomes half floats
/// of its normalised values (wgpu needs an optional feature for 16-bit unorm), which the
/// shader reads the same way.
fn upload(gpu: &Gpu, label: &str, t: &LoadedTexture) -> wgpu::TextureView {
    use wgpu::TextureFormat as F;
    if let Some(block) = t.block {
        let format = match block {
            BlockFormat::Bc4 => F::Bc4RUnorm,
            BlockFormat::Bc5 => F::Bc5RgUnorm,
            BlockFormat::Bc7 => F::Bc7RgbaUnorm,
            BlockFormat::Bc6h => F::Bc6hRgbUfloat,
        };
        return upload_raw(gpu, label, format, block.block_bytes() as u32, &t.levels);
    }
    let one = t.channels == 1;
    let (format, bpt) = match (t.format, one) {
        (StorageFormat::Rgba16F | StorageFormat::Rgba16Unorm, false) => (F::Rgba16Float, 8),
        (StorageFormat::Rgba16F | StorageFormat::Rgba16Unorm, true) => (F::R16Float, 2),
        (StorageFormat::Rgba32F, false) => (F::Rgba32Float, 16),
        (StorageFormat::Rgba32F, true) => (F::R32Float, 4),
        (StorageFormat::Rgba8Unorm, false) => (F::Rgba8Unorm, 4),
        (StorageFormat::Rgba8Unorm, true) => (F::R8Unorm, 1),
    };
    match t.format {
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
            upload_raw(gpu, label, format, bpt, &levels)
        }
        _ => upload_raw(gpu, label, format, bpt, &t.levels),
    }
}

/// Upload every level; `bpt` is the bytes of a texel, or of a 4x4 block for a
/// block-compressed format (whose rows are rows of blocks, and whose levels under 4x4 are
/// copied as the whole block they occupy).
fn upload_raw(
    gpu: &Gpu,
    label: &str,
    format: wgpu::TextureFormat,
    bpt: u32,
    levels: &[(u32, u32, Vec<u8>)],
) -> wgpu::TextureView {
    let (bw, bh) = format.block_dimensions();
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
                bytes_per_row: Some(lw.div_ceil(bw) * bpt),
                rows_per_image: Some(lh.div_ceil(bh)),
            },
            wgpu::Extent3d {
                width: lw.div_ceil(bw) * bw,
                height: lh.div_ceil(bh) * bh,
                depth_or_array_layers: 1,
            },
        );
    }
    tex.create_view(&wgpu::TextureViewDescriptor::default())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every level of a 5x3 two-colour map, against the area average in linear light
    /// computed here texel by texel, down to 1x1.
    #[test]
    fn the_colour_chain_averages_in_linear_light_down_to_one_texel() {
        let img = image::RgbaImage::from_fn(5, 3, |x, y| {
            if (x + y) % 2 == 0 {
                image::Rgba([255, 0, 40, 255])
            } else {
                image::Rgba([0, 255, 40, 0])
            }
        });
        let chain = color_chain(&img);
        let dims: Vec<(u32, u32)> = chain.iter().map(|l| (l.0, l.1)).collect();
        assert_eq!(dims, [(5, 3), (2, 1), (1, 1)]);
        assert_eq!(chain[0].2, *img.as_raw());
        let lin = |c: u8| lean_core::srgb::to_linear(c as f64 / 255.0);
        for (w, h, bytes) in &chain[1..] {
            for ty in 0..*h {
                for tx in 0..*w {
                    // The coarse texel's footprint in fine texels, by area (1/1000 steps).
                    let (sx, sy) = (5.0 / *w as f64, 3.0 / *h as f64);
                    let mut acc = [0f64; 4];
                    let n = 1000;
                    for j in 0..n {
                        for i in 0..n {
                            let x = ((tx as f64 + (i as f64 + 0.5) / n as f64) * sx) as u32;
                            let y = ((ty as f64 + (j as f64 + 0.5) / n as f64) * sy) as u32;
                            let p = img.get_pixel(x, y).0;
                            for c in 0..3 {
                                acc[c] += lin(p[c]);
                            }
                            acc[3] += p[3] as f64 / 255.0;
                        }
                    }
                    let i = ((ty * w + tx) * 4) as usize;
                    for c in 0..4 {
                        let mean = acc[c] / (n * n) as f64;
                        let want = if c == 3 {
                            mean
                        } else {
                            lean_core::srgb::from_linear(mean)
                        };
                        let got = bytes[i + c] as f64 / 255.0;
                        assert!(
                            (got - want).abs() <= 0.6 / 255.0,
                            "{w}x{h} texel ({tx}, {ty}) c{c}: {got} vs {want}"
                        );
                    }
                }
            }
        }
    }
}
