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
