//! The float64 reference of the roughness export (SPEC section 8), shared by lean-core's
//! layout tests and leanbake's bake tests (included by `#[path]`): the moments of every
//! level box-filtered from the level-0 normals with this file's own area weights (and the
//! roughness map's fourth power alike), the formulas applied. Nothing here calls the code
//! under test.
#![allow(dead_code)]

use glam::Vec3;

/// Weights of fine texels under coarse texel `i` (of `d`) along an axis of `s` fine texels:
/// the overlap of `[j, j + 1)` with `[i s / d, (i + 1) s / d)`, over the coarse width.
pub fn weights(s: usize, d: usize, i: usize) -> Vec<(usize, f64)> {
    let (lo, hi) = (
        i as f64 * s as f64 / d as f64,
        (i + 1) as f64 * s as f64 / d as f64,
    );
    (0..s)
        .filter_map(|j| {
            let overlap = hi.min(j as f64 + 1.0) - lo.max(j as f64);
            (overlap > 1e-12).then(|| (j, overlap / (hi - lo)))
        })
        .collect()
}

/// Per texel `[bx, by, mxx, myy, r^4]`, one level from the level above (`w` x `h`).
pub fn filter(src: &[[f64; 5]], w: usize, h: usize) -> (Vec<[f64; 5]>, usize, usize) {
    let (dw, dh) = ((w / 2).max(1), (h / 2).max(1));
    let mut out = Vec::new();
    for y in 0..dh {
        for x in 0..dw {
            let mut acc = [0.0; 5];
            for (fy, wy) in weights(h, dh, y) {
                for (fx, wx) in weights(w, dw, x) {
                    for c in 0..5 {
                        acc[c] += wy * wx * src[fy * w + fx][c];
                    }
                }
            }
            out.push(acc);
        }
    }
    (out, dw, dh)
}

/// Every level's `[bx, by, mxx, myy, r^4]` per texel, level 0 first.
pub fn reference_levels(normals: &[Vec3], rough: &[f64], w: usize, h: usize) -> Vec<Vec<[f64; 5]>> {
    let mut level: Vec<[f64; 5]> = normals
        .iter()
        .zip(rough)
        .map(|(n, r)| {
            let (bx, by) = (n.x as f64 / n.z as f64, n.y as f64 / n.z as f64);
            [bx, by, bx * bx, by * by, r.powi(4)]
        })
        .collect();
    let (mut w, mut h) = (w, h);
    let mut out = vec![level.clone()];
    while w > 1 || h > 1 {
        (level, w, h) = filter(&level, w, h);
        out.push(level.clone());
    }
    out
}

/// The roughness reference: per level, `(normal, roughness, M.xx + M.yy)` per texel.
pub type Texel = ([f64; 3], f64, f64);

pub fn reference(normals: &[Vec3], rough: &[f64], w: usize, h: usize) -> Vec<Vec<Texel>> {
    reference_levels(normals, rough, w, h)
        .into_iter()
        .map(|level| {
            level
                .iter()
                .map(|t| {
                    let var = ((t[2] - t[0] * t[0]).max(0.0) + (t[3] - t[1] * t[1]).max(0.0)) / 2.0;
                    let r = (t[4] + 2.0 * var).powf(0.25).min(1.0);
                    let len = (t[0] * t[0] + t[1] * t[1] + 1.0).sqrt();
                    ([t[0] / len, t[1] / len, 1.0 / len], r, t[2] + t[3])
                })
                .collect()
        })
        .collect()
}

/// How far a chain of precision `eps` can put the roughness from the exact value at a texel
/// whose `M.xx + M.yy` is `m`: the chain's rounding of `M - B^2` (a few ulps of `M`) goes
/// through the fourth root, which is steep where the true `alpha^2` is near 0. An f32 chain
/// can be 0.03 off a zero base roughness at slopes near 1; an f64 chain 2e-4.
pub fn rounding_bound(eps: f64, m: f64) -> f64 {
    (16.0 * eps * m).powf(0.25)
}
