//! The diffusion profile applied in a surface's own metric: the reference the screen-space
//! blurs are judged against (docs/RESULTS.md, "Scattering against a surface reference").
//!
//! The surface is a flat patch sampled on a grid of texels, each holding the light that
//! enters it (radiance before scattering), constant over the texel. Its scattered light at a
//! texel centre is the profile `R` integrated against that piecewise-constant field, in
//! millimetres on the surface, not in pixels on the screen: a Gaussian's weight on a texel is
//! the exact integral of the Gaussian over the texel (a difference of error functions), so a
//! Gaussian narrower than a texel neither vanishes nor spikes. A sum of Gaussians is exactly
//! separable, so each Gaussian is two 1D passes. Nothing lies beyond the patch's edge: light
//! that would scatter in from outside is absent and light scattering out is lost, as for a
//! real patch with nothing around it (the screen-space blurs instead renormalise over the
//! pixels they keep, so near an edge the two answer different questions).

use rayon::prelude::*;

use super::Profile;
use crate::screen::Image;

/// How far a Gaussian's taps reach, in standard deviations (its tail beyond holds under
/// 6e-7 of its weight).
const REACH_SIGMAS: f64 = 5.0;

/// `profile` applied to `light` (a patch of `texel_mm` x `texel_mm[1]` millimetre texels):
/// the scattered light at every texel centre, per channel the sum over the profile's
/// Gaussians of its weight times the Gaussian-filtered channel.
pub fn scatter(profile: &Profile, light: &Image<3>, texel_mm: [f64; 2]) -> Image<3> {
    let (w, h) = (light.width, light.height);
    let mut out = vec![[0.0f64; 3]; w * h];
    let field: Vec<[f64; 3]> = light.data.iter().map(|p| p.map(f64::from)).collect();
    for g in &profile.gaussians {
        if g.weights.iter().all(|&x| x == 0.0) {
            continue;
        }
        let sigma = g.variance.max(0.0).sqrt();
        let kx = texel_weights(sigma / texel_mm[0]);
        let ky = texel_weights(sigma / texel_mm[1]);
        let rows = convolve_rows(&field, w, h, &kx);
        let both = convolve_columns(&rows, w, h, &ky);
        for (o, v) in out.iter_mut().zip(&both) {
            for c in 0..3 {
                o[c] += g.weights[c] * v[c];
            }
        }
    }
    Image {
        width: w,
        height: h,
        data: out.iter().map(|p| p.map(|v| v as f32)).collect(),
    }
}

/// Weights of a Gaussian of `sigma` texels on the texels at offsets `-r..=r` from the centre
/// one: its integral over each (the identity when `sigma` is 0).
pub fn texel_weights(sigma: f64) -> Vec<f64> {
    if sigma <= 0.0 {
        return vec![1.0];
    }
    let r = (REACH_SIGMAS * sigma).ceil() as i64;
    let cdf = |x: f64| 0.5 * (1.0 + erf(x / (sigma * std::f64::consts::SQRT_2)));
    (-r..=r)
        .map(|o| cdf(o as f64 + 0.5) - cdf(o as f64 - 0.5))
        .collect()
}

fn convolve_rows(src: &[[f64; 3]], w: usize, h: usize, k: &[f64]) -> Vec<[f64; 3]> {
    let r = (k.len() / 2) as i64;
    let mut out = vec![[0.0; 3]; w * h];
    out.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        let line = &src[y * w..(y + 1) * w];
        for (x, o) in row.iter_mut().enumerate() {
            let lo = (x as i64 - r).max(0) as usize;
            let hi = ((x as i64 + r) as usize).min(w - 1);
            for (s, v) in line.iter().enumerate().take(hi + 1).skip(lo) {
                let wt = k[(s as i64 - x as i64 + r) as usize];
                for c in 0..3 {
                    o[c] += wt * v[c];
                }
            }
        }
    });
    out
}

