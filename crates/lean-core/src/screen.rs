//! CPU references of the screen-space passes (`shaders/lean/blur.wgsl`,
//! `shaders/lean/jimenez.wgsl`): the separable bilateral blur, the sum-of-Gaussians cascade
//! and Jimenez's blur, on plain float images, with their kernels laid out in pixels (the
//! thesis's) or in millimetres on the surface ([`SurfaceMetric`]).

/// A float image with `C` channels per pixel, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct Image<const C: usize> {
    pub width: usize,
    pub height: usize,
    pub data: Vec<[f32; C]>,
}

/// What the blur needs per pixel besides the values: linear depth, its screen derivatives
/// and whether it scatters (the G-buffer's surface target: depth, gradient, flags).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Surface {
    pub depth: f32,
    /// d(depth)/dx and d(depth)/dy per pixel (x right, y down), the drawn triangle's own.
    pub gradient: [f32; 2],
    pub scatters: bool,
}

impl Surface {
    /// A pixel of a surface facing the camera (no depth gradient).
    pub fn facing(depth: f32, scatters: bool) -> Self {
        Self {
            depth,
            gradient: [0.0, 0.0],
            scatters,
        }
    }
}

/// The camera's rays and the focus depth, which lay a blur's kernel in millimetres on the
/// surface: a profile is `sss_strength` pixels a millimetre on a surface facing the camera at
/// the focus depth, so at a pixel whose step along an axis spans `span` world units where
/// that surface's step spans `focus_span`, the kernel is `focus_span / span` times as wide
/// along that axis. A tilted surface is compressed on screen across its tilt, and its kernel
/// with it; a farther one is smaller on screen, and its kernel with it (Jimenez's 1/depth).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceMetric {
    /// The view-space ray through pixel position `p` at linear depth 1 is
    /// `(p.x rays[0] + rays[2], p.y rays[1] + rays[3], -1)` (pixel centres at +0.5, y down).
    pub rays: [f32; 4],
    /// The depth at which the profile's pixel scale holds.
    pub focus: f32,
}

impl SurfaceMetric {
    /// The rays of a perspective projection of vertical field of view `fov_y` on a `w` x `h`
    /// frame, centred (a projection matrix's own: `pixel_rays` in functions.wgsl).
    pub fn centred(fov_y: f32, (w, h): (u32, u32), focus: f32) -> Self {
        let k = 2.0 * (fov_y / 2.0).tan() / h as f32;
        Self {
            rays: [k, -k, -0.5 * w as f32 * k, 0.5 * h as f32 * k],
            focus,
        }
    }

    /// The rays of projection matrix `proj` (columns, as WGSL indexes them) on a `w` x `h`
    /// frame: `pixel_rays` in functions.wgsl, under any sub-pixel shift of the projection.
    pub fn of_projection(proj: [[f32; 4]; 4], (w, h): (u32, u32), focus: f32) -> Self {
        Self {
            rays: [
                2.0 / (w as f32 * proj[0][0]),
                -2.0 / (h as f32 * proj[1][1]),
                (proj[2][0] - 1.0) / proj[0][0],
                (proj[2][1] + 1.0) / proj[1][1],
            ],
            focus,
        }
    }

    /// World length of one pixel step along `dir` (a unit axis) on the surface at pixel
    /// centre `p`: the derivative of the position `depth * ray(p)` along `dir`.
    pub fn span(&self, p: (f32, f32), s: &Surface, dir: (f32, f32)) -> f32 {
        let r = [
            p.0 * self.rays[0] + self.rays[2],
            p.1 * self.rays[1] + self.rays[3],
            -1.0,
        ];
        let g = s.gradient[0] * dir.0 + s.gradient[1] * dir.1;
        let dr = [dir.0 * self.rays[0], dir.1 * self.rays[1], 0.0];
        let d: [f32; 3] = std::array::from_fn(|i| g * r[i] + s.depth * dr[i]);
        (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
    }

    /// How much wider than at the focus depth, facing the camera, a kernel along `dir` is at
    /// pixel centre `p` (`focus_span / span`; 0 where the surface is edge-on).
    pub fn scale(&self, p: (f32, f32), s: &Surface, dir: (f32, f32)) -> f32 {
        let focus_span = self.focus * (dir.0 * self.rays[0] + dir.1 * self.rays[1]).abs();
        let span = self.span(p, s, dir);
        if span > 0.0 && span.is_finite() {
            focus_span / span
        } else {
            0.0
        }
    }
}

/// Where a blur's kernel lives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum KernelSpace {
    /// The thesis's: a fixed number of pixels (LBB), or pixels scaled by 1/depth (Jimenez).
    Screen,
    /// Millimetres on the surface, per axis ([`SurfaceMetric`]); depth differences are taken
    /// from the surface's own plane, so a slope is not mistaken for a step.
    Surface(SurfaceMetric),
}

