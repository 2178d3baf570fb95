//! Generated test assets: a grooved (brushed) normal map, where anisotropy matters, and a
//! torus, curved both ways (positive curvature outside, negative inside). Both are shipped in
//! examples/assets (written by `cargo run --example procedural`) and are what the scenes that
//! were not tuned for are made of.

use std::f64::consts::TAU;
use std::fmt::Write as _;

/// Side of the grooved map in texels.
pub const GROOVES_SIZE: u32 = 512;

/// A deterministic generator (SplitMix64): the same assets on every machine.
struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// One groove family of the height field: `a sin(TAU (fy y + fx x) / size + phase)`.
struct Wave {
    a: f64,
    fx: f64,
    fy: f64,
    phase: f64,
}

fn waves() -> Vec<Wave> {
    let mut rng = SplitMix(0x6c65_616e_7373_7331);
    (0..48)
        .map(|_| {
            // Grooves across y, 24 to 160 to the tile, slightly wavy (up to 2 turns along x);
            // integer frequencies keep the tile seamless.
            let fy = (24.0 + 136.0 * rng.next()).round();
            let fx = (4.0 * rng.next() - 2.0).round();
            Wave {
                a: 1.0 / fy,
                fx,
                fy,
                phase: TAU * rng.next(),
            }
        })
        .collect()
}

/// The grooved map's tangent-space slope `(dh/dx, dh/dy)` at texel centre `(x, y)`, `y` down
/// the image; the grooves run along x, so nearly all the variance is along y.
pub fn groove_slope(x: f64, y: f64) -> (f64, f64) {
    let size = GROOVES_SIZE as f64;
    // Height in texels; scaled so that the slopes along y have an RMS of about 0.35.
    let gain = 0.35 / (48.0f64 / 2.0).sqrt() * size / TAU;
    let (mut sx, mut sy) = (0.0, 0.0);
    for w in waves() {
        let c = (TAU * (w.fy * y + w.fx * x) / size + w.phase).cos() * w.a * TAU / size * gain;
        sx += c * w.fx;
        sy += c * w.fy;
    }
    (sx, sy)
}

/// The grooved normal map, 8-bit RGB, OpenGL convention (+Y up the image).
pub fn grooves() -> image::RgbImage {
    let size = GROOVES_SIZE;
    image::RgbImage::from_fn(size, size, |x, y| {
        let (sx, sy) = groove_slope(x as f64 + 0.5, y as f64 + 0.5);
        // n ~ (-dh/dx, -dh/dy_up, 1); y runs down the image, so dh/dy_up = -sy.
        let n = glam::DVec3::new(-sx, sy, 1.0).normalize();
        image::Rgb([n.x, n.y, n.z].map(|c| ((c * 0.5 + 0.5) * 255.0).round() as u8))
    })
}

/// A torus as OBJ text: major radius 1, minor 0.45, `rings` x `sides` quads, UVs repeating
/// 3 times around the ring and once around the tube (texels about square on its outside).
pub fn torus_obj(rings: u32, sides: u32) -> String {
    let (big, small) = (1.0f64, 0.45f64);
    let mut s = String::from("# torus: major radius 1, minor 0.45 (leansss::procedural)\n");
    for i in 0..=rings {
        let u = i as f64 / rings as f64;
        let (su, cu) = (TAU * u).sin_cos();
        for j in 0..=sides {
            let v = j as f64 / sides as f64;
            let (sv, cv) = (TAU * v).sin_cos();
            let r = big + small * cv;
            let _ = writeln!(s, "v {:.6} {:.6} {:.6}", r * cu, small * sv, -r * su);
            let _ = writeln!(s, "vn {:.6} {:.6} {:.6}", cv * cu, sv, -cv * su);
            // OBJ's v points up the image.
            let _ = writeln!(s, "vt {:.6} {:.6}", 3.0 * u, 1.0 - v);
        }
    }
    let at = |i: u32, j: u32| i * (sides + 1) + j + 1;
    for i in 0..rings {
        for j in 0..sides {
            let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
            let _ = writeln!(s, "f {a}/{a}/{a} {b}/{b}/{b} {c}/{c}/{c}");
            let _ = writeln!(s, "f {a}/{a}/{a} {c}/{c}/{c} {d}/{d}/{d}");
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_grooves_tile_and_vary_along_y() {
        let size = GROOVES_SIZE as f64;
        let (a, b) = (groove_slope(3.5, 7.5), groove_slope(3.5 + size, 7.5 + size));
        assert!(
            (a.0 - b.0).abs() < 1e-9 && (a.1 - b.1).abs() < 1e-9,
            "seamless"
        );
        let (mut vx, mut vy) = (0.0, 0.0);
        for k in 0..4096 {
            let (x, y) = ((k % 64) as f64 * 8.0 + 0.5, (k / 64) as f64 * 8.0 + 0.5);
            let (sx, sy) = groove_slope(x, y);
            vx += sx * sx;
            vy += sy * sy;
        }
        let (rx, ry) = ((vx / 4096.0).sqrt(), (vy / 4096.0).sqrt());
        assert!(ry > 0.25 && ry < 0.45, "slope RMS across the grooves {ry}");
        assert!(ry > 10.0 * rx, "anisotropic: {rx} along, {ry} across");
    }

    #[test]
    fn the_torus_faces_outward() {
        let obj = torus_obj(8, 6);
        let v: Vec<[f64; 3]> = obj
            .lines()
            .filter_map(|l| l.strip_prefix("v "))
            .map(|l| {
                let p: Vec<f64> = l.split(' ').map(|x| x.parse().unwrap()).collect();
                [p[0], p[1], p[2]]
            })
            .collect();
        let n: Vec<[f64; 3]> = obj
            .lines()
            .filter_map(|l| l.strip_prefix("vn "))
            .map(|l| {
                let p: Vec<f64> = l.split(' ').map(|x| x.parse().unwrap()).collect();
                [p[0], p[1], p[2]]
            })
            .collect();
        // Counter-clockwise faces: their winding normal agrees with the vertex normals.
        for f in obj.lines().filter_map(|l| l.strip_prefix("f ")) {
            let idx: Vec<usize> = f
                .split(' ')
                .map(|t| t.split('/').next().unwrap().parse::<usize>().unwrap() - 1)
                .collect();
            let p = idx
                .iter()
                .map(|&i| glam::DVec3::from(v[i]))
                .collect::<Vec<_>>();
            let w = (p[1] - p[0]).cross(p[2] - p[0]);
            if w.length() < 1e-9 {
                continue;
            }
            assert!(w.dot(glam::DVec3::from(n[idx[0]])) > 0.0, "face {f}");
        }
    }
}
