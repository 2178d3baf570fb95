//! The supersampled ground truth of a frame (issue 15, docs/RESULTS.md "Ground truth").
//!
//! Each pixel averages `n x n` stratified, jittered sub-pixel samples. Every sample is one
//! draw of the mesh with the projection shifted by the sample's offset, and each of its
//! fragments shades its own point from the level-0 normal map (`reference.wgsl`): no MIP
//! level, no LEAN moments, no blur, no G-buffer; only the BRDF (`lighting.wgsl`) is the
//! modes'. A compute pass adds every sample image to per-pixel sums of the colour and of
//! its square, from which come the mean and its standard error.

use lean_core::mip::EdgeMode;
use lean_core::normal::NormalMap;

use crate::gpu::Gpu;

/// The level-0 normal map as the reference samples it: unit tangent-space normals (the bake's
/// decode, before any filtering), one level, bilinear, addressed like the bake's edges.
pub struct LevelZero {
    pub(crate) normals: wgpu::TextureView,
    pub(crate) sampler: wgpu::Sampler,
    pub width: u32,
    pub height: u32,
}

impl LevelZero {
    /// Upload `map` (RGBA32F where the adapter filters it, else RGBA16F: a slope error of
    /// about 1e-3, far under the base lobe's width).
    pub fn new(gpu: &Gpu, map: &NormalMap, edge: EdgeMode) -> Self {
        let (width, height) = (map.width(), map.height());
        let f32s = gpu.float32_filterable;
        let format = if f32s {
            wgpu::TextureFormat::Rgba32Float
        } else {
            wgpu::TextureFormat::Rgba16Float
        };
        let data = map.data();
        let bytes: Vec<u8> = if f32s {
            data.iter()
                .flat_map(|n| [n.x, n.y, n.z, 0.0])
                .flat_map(f32::to_le_bytes)
                .collect()
        } else {
            data.iter()
                .flat_map(|n| [n.x, n.y, n.z, 0.0])
                .flat_map(|v| half::f16::from_f32(v).to_le_bytes())
                .collect()
        };
        let texture = gpu.device.create_texture(&crate::gpu::texture_2d(
            "level-0 normals",
            width,
            height,
            1,
            format,
            wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        ));
        gpu.queue.write_texture(
            texture.as_image_copy(),
            &bytes,
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(width * if f32s { 16 } else { 8 }),
                rows_per_image: Some(height),
            },
            wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
        );
        let address = match edge {
            EdgeMode::Wrap => wgpu::AddressMode::Repeat,
            EdgeMode::Clamp => wgpu::AddressMode::ClampToEdge,
        };
        let sampler = gpu.device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("level 0"),
            address_mode_u: address,
            address_mode_v: address,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            mipmap_filter: wgpu::MipmapFilterMode::Nearest,
            ..Default::default()
        });
        Self {
            normals: texture.create_view(&Default::default()),
            sampler,
            width,
            height,
        }
    }
}

/// How the reference samples each pixel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sampling {
    /// Samples per pixel along each axis (`n x n` in all; issue 15 asks for at least 16).
    pub per_axis: u32,
    /// Seed of the jitter (the same seed gives the same image).
    pub seed: u64,
}

impl Default for Sampling {
    fn default() -> Self {
        Self {
            per_axis: 16,
            seed: 1,
        }
    }
}

impl Sampling {
    /// Offsets from the pixel centre, in pixels (x right, y down, each in [-0.5, 0.5)): one
    /// uniformly jittered point in each cell of an `n x n` grid over the pixel. Every pixel
    /// shares them (a sample is one draw).
    pub fn offsets(&self) -> Vec<[f32; 2]> {
        let n = self.per_axis.max(1);
        let mut state = self.seed;
        let mut next = || splitmix64(&mut state);
        let mut out = Vec::with_capacity((n * n) as usize);
        for j in 0..n {
            for i in 0..n {
                let (u, v) = (unit(next()), unit(next()));
                out.push([
                    ((i as f64 + u) / n as f64 - 0.5) as f32,
                    ((j as f64 + v) / n as f64 - 0.5) as f32,
                ]);
            }
        }
        out
    }
}

/// SplitMix64 (Steele et al. 2014): a small, well-mixed generator; no dependency for a jitter.
fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The top 53 bits as a float in [0, 1).
fn unit(x: u64) -> f64 {
    (x >> 11) as f64 / (1u64 << 53) as f64
}

