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

/// Where one separable blur of standard deviation `sigma` pixels samples, and how it weighs
/// its taps: `2 half_taps + 1` taps at the whole-pixel offsets `o = round(k step)`,
/// `step = max(3 sigma / half_taps, 1)` (three standard deviations of reach, never two taps
/// on one pixel), each weighted `exp(-o^2 / 2 s^2)` at the offset it samples, with `s` chosen
/// so that the renormalised taps have variance `sigma^2`. Weighing a tap by the unrounded
/// `k step` it stands for, as blurs here did before, gives a pixel the weight of a distance it
/// is not at (at 9 taps a 0.68-pixel blur put the weights of 0.51 and 1.02 pixels both on
/// pixel 1); and the 3-sigma truncation alone shrinks a Gaussian's variance by 2.7%, which a
/// cascade of blurs accumulates. Matching the variance makes every blur, and so the cascade
/// (variances add), as wide as the profile says.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BlurTaps {
    pub half_taps: u32,
    pub step_px: f32,
    /// The `s` of the weights (0: no blur).
    pub weight_sigma_px: f32,
}

impl BlurTaps {
    pub fn new(sigma_px: f32, half_taps: u32) -> Self {
        if half_taps == 0 || sigma_px.is_nan() || sigma_px <= 0.0 {
            return Self {
                half_taps: 0,
                step_px: 0.0,
                weight_sigma_px: 0.0,
            };
        }
        let step = (3.0 * sigma_px / half_taps as f32).max(1.0);
        let offsets: Vec<f64> = (0..=half_taps as i64)
            .map(|k| (k as f32 * step).round() as f64)
            .collect();
        // The taps' variance for weight width `s` (symmetric: the offsets >= 0 suffice).
        let variance = |s: f64| {
            let (mut num, mut den) = (0.0, 0.0);
            for (i, o) in offsets.iter().enumerate() {
                let g = (-o * o / (2.0 * s * s)).exp() * if i == 0 { 1.0 } else { 2.0 };
                num += g * o * o;
                den += g;
            }
            num / den
        };
        let target = (sigma_px as f64).powi(2);
        // The variance rises with s, from 0 to the offsets' own spread (at least 3 sigma^2
        // for 3 sigma of reach): bisect in log s.
        let (mut lo, mut hi) = ((sigma_px as f64) * 1e-2, (sigma_px as f64) * 1e2);
        for _ in 0..80 {
            let mid = (lo * hi).sqrt();
            if variance(mid) < target {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Self {
            half_taps,
            step_px: step,
            weight_sigma_px: (lo * hi).sqrt() as f32,
        }
    }
}

/// One pass of `blur.wgsl` (`fs_blur`): the taps of `taps` ([`BlurTaps`]) along `dir`,
/// clamped to the image, weight `gauss(o, s) * exp(-(dz sensitivity)^2 / 2)`,
/// non-scattering taps dropped, weights renormalised, non-scattering centres passed through.
pub fn bilateral_pass<const C: usize>(
    src: &Image<C>,
    surf: &[Surface],
    dir: (i64, i64),
    taps: BlurTaps,
    sensitivity: f32,
) -> Image<C> {
    let BlurTaps {
        half_taps,
        step_px,
        weight_sigma_px: sigma_px,
    } = taps;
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
                let o = (k as f32 * step_px).round() as i64;
                let d = o as f32;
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
/// widening the previous one), weighted per channel. Taps: [`BlurTaps`] of `half_taps`.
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
        let taps = BlurTaps::new(sigma, half_taps);
        let tmp = bilateral_pass(&cur, surf, (1, 0), taps, sensitivity);
        cur = bilateral_pass(&tmp, surf, (0, 1), taps, sensitivity);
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
