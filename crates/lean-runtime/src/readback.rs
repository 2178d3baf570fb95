//! Copying textures back to memory (rows padded to wgpu's 256-byte alignment).

use crate::gpu::Gpu;

/// Read a 2D texture's level 0 as raw bytes, tightly packed (`bytes_per_texel` each).
pub fn read_texture(gpu: &Gpu, texture: &wgpu::Texture, bytes_per_texel: u32) -> Vec<u8> {
    read_level(gpu, texture, 0, bytes_per_texel)
}

/// Read one MIP level of an RGBA32F texture.
pub fn read_rgba32f_level(gpu: &Gpu, texture: &wgpu::Texture, level: u32) -> Vec<[f32; 4]> {
    read_level(gpu, texture, level, 16)
        .chunks_exact(16)
        .map(|c| {
            std::array::from_fn(|i| f32::from_le_bytes(c[4 * i..4 * i + 4].try_into().unwrap()))
        })
        .collect()
}

/// Read MIP level `level` as raw bytes, tightly packed.
pub fn read_level(gpu: &Gpu, texture: &wgpu::Texture, level: u32, bytes_per_texel: u32) -> Vec<u8> {
    let (w, h) = (
        (texture.width() >> level).max(1),
        (texture.height() >> level).max(1),
    );
    let unpadded = w * bytes_per_texel;
    let padded =
        unpadded.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    let buffer = gpu.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback"),
        size: padded as u64 * h as u64,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let mut enc = gpu.device.create_command_encoder(&Default::default());
    enc.copy_texture_to_buffer(
        wgpu::TexelCopyTextureInfo {
            texture,
            mip_level: level,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        },
        wgpu::TexelCopyBufferInfo {
            buffer: &buffer,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(padded),
                rows_per_image: Some(h),
            },
        },
        wgpu::Extent3d {
            width: w,
            height: h,
            depth_or_array_layers: 1,
        },
    );
    gpu.queue.submit([enc.finish()]);
    let slice = buffer.slice(..);
    slice.map_async(wgpu::MapMode::Read, |_| {});
    gpu.wait();
    let data = slice.get_mapped_range().expect("mapped");
    let mut out = Vec::with_capacity((unpadded * h) as usize);
    for row in data.chunks_exact(padded as usize) {
        out.extend_from_slice(&row[..unpadded as usize]);
    }
    out
}

/// Read an RGBA16F texture as f32 RGBA.
pub fn read_rgba16f(gpu: &Gpu, texture: &wgpu::Texture) -> Vec<[f32; 4]> {
    read_texture(gpu, texture, 8)
        .chunks_exact(8)
        .map(|c| {
            std::array::from_fn(|i| half::f16::from_le_bytes([c[2 * i], c[2 * i + 1]]).to_f32())
        })
        .collect()
}

/// Read an RGBA32F texture.
pub fn read_rgba32f(gpu: &Gpu, texture: &wgpu::Texture) -> Vec<[f32; 4]> {
    read_rgba32f_level(gpu, texture, 0)
}

/// Read a storage buffer (`COPY_SRC`) of `vec4<f32>`s.
pub fn read_buffer_rgba32f(gpu: &Gpu, buffer: &wgpu::Buffer) -> Vec<[f32; 4]> {
    let staging = gpu.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback"),
        size: buffer.size(),
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let mut enc = gpu.device.create_command_encoder(&Default::default());
    enc.copy_buffer_to_buffer(buffer, 0, &staging, 0, buffer.size());
    gpu.queue.submit([enc.finish()]);
    let slice = staging.slice(..);
    slice.map_async(wgpu::MapMode::Read, |_| {});
    gpu.wait();
    let data = slice.get_mapped_range().expect("mapped");
    bytemuck::cast_slice::<u8, [f32; 4]>(&data).to_vec()
}
