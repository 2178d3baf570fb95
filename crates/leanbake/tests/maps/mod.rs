//! Test maps shared by the roughness layout's tests: deterministic normals with steep and
//! grazing texels, written as signed float EXR.

use std::path::Path;

use glam::Vec3;

/// A deterministic map of `w` x `h` unit normals with slopes up to 3 per axis (tilts to 77
/// degrees) and a few grazing ones near z_min; texel 0 leans to -x so the float decode sees
/// signed data.
pub fn normals(w: u32, h: u32, seed: u64) -> Vec<Vec3> {
    let mut s = seed | 1;
    let mut next = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..w * h)
        .map(|i| {
            let (bx, by) = if i % 11 == 5 {
                (10.0, -4.0) // z = 0.092, just above z_min = cos 85 deg
            } else {
                (6.0 * next() - 3.0, 6.0 * next() - 3.0)
            };
            let bx = if i == 0 { -1.5 } else { bx };
            Vec3::new(bx as f32, by as f32, 1.0).normalize()
        })
        .collect()
}

/// Write `normals` as a signed float RGB EXR, Y as `y_down` says (flipped for a DirectX map).
pub fn write_exr(path: &Path, w: u32, h: u32, n: &[Vec3], y_down: bool) {
    let sign = if y_down { -1.0 } else { 1.0 };
    exr::prelude::write_rgb_file(path, w as usize, h as usize, |x, y| {
        let v = n[y * w as usize + x];
        (v.x, sign * v.y, v.z)
    })
    .unwrap();
}