/// Where one separable blur of standard deviation `sigma` pixels samples, and how it weighs
/// its taps: `2 half_taps + 1` taps at the whole-pixel offsets `o = round(k step)` (ties to
/// even, as WGSL's `round`),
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
    /// The centre tap's weight (1: a sampled Gaussian; [`BlurTaps::local`] sets it).
    pub centre_weight: f32,
}

impl BlurTaps {
    pub fn new(sigma_px: f32, half_taps: u32) -> Self {
        if half_taps == 0 || sigma_px.is_nan() || sigma_px <= 0.0 {
            return Self {
                half_taps: 0,
                step_px: 0.0,
                weight_sigma_px: 0.0,
                centre_weight: 1.0,
            };
        }
        let step = (3.0 * sigma_px / half_taps as f32).max(1.0);
        let offsets: Vec<f64> = (0..=half_taps as i64)
            .map(|k| (k as f32 * step).round_ties_even() as f64)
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
            centre_weight: 1.0,
        }
    }
}

impl BlurTaps {
    /// The taps of a blur of `sigma_px` as the shaders build them per pixel where the kernel
    /// follows the surface (`local_taps` in functions.wgsl, in f32 as there): taps a whole
    /// number of pixels apart, `step = max(ceil(3 sigma / half_taps), 1)` (at least three
    /// standard deviations of reach, evenly spaced: rounding `k step` to whole pixels, as
    /// [`BlurTaps::new`] does, crowds or spreads them unevenly), the weights
    /// `exp(-o^2 / 2 sigma^2)`, and instead of a search for the width that gives the taps the
    /// blur's variance, the centre tap's weight set so that they have it exactly: with the
    /// others' mass `m` and second moment `q`, `(q / sigma^2) - m`. With that reach the others'
    /// own spread exceeds `sigma^2`, so the weight is positive, and for blurs of a pixel or more
    /// within 0.8-1 of the sampled Gaussian's (tested): `half_taps` exponentials a pixel, where a
    /// search for the width cost three times as many. At most 0.1 px: no blur.
    pub fn local(sigma_px: f32, half_taps: u32) -> Self {
        if half_taps == 0 || sigma_px.is_nan() || sigma_px <= LOCAL_MIN_SIGMA_PX {
            return Self::new(0.0, 0);
        }
        let step = (3.0 * sigma_px / half_taps as f32).ceil().max(1.0);
        let (mut moment, mut mass) = (0.0f32, 0.0f32);
        for k in 1..=half_taps {
            let o = (k as f32 * step).round_ties_even();
            let g = (-0.5 * o * o / (sigma_px * sigma_px)).exp();
            moment += 2.0 * g * o * o;
            mass += 2.0 * g;
        }
        Self {
            half_taps,
            step_px: step,
            weight_sigma_px: sigma_px,
            centre_weight: (moment / (sigma_px * sigma_px) - mass).max(0.0),
        }
    }

    /// The variance of these taps' renormalised weights (pixels^2): what a blur with them
    /// spreads a point by.
    pub fn variance(&self) -> f64 {
        let s = self.weight_sigma_px as f64;
        if self.half_taps == 0 || s <= 0.0 {
            return 0.0;
        }
        let (mut num, mut den) = (0.0, self.centre_weight as f64);
        for k in 1..=self.half_taps {
            let o = (k as f32 * self.step_px).round_ties_even() as f64;
            let g = (-0.5 * o * o / (s * s)).exp();
            num += 2.0 * g * o * o;
            den += 2.0 * g;
        }
        num / den
    }
}

/// At most this many pixels a surface-following kernel does not blur (its nearest taps would
/// weigh under 0.5%, and their weights underflow soon below).
pub const LOCAL_MIN_SIGMA_PX: f32 = 0.1;

/// One separable bilateral blur: its standard deviation in pixels (at the focus depth,
/// facing the camera, where the kernel follows the surface), taps each side, and the depth
/// sensitivity of its weights (per scene unit).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bilateral {
    pub sigma_px: f32,
    pub half_taps: u32,
    pub sensitivity: f32,
}