/// A resolved reference: linear radiance per pixel and its standard error.
#[derive(Debug, Clone)]
pub struct ReferenceImage {
    pub width: u32,
    pub height: u32,
    /// Samples per pixel.
    pub samples: u32,
    /// Mean linear radiance (RGB, unclamped), row-major, top row first.
    pub mean: Vec<[f32; 3]>,
    /// Standard error of each mean, `sqrt(s^2 / N)` with the sample variance `s^2`: the
    /// error of independent samples, which bounds the stratified estimate's from above.
    pub std_error: Vec<[f32; 3]>,
    /// GPU milliseconds of every sample's passes together (0 without timestamps).
    pub gpu_ms: f64,
}

impl ReferenceImage {
    /// From the accumulator's sums (two entries a pixel: sum, sum of squares) of `samples`.
    pub(crate) fn from_sums(width: u32, height: u32, samples: u32, sums: &[[f32; 4]]) -> Self {
        let n = samples as f64;
        let (mut mean, mut std_error) = (Vec::new(), Vec::new());
        for px in sums.chunks_exact(2) {
            let (s, q) = (px[0], px[1]);
            let mut m = [0f32; 3];
            let mut e = [0f32; 3];
            for c in 0..3 {
                let mu = s[c] as f64 / n;
                let var = if samples > 1 {
                    ((q[c] as f64 / n - mu * mu) * n / (n - 1.0)).max(0.0)
                } else {
                    0.0
                };
                m[c] = mu as f32;
                e[c] = (var / n).sqrt() as f32;
            }
            mean.push(m);
            std_error.push(e);
        }
        Self {
            width,
            height,
            samples,
            mean,
            std_error,
            gpu_ms: 0.0,
        }
    }

    /// The image as a display shows it: clamped to [0, 1] and sRGB-encoded, like the modes'
    /// output target.
    pub fn to_rgba8(&self) -> image::RgbaImage {
        let code = |v: f32| (lean_core::srgb::from_linear(v as f64) * 255.0).round() as u8;
        let bytes = self
            .mean
            .iter()
            .flat_map(|c| [code(c[0]), code(c[1]), code(c[2]), 255])
            .collect();
        image::RgbaImage::from_raw(self.width, self.height, bytes).expect("size matches")
    }

    /// The largest standard error of any pixel's channel.
    pub fn max_std_error(&self) -> f32 {
        self.std_error.iter().flatten().fold(0.0, |m, &e| m.max(e))
    }

    /// The mean standard error over every pixel's channels.
    pub fn mean_std_error(&self) -> f32 {
        let n = self.std_error.len() * 3;
        let sum: f64 = self.std_error.iter().flatten().map(|&e| e as f64).sum();
        if n == 0 { 0.0 } else { (sum / n as f64) as f32 }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offsets_put_one_sample_in_each_cell_of_the_grid() {
        let s = Sampling {
            per_axis: 5,
            seed: 7,
        };
        let o = s.offsets();
        assert_eq!(o.len(), 25);
        let mut seen = [[false; 5]; 5];
        for p in &o {
            assert!(p.iter().all(|v| (-0.5..0.5).contains(v)), "{p:?}");
            let (i, j) = (((p[0] + 0.5) * 5.0) as usize, ((p[1] + 0.5) * 5.0) as usize);
            assert!(!seen[j][i], "two samples in cell ({i}, {j})");
            seen[j][i] = true;
        }
        // Jittered, not the cell centres; the same seed gives the same pattern.
        assert!(o.iter().any(|p| ((p[0] + 0.5) * 5.0).fract() > 0.6));
        assert_eq!(o, s.offsets());
        assert_ne!(o, Sampling { seed: 8, ..s }.offsets());
    }

    #[test]
    fn the_mean_and_standard_error_follow_from_the_sums() {
        // One pixel of samples 0.2, 0.4, 0.9 (red), constant 0.5 (green), 0 (blue).
        let xs = [0.2f32, 0.4, 0.9];
        let sum = [xs.iter().sum::<f32>(), 1.5, 0.0, 0.0];
        let sq = [xs.iter().map(|x| x * x).sum::<f32>(), 0.75, 0.0, 0.0];
        let r = ReferenceImage::from_sums(1, 1, 3, &[sum, sq]);
        let mean = 0.5f64;
        let var = xs.iter().map(|&x| (x as f64 - mean).powi(2)).sum::<f64>() / 2.0;
        assert!((r.mean[0][0] as f64 - mean).abs() < 1e-6);
        assert!((r.std_error[0][0] as f64 - (var / 3.0).sqrt()).abs() < 1e-6);
        assert!(r.std_error[0][1] < 1e-3, "a constant has no error");
        assert_eq!(r.max_std_error(), r.std_error[0][0]);
        assert_eq!(r.to_rgba8().get_pixel(0, 0).0, [188, 188, 0, 255]);
    }
}
