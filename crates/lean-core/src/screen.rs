//! CPU references of the screen-space passes (`shaders/lean/blur.wgsl`): the separable
//! bilateral blur and the sum-of-Gaussians cascade, on plain float images.

/// A float image with `C` channels per pixel, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct Image<const C: usize> {
    pub width: usize,
    pub height: usize,
    pub data: Vec<[f32; C]>,
}

/// What the blur needs per pixel besides the values: linear depth and whether it scatters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Surface {
    pub depth: f32,
    pub scatters: bool,
}

/// One pass of `blur.wgsl` (`fs_blur`): taps at `k * step_px` (rounded to whole pixels,
/// clamped to the image) for `k = -half_taps..=half_taps` along `dir`, weight
/// `gauss(k step, sigma) * exp(-(dz sensitivity)^2 / 2)`, non-scattering taps dropped,
/// weights renormalised, non-scattering centres passed through.
#[allow(clippy::too_many_arguments)]
pub fn bilateral_pass<const C: usize>(
    src: &Image<C>,
    surf: &[Surface],
    dir: (i64, i64),
    sigma_px: f32,
    step_px: f32,
    half_taps: u32,
    sensitivity: f32,
) -> Image<C> {
    let (w, h) = (src.width as i64, src.height as i64);
    let mut out = src.clone();
    for y in 0..h {
        for x in 0..w {
            let i = (y * w + x) as usize;
            if !surf[i].scatters {
                continue;
            }
            let zc = surf[i].depth;
            let mut acc = [0.0f32; C];
            let mut wsum = 0.0f32;
            for k in -(half_taps as i64)..=half_taps as i64 {
                let d = k as f32 * step_px;
                let o = d.round() as i64;
                let (qx, qy) = (
                    (x + o * dir.0).clamp(0, w - 1),
                    (y + o * dir.1).clamp(0, h - 1),
                );
                let j = (qy * w + qx) as usize;
                if !surf[j].scatters {
                    continue;
                }
                let dz = (surf[j].depth - zc) * sensitivity;
                let wt = (-0.5 * d * d / (sigma_px * sigma_px).max(1e-12)).exp()
                    * (-0.5 * dz * dz).exp();
                for (a, v) in acc.iter_mut().zip(src.data[j]) {
                    *a += wt * v;
                }
                wsum += wt;
            }
            out.data[i] = acc.map(|a| a / wsum);
        }
    }
    out
}

/// The cascade of the runtime on one image: `identity` weights times the input, plus for each
/// `(sigma_px, weights)` the running image blurred horizontally then vertically (each blur
/// widening the previous one), weighted per channel. Taps: `2 half_taps + 1`, `3 sigma` reach.
pub fn cascade<const C: usize>(
    src: &Image<C>,
    surf: &[Surface],
    identity: [f32; C],
    steps: &[(f32, [f32; C])],
    half_taps: u32,
    sensitivity: f32,
) -> Image<C> {
    let mut acc = Image {
        width: src.width,
        height: src.height,
        data: src
            .data
            .iter()
            .map(|p| std::array::from_fn(|c| p[c] * identity[c]))
            .collect(),
    };
    let mut cur = src.clone();
    for &(sigma, weights) in steps {
        let step = if half_taps > 0 {
            3.0 * sigma / half_taps as f32
        } else {
            0.0
        };
        let tmp = bilateral_pass(&cur, surf, (1, 0), sigma, step, half_taps, sensitivity);
        cur = bilateral_pass(&tmp, surf, (0, 1), sigma, step, half_taps, sensitivity);
        for (a, p) in acc.data.iter_mut().zip(&cur.data) {
            for ((a, p), w) in a.iter_mut().zip(p).zip(weights) {
                *a += w * p;
            }
        }
    }
    acc
}

/// Jimenez et al. 2009's 7-tap kernel (SPEC 7): weights at offsets -1..1 of the step.
pub const JIMENEZ_WEIGHTS: [f32; 7] = [0.006, 0.061, 0.242, 0.382, 0.242, 0.061, 0.006];
/// Tap offsets in units of the step.
pub const JIMENEZ_OFFSETS: [f32; 7] = [-1.0, -0.6667, -0.3333, 0.0, 0.3333, 0.6667, 1.0];

/// Bilinear fetch at pixel-space position `p` (pixel centres at +0.5), clamped to the edge:
/// what a linear sampler returns.
fn bilinear<const C: usize>(img: &Image<C>, p: (f32, f32)) -> [f32; C] {
    let (w, h) = (img.width as i64, img.height as i64);
    let (fx, fy) = (p.0 - 0.5, p.1 - 0.5);
    let (x0, y0) = (fx.floor(), fy.floor());
    let (tx, ty) = (fx - x0, fy - y0);
    let at = |x: i64, y: i64| img.data[(y.clamp(0, h - 1) * w + x.clamp(0, w - 1)) as usize];
    let (x0, y0) = (x0 as i64, y0 as i64);
    let (a, b, c, d) = (
        at(x0, y0),
        at(x0 + 1, y0),
        at(x0, y0 + 1),
        at(x0 + 1, y0 + 1),
    );
    std::array::from_fn(|k| {
        (a[k] * (1.0 - tx) + b[k] * tx) * (1.0 - ty) + (c[k] * (1.0 - tx) + d[k] * tx) * ty
    })
}

/// One pass of `jimenez.wgsl`'s Jimenez blur on a colour image whose alpha is the SSS strength
/// (`fs_blur_color`): step `dir * strength * width_px / depth` pixels, taps bilinear, taps across
/// a depth difference lerped back to the centre by `min(0.0125 correction |dz|, 1)`. `depth` is
/// linear depth per pixel (0: nothing drawn).
pub fn jimenez_pass(
    src: &Image<4>,
    depth: &[f32],
    dir: (f32, f32),
    width_px: f32,
    correction: f32,
) -> Image<4> {
    let (w, h) = (src.width, src.height);
    let mut out = src.clone();
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            let (centre, dc) = (src.data[i], depth[i]);
            if centre[3] <= 0.0 || dc <= 0.0 {
                continue;
            }
            let step = (
                dir.0 * centre[3] * width_px / dc,
                dir.1 * centre[3] * width_px / dc,
            );
            let frag = (x as f32 + 0.5, y as f32 + 0.5);
            let mut acc = centre.map(|v| v * JIMENEZ_WEIGHTS[3]);
            for k in (0..7).filter(|&k| k != 3) {
                let p = (
                    frag.0 + JIMENEZ_OFFSETS[k] * step.0,
                    frag.1 + JIMENEZ_OFFSETS[k] * step.1,
                );
                let tap = bilinear(src, p);
                let (qx, qy) = (
                    (p.0 as i64).clamp(0, w as i64 - 1),
                    (p.1 as i64).clamp(0, h as i64 - 1),
                );
                let s = (0.0125 * correction * (dc - depth[qy as usize * w + qx as usize]).abs())
                    .min(1.0);
                for c in 0..4 {
                    acc[c] += JIMENEZ_WEIGHTS[k] * (tap[c] + (centre[c] - tap[c]) * s);
                }
            }
            acc[3] = centre[3];
            out.data[i] = acc;
        }
    }
    out
}
