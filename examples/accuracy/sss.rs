//! ACCURACY.md's scattering section: the separable cascade against a brute-force 2D
//! convolution of the full profile on a flat plane, for skin and marble.

use std::fmt::Write as _;
use std::time::Instant;

use lean_core::profile::Profile;
use lean_core::screen::{self, Image, KernelSpace, Surface};

/// `erf` to 1.2e-7 (Numerical Recipes' Chebyshev fit of `erfc`).
fn erf(x: f64) -> f64 {
    let t = 1.0 / (1.0 + 0.5 * x.abs());
    let poly = -x * x - 1.26551223
        + t * (1.00002368
            + t * (0.37409196
                + t * (0.09678418
                    + t * (-0.18628806
                        + t * (0.27886187
                            + t * (-1.13520398
                                + t * (1.48851587 + t * (-0.82215223 + t * 0.17087277))))))));
    let erfc = t * poly.exp();
    if x >= 0.0 { 1.0 - erfc } else { erfc - 1.0 }
}

/// The reference: the image as piecewise-constant pixels convolved with the continuous
/// profile, sampled at pixel centres. Each Gaussian is separable, so its exact 2D convolution
/// is two 1D ones, with each pixel's weight the Gaussian's mass over that pixel (`erf`
/// differences), out to 5 standard deviations (mass lost: 6e-7), clamped to the edge as the
/// runtime clamps; the Gaussians' results are summed with their weights. A Gaussian under
/// half a pixel is the identity, as in the profile the cascade runs
/// (`Profile::for_pixel_scale`).
fn brute_force(img: &Image<3>, profile: &Profile, pixel_mm: f64) -> Image<3> {
    let (w, h) = (img.width as i64, img.height as i64);
    let mut out = vec![[0.0f64; 3]; img.data.len()];
    let at = |x: i64, y: i64| (y.clamp(0, h - 1) * w + x.clamp(0, w - 1)) as usize;
    for g in &profile.gaussians {
        let s = g.variance.sqrt() / pixel_mm;
        let kernel: Vec<f64> = if s < 0.5 {
            vec![1.0]
        } else {
            let r = (5.0 * s).ceil() as i64;
            let mass = |d: f64| 0.5 * (1.0 + erf(d / (s * std::f64::consts::SQRT_2)));
            let k: Vec<f64> = (-r..=r)
                .map(|d| mass(d as f64 + 0.5) - mass(d as f64 - 0.5))
                .collect();
            let sum: f64 = k.iter().sum();
            k.iter().map(|v| v / sum).collect()
        };
        let r = (kernel.len() / 2) as i64;
        let blur = |src: &dyn Fn(i64, i64) -> [f64; 3], dir: (i64, i64)| -> Vec<[f64; 3]> {
            (0..h)
                .flat_map(|y| (0..w).map(move |x| (x, y)))
                .map(|(x, y)| {
                    let mut acc = [0.0f64; 3];
                    for (i, k) in kernel.iter().enumerate() {
                        let o = i as i64 - r;
                        let p = src(x + o * dir.0, y + o * dir.1);
                        for c in 0..3 {
                            acc[c] += k * p[c];
                        }
                    }
                    acc
                })
                .collect()
        };
        let rows = blur(&|x, y| img.data[at(x, y)].map(|v| v as f64), (1, 0));
        let both = blur(&|x, y| rows[at(x, y)], (0, 1));
        for (o, b) in out.iter_mut().zip(both) {
            for c in 0..3 {
                o[c] += g.weights[c] * b[c];
            }
        }
    }
    Image {
        width: img.width,
        height: img.height,
        data: out.iter().map(|p| p.map(|v| v as f32)).collect(),
    }
}

/// Relative L2 distance of `a` from `b`, over the pixels at least `margin` from every edge.
fn rel_l2(a: &Image<3>, b: &Image<3>, margin: usize) -> f64 {
    let (mut num, mut den) = (0.0f64, 0.0f64);
    for y in margin..a.height - margin {
        for x in margin..a.width - margin {
            let i = y * a.width + x;
            for c in 0..3 {
                num += (a.data[i][c] as f64 - b.data[i][c] as f64).powi(2);
                den += (b.data[i][c] as f64).powi(2);
            }
        }
    }
    (num / den).sqrt()
}