fn convolve_columns(src: &[[f64; 3]], w: usize, h: usize, k: &[f64]) -> Vec<[f64; 3]> {
    let r = (k.len() / 2) as i64;
    let mut out = vec![[0.0; 3]; w * h];
    out.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        let lo = (y as i64 - r).max(0) as usize;
        let hi = ((y as i64 + r) as usize).min(h - 1);
        for s in lo..=hi {
            let wt = k[(s as i64 - y as i64 + r) as usize];
            let line = &src[s * w..(s + 1) * w];
            for (o, v) in row.iter_mut().zip(line) {
                for c in 0..3 {
                    o[c] += wt * v[c];
                }
            }
        }
    });
    out
}

/// The error function, to about 1e-13 relative (a series for |x| < 3, a continued fraction
/// beyond): the texel weights are differences of it, and their sum must stay 1 to well
/// under the f32 the images hold.
pub fn erf(x: f64) -> f64 {
    let a = x.abs();
    let v = if a < 3.0 {
        // erf(a) = 2/sqrt(pi) * exp(-a^2) * sum a^(2n+1) 2^n / (1*3*...*(2n+1)).
        let mut term = a;
        let mut sum = a;
        let mut n = 0.0;
        while term.abs() > 1e-17 * sum.abs() {
            n += 1.0;
            term *= 2.0 * a * a / (2.0 * n + 1.0);
            sum += term;
        }
        2.0 / std::f64::consts::PI.sqrt() * (-a * a).exp() * sum
    } else {
        // erfc(a) = exp(-a^2)/sqrt(pi) * 1/(a + (1/2)/(a + 1/(a + (3/2)/(a + ...)))).
        let mut f = a;
        for k in (1..60).rev() {
            f = a + (k as f64 / 2.0) / f;
        }
        1.0 - (-a * a).exp() / (std::f64::consts::PI.sqrt() * f)
    };
    v.copysign(x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::profile::Gaussian;

    fn image(w: usize, h: usize, f: impl Fn(usize, usize) -> [f32; 3]) -> Image<3> {
        Image {
            width: w,
            height: h,
            data: (0..w * h).map(|i| f(i % w, i / w)).collect(),
        }
    }

    #[test]
    fn erf_matches_tabulated_values() {
        // Abramowitz & Stegun table 7.1 and the complement at 4 (erfc(4) = 1.541725790e-8).
        for (x, v) in [
            (0.1, 0.112_462_916_018_284_9),
            (0.5, 0.520_499_877_813_046_5),
            (1.0, 0.842_700_792_949_714_9),
            (2.0, 0.995_322_265_018_952_7),
            (2.9, 0.999_958_902_121_900_1),
        ] {
            assert!((erf(x) - v).abs() < 1e-14, "erf({x}) = {}", erf(x));
            assert!((erf(-x) + v).abs() < 1e-14);
        }
        // 1 - erf(4) keeps what f64 holds of erf(4): about 1e-16 absolute.
        assert!(((1.0 - erf(4.0)) - 1.541_725_790_028e-8).abs() < 3e-16);
        assert!((erf(3.0) - 0.999_977_909_503_001_4).abs() < 1e-14);
    }

    #[test]
    fn a_straight_edge_scatters_as_the_gaussians_cumulative_sum() {
        // Light only where x >= 20 (texel edges at whole mm): at a texel centre x + 0.5 the
        // scattered light is sum_i w_i Phi((x + 0.5 - 20) / sigma_i) exactly, in 1D. Rows a
        // metre tall keep the light from scattering out of the strip's 5 rows.
        let profile = Profile::skin();
        let (w, h) = (48, 5);
        let lit = image(w, h, |x, _| if x >= 20 { [1.0; 3] } else { [0.0; 3] });
        let out = scatter(&profile, &lit, [1.0, 1000.0]);
        for x in 0..w {
            let d = x as f64 + 0.5 - 20.0;
            for c in 0..3 {
                let mut want = 0.0;
                for g in &profile.gaussians {
                    let s = g.variance.sqrt();
                    let phi = if s == 0.0 {
                        if d > 0.0 { 1.0 } else { 0.0 }
                    } else {
                        0.5 * (1.0 + erf(d / (s * 2f64.sqrt())))
                    };
                    // The far side of the patch (x = 48) loses light too.
                    let far = if s == 0.0 {
                        0.0
                    } else {
                        0.5 * (1.0 - erf((w as f64 - (x as f64 + 0.5)) / (s * 2f64.sqrt())))
                    };
                    want += g.weights[c] * (phi - far);
                }
                let got = out.data[2 * w + x][c] as f64;
                assert!(
                    (got - want).abs() < 2e-6,
                    "x {x} c {c}: {got} against {want}"
                );
            }
        }
    }

    #[test]
    fn an_impulse_spreads_as_the_profile_integrated_over_each_texel() {
        // One lit texel of a 0.25 mm grid against a brute-force 2D integral of R(r) over
        // each texel (24 x 24 midpoint samples), the 2D radial profile evaluated directly.
        let profile = Profile {
            gaussians: vec![
                Gaussian {
                    variance: 0.0,
                    weights: [0.2, 0.5, 0.7],
                },
                Gaussian {
                    variance: 0.05,
                    weights: [0.3, 0.4, 0.3],
                },
                Gaussian {
                    variance: 0.6,
                    weights: [0.5, 0.1, 0.0],
                },
            ],
        };
        let (n, t) = (31usize, 0.25);
        let c0 = n / 2;
        let lit = image(n, n, |x, y| {
            if (x, y) == (c0, c0) {
                [1.0; 3]
            } else {
                [0.0; 3]
            }
        });
        let out = scatter(&profile, &lit, [t, t]);
        let smooth = Profile {
            gaussians: profile.gaussians[1..].to_vec(),
        };
        for (dx, dy) in [(0i64, 0i64), (1, 0), (2, 1), (4, 3), (7, 0), (10, 9)] {
            let (x, y) = ((c0 as i64 + dx) as usize, (c0 as i64 + dy) as usize);
            let s = 24;
            let mut want = [0.0f64; 3];
            for j in 0..s {
                for i in 0..s {
                    let px = (dx as f64 - 0.5 + (i as f64 + 0.5) / s as f64) * t;
                    let py = (dy as f64 - 0.5 + (j as f64 + 0.5) / s as f64) * t;
                    let r = smooth.eval(px.hypot(py));
                    for c in 0..3 {
                        want[c] += r[c] * (t * t) / (s * s) as f64;
                    }
                }
            }
            if (dx, dy) == (0, 0) {
                for (w, g) in want.iter_mut().zip(profile.gaussians[0].weights) {
                    *w += g;
                }
            }
            for (c, want) in want.iter().enumerate() {
                let got = out.data[y * n + x][c] as f64;
                let tol = 2e-3 * want.abs() + 1e-6;
                assert!(
                    (got - want).abs() < tol,
                    "({dx},{dy}) c {c}: {got} against {want}"
                );
            }
        }
    }

    #[test]
    fn a_constant_patch_keeps_its_light_inside_and_anisotropic_texels_scale_each_axis() {
        let profile = Profile::skin();
        let lit = image(180, 32, |_, _| [0.5, 0.25, 1.0]);
        // Texels 0.2 mm wide and 0.8 mm tall: the widest Gaussian (2.7 mm) reaches 14 texels
        // across and 3.4 down; the centre (over 4.7 of its sigmas from every edge) holds the
        // light, whatever the aspect.
        let out = scatter(&profile, &lit, [0.2, 0.8]);
        let centre = out.data[16 * 180 + 90];
        for (c, want) in [0.5f32, 0.25, 1.0].iter().enumerate() {
            let total = profile.total()[c] as f32;
            assert!((centre[c] - want * total).abs() < 1e-5, "{centre:?}");
        }
        // A corner texel keeps about a quarter of the widest Gaussians' share and all of the
        // narrowest's: less than the centre, more than a quarter of it.
        let corner = out.data[0];
        assert!(corner[0] < centre[0] && corner[0] > 0.25 * centre[0]);
    }
}