/// One pass of `blur.wgsl` (`fs_blur`) along `dir`: at each scattering pixel, the taps of
/// [`BlurTaps::new`] (the kernel in pixels) or [`BlurTaps::local`] of the pixel's own width
/// (the kernel on the surface), clamped to the image, weight `gauss(o, s) * exp(-(dz
/// sensitivity)^2 / 2)` with `dz` the depth difference (from the centre's plane, on the
/// surface), non-scattering taps dropped, weights renormalised, non-scattering centres passed
/// through.
pub fn bilateral_pass<const C: usize>(
    src: &Image<C>,
    surf: &[Surface],
    dir: (i64, i64),
    blur: Bilateral,
    kernel: KernelSpace,
) -> Image<C> {
    let screen_taps = BlurTaps::new(blur.sigma_px, blur.half_taps);
    let (w, h) = (src.width as i64, src.height as i64);
    let axis = (dir.0 as f32, dir.1 as f32);
    let mut out = src.clone();
    for y in 0..h {
        for x in 0..w {
            let i = (y * w + x) as usize;
            if !surf[i].scatters {
                continue;
            }
            let centre = surf[i];
            let (taps, slope) = match kernel {
                KernelSpace::Screen => (screen_taps, 0.0),
                KernelSpace::Surface(m) => {
                    let p = (x as f32 + 0.5, y as f32 + 0.5);
                    let scale = m.scale(p, &centre, axis);
                    (
                        BlurTaps::local(blur.sigma_px * scale, blur.half_taps),
                        centre.gradient[0] * axis.0 + centre.gradient[1] * axis.1,
                    )
                }
            };
            let BlurTaps {
                half_taps,
                step_px,
                weight_sigma_px: sigma_px,
                centre_weight,
            } = taps;
            let mut acc = [0.0f32; C];
            let mut wsum = 0.0f32;
            for k in -(half_taps as i64)..=half_taps as i64 {
                let o = (k as f32 * step_px).round_ties_even() as i64;
                let d = o as f32;
                let (qx, qy) = (
                    (x + o * dir.0).clamp(0, w - 1),
                    (y + o * dir.1).clamp(0, h - 1),
                );
                let j = (qy * w + qx) as usize;
                if !surf[j].scatters {
                    continue;
                }
                // On the surface, the depth the centre's plane has at the tap is no step.
                let along = ((qx - x) * dir.0 + (qy - y) * dir.1) as f32;
                let dz = (surf[j].depth - centre.depth - along * slope) * blur.sensitivity;
                let spatial = if k == 0 {
                    centre_weight
                } else {
                    (-0.5 * d * d / (sigma_px * sigma_px).max(1e-12)).exp()
                };
                let wt = spatial * (-0.5 * dz * dz).exp();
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
/// widening the previous one), weighted per channel. Each blur is a [`bilateral_pass`] of
/// `half_taps` taps each side in `kernel`'s space.
pub fn cascade<const C: usize>(
    src: &Image<C>,
    surf: &[Surface],
    identity: [f32; C],
    steps: &[(f32, [f32; C])],
    (half_taps, sensitivity): (u32, f32),
    kernel: KernelSpace,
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
        let blur = Bilateral {
            sigma_px: sigma,
            half_taps,
            sensitivity,
        };
        let tmp = bilateral_pass(&cur, surf, (1, 0), blur, kernel);
        cur = bilateral_pass(&tmp, surf, (0, 1), blur, kernel);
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
/// (`fs_blur_color`): step `dir * strength * width_px / depth` pixels (in pixels: the thesis's)
/// or `dir * strength * width_px * scale / focus` ([`SurfaceMetric::scale`]: on the surface,
/// which is the same facing the camera), taps bilinear, taps across a depth difference lerped
/// back to the centre by `min(0.0125 correction |dz|, 1)`, `dz` taken from the centre's plane
/// on the surface. A pixel of depth 0 has nothing drawn.
pub fn jimenez_pass(
    src: &Image<4>,
    surf: &[Surface],
    dir: (f32, f32),
    (width_px, correction): (f32, f32),
    kernel: KernelSpace,
) -> Image<4> {
    let (w, h) = (src.width, src.height);
    let mut out = src.clone();
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            let (centre, c) = (src.data[i], surf[i]);
            if centre[3] <= 0.0 || c.depth <= 0.0 {
                continue;
            }
            let frag = (x as f32 + 0.5, y as f32 + 0.5);
            let (reach, slope) = match kernel {
                KernelSpace::Screen => (1.0 / c.depth, [0.0, 0.0]),
                KernelSpace::Surface(m) => (m.scale(frag, &c, dir) / m.focus, c.gradient),
            };
            let step = (
                dir.0 * centre[3] * width_px * reach,
                dir.1 * centre[3] * width_px * reach,
            );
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
                let planar =
                    (qx as f32 + 0.5 - frag.0) * slope[0] + (qy as f32 + 0.5 - frag.1) * slope[1];
                let dz = surf[qy as usize * w + qx as usize].depth - c.depth - planar;
                let s = (0.0125 * correction * dz.abs()).min(1.0);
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