pub fn sss_section(out: &mut String) {
    let (w, h) = (480usize, 480usize);
    let img = Image {
        width: w,
        height: h,
        data: (0..w * h)
            .map(|i| {
                if ((i % w) / 6 + (i / w) / 6) % 2 == 0 {
                    [0.9, 0.7, 0.6]
                } else {
                    [0.1, 0.15, 0.3]
                }
            })
            .collect::<Vec<[f32; 3]>>(),
    };
    let surf = vec![Surface::facing(1.0, true); w * h];
    let _ = writeln!(
        out,
        "\n## Subsurface scattering: separable cascade against brute force\n"
    );
    let _ = writeln!(
        out,
        "A 480x480 checker (6-pixel squares) on a flat plane facing the camera, convolved (a) exactly with the profile the cascade runs (`Profile::for_pixel_scale` of the budget: each Gaussian's mass over each pixel, separably, to 5 standard deviations) and (b) by the separable cascade the shaders run (`lean_core::screen::cascade`, a CPU twin of `blur.wgsl`, tested against the GPU in `crates/lean-runtime/tests/gpu.rs`). Error: relative L2, over the whole image and over the interior (pixels at least 3 standard deviations of the whole profile from every edge, at most 200), where the edges' clamping does not reach. Times: this CPU, single-threaded, release build.\n\nWhat was wrong before (the errors plateaued near 2% for skin and rose and fell with the taps for marble): (1) each tap was weighted for the unrounded distance `k step` it stood for, not the whole-pixel offset it sampled (at 9 taps a 0.68-pixel blur put the weights of 0.51 and 1.02 pixels both on pixel 1), and the 3-sigma truncation shrank each blur's variance by 2.7%: blurs now sample whole pixels at least one apart and weigh them by their offsets, with a width that gives the taps exactly the blur's variance (`lean_core::screen::BlurTaps`, the shaders likewise); (2) the test image was 96 pixels wide against skin's widest blur of 73 pixels, so most of it was edge, where clamping each blur to the edge differs from clamping the whole kernel once: the image is now 480 pixels wide and the interior is reported; (3) the old reference point-sampled the Gaussians and normalised only their sum, giving the narrow ones a few percent too much weight: it now integrates each over the pixel.\n"
    );
    for (name, profile, pixel_mm) in [
        ("skin (d'Eon)", Profile::skin(), 1.0 / 31.5),
        (
            "marble (6 Gaussians fitted to Jensen's dipole)",
            Profile::marble(6).profile,
            0.5,
        ),
    ] {
        let _ = writeln!(
            out,
            "### {name}, {pixel_mm:.4} mm per pixel\n\n| Gaussians kept (budget) | taps | blurs | error (image) | error (interior) | cascade ms |\n|---|---|---|---|---|---|"
        );
        for budget in [0.0, 0.02, 0.1] {
            // The cascade the runtime runs, without its limit on the number of blurs.
            let c = profile.cascade(pixel_mm, budget, usize::MAX);
            let identity = c.identity.map(|w| w as f32);
            let steps: Vec<(f32, [f32; 3])> = c
                .steps
                .iter()
                .map(|st| {
                    (
                        (st.width_mm / pixel_mm) as f32,
                        st.weights.map(|v| v as f32),
                    )
                })
                .collect();
            let kept = steps.len() + c.identity.iter().any(|&w| w != 0.0) as usize;
            let reference = brute_force(
                &img,
                &profile.for_pixel_scale(pixel_mm, budget).profile,
                pixel_mm,
            );
            let total_px = profile.widest_sigma().max(0.0) / pixel_mm;
            let margin = ((3.0 * total_px).ceil() as usize).min(200);
            for taps in [3u32, 5, 7, 9, 13, 17, 25] {
                let t = Instant::now();
                let got = screen::cascade(
                    &img,
                    &surf,
                    identity,
                    &steps,
                    (taps / 2, 0.0),
                    KernelSpace::Screen,
                );
                let ms = t.elapsed().as_secs_f64() * 1000.0;
                let _ = writeln!(
                    out,
                    "| {kept} ({budget}) | {taps} | {} | {:.4} | {:.4} | {ms:.1} |",
                    steps.len(),
                    rel_l2(&got, &reference, 0),
                    rel_l2(&got, &reference, margin)
                );
            }
        }
        let _ = writeln!(out);
    }
    let _ = writeln!(
        out,
        "### Gaussians the fitter keeps per pixel size (budget 0.02)\n\n| mm per pixel | skin: Gaussians (blurs) | marble: Gaussians (blurs) |\n|---|---|---|"
    );
    let marble = Profile::marble(6).profile;
    for px in [0.005, 0.01, 0.03, 0.1, 0.3, 1.0, 3.0] {
        let (s, m) = (
            Profile::skin().for_pixel_scale(px, 0.02),
            marble.for_pixel_scale(px, 0.02),
        );
        let _ = writeln!(
            out,
            "| {px} | {} ({}) | {} ({}) |",
            s.profile.gaussians.len(),
            s.profile.cascade_widths().len(),
            m.profile.gaussians.len(),
            m.profile.cascade_widths().len()
        );
    }
    let _ = writeln!(
        out,
        "\n### Marble: Gaussians fitted to the dipole\n\nJensen et al. 2001's dipole with their marble parameters, 0-60 mm, fitted by `lean_core::profile::fit_sequence`: variances shared by RGB, weights per channel non-negative and summing to 1 (the profile conserves energy), minimising the 2D error. Each count grows from the one before, so the error never rises with the count (a greedy merge of an over-complete grid before this fitter gave 0.4946, 0.4998 and 0.1589 for 2, 3 and 4 Gaussians). Errors, largest over RGB: *2D*, the relative L2 distance of the kernels, `int (R - F)^2 r dr`, what the image differs by and what the pixel-scale budget above measures; *r R(r)*, the relative L2 distance of `r R(r)`, which weighs what a blur spreads far from the centre.\n\n| Gaussians | 2D error | r R(r) error |\n|---|---|---|"
    );
    for (k, f) in Profile::marble_fits(8).iter().enumerate() {
        let _ = writeln!(
            out,
            "| {} | {:.4} | {:.4} |",
            k + 1,
            f.area_error,
            f.radial_error
        );
    }
}
