//! The separable blurs of the SSS cascade (`lean_core::screen`, the CPU twin of `blur.wgsl`):
//! each blur's taps have exactly the variance asked for, and the cascade converges with the
//! taps to the exact convolution of the image with the profile, computed here independently
//! (each Gaussian's mass over each pixel by a midpoint sum over 32 sub-samples, separably).

use lean_core::profile::Profile;
use lean_core::screen::{self, BlurTaps, Image, Surface};

/// The weights and offsets of a blur, renormalised, as the pass applies them.
fn taps(t: BlurTaps) -> Vec<(f64, f64)> {
    let h = t.half_taps as i64;
    let raw: Vec<(f64, f64)> = (-h..=h)
        .map(|k| {
            let o = (k as f32 * t.step_px).round() as f64;
            let s = t.weight_sigma_px as f64;
            (o, (-o * o / (2.0 * s * s)).exp())
        })
        .collect();
    let sum: f64 = raw.iter().map(|t| t.1).sum();
    raw.into_iter().map(|(o, w)| (o, w / sum)).collect()
}

#[test]
fn every_blur_has_the_variance_asked_for_on_distinct_whole_pixels() {
    for sigma in [0.3f32, 0.68, 1.0, 2.52, 6.4, 17.9, 73.3] {
        for half in [1u32, 2, 3, 4, 6, 8, 12] {
            let t = BlurTaps::new(sigma, half);
            assert!(t.step_px >= 1.0, "{sigma} {half}: two taps on one pixel");
            let taps = taps(t);
            let offsets: Vec<f64> = taps.iter().map(|t| t.0).collect();
            assert!(offsets.windows(2).all(|w| w[1] > w[0]), "{offsets:?}");
            // Three standard deviations of reach, or more where taps are a pixel apart.
            let reach = offsets.last().unwrap();
            assert!(
                *reach >= (3.0 * sigma as f64).floor(),
                "{sigma} {half}: {reach}"
            );
            let mean: f64 = taps.iter().map(|(o, w)| o * w).sum();
            let var: f64 = taps.iter().map(|(o, w)| o * o * w).sum();
            assert!(mean.abs() < 1e-9);
            let want = (sigma as f64).powi(2);
            assert!(
                (var / want - 1.0).abs() < 1e-4,
                "sigma {sigma}, {half} taps a side: variance {var} against {want}"
            );
        }
    }
    assert_eq!(BlurTaps::new(0.0, 3).half_taps, 0, "no blur, no taps");
}

/// The image convolved with `profile` exactly: each Gaussian's mass over each pixel (a
/// midpoint sum over sub-pixels), separably, to 6 standard deviations, edges clamped; a
/// Gaussian of variance 0 is the identity.
fn exact(img: &Image<3>, profile: &Profile, pixel_mm: f64) -> Vec<[f64; 3]> {
    let (w, h) = (img.width as i64, img.height as i64);
    let at = |x: i64, y: i64| (y.clamp(0, h - 1) * w + x.clamp(0, w - 1)) as usize;
    let mut out = vec![[0.0f64; 3]; img.data.len()];
    for g in &profile.gaussians {
        let s = g.variance.sqrt() / pixel_mm;
        let kernel: Vec<f64> = if s == 0.0 {
            vec![1.0]
        } else {
            let r = (6.0 * s).ceil() as i64;
            let sub = 32;
            let k: Vec<f64> = (-r..=r)
                .map(|d| {
                    (0..sub)
                        .map(|j| {
                            let x = d as f64 - 0.5 + (j as f64 + 0.5) / sub as f64;
                            (-x * x / (2.0 * s * s)).exp()
                        })
                        .sum::<f64>()
                })
                .collect();
            let sum: f64 = k.iter().sum();
            k.into_iter().map(|v| v / sum).collect()
        };
        let r = (kernel.len() / 2) as i64;
        let pass = |src: &dyn Fn(i64, i64) -> [f64; 3], dir: (i64, i64)| -> Vec<[f64; 3]> {
            (0..h)
                .flat_map(|y| (0..w).map(move |x| (x, y)))
                .map(|(x, y)| {
                    let mut acc = [0.0; 3];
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
        let rows = pass(&|x, y| img.data[at(x, y)].map(|v| v as f64), (1, 0));
        let both = pass(&|x, y| rows[at(x, y)], (0, 1));
        for (o, b) in out.iter_mut().zip(both) {
            for c in 0..3 {
                o[c] += g.weights[c] * b[c];
            }
        }
    }
    out
}

#[test]
fn the_marble_cascade_converges_under_one_percent_with_taps() {
    let (w, h) = (200usize, 200usize);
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
            .collect(),
    };
    let surf = vec![
        Surface {
            depth: 1.0,
            scatters: true,
        };
        w * h
    ];
    let pixel_mm = 0.5;
    let fit = Profile::marble(6).profile.for_pixel_scale(pixel_mm, 0.0);
    let cascade = fit.profile.cascade(pixel_mm, 0.0, usize::MAX);
    let identity = cascade.identity.map(|v| v as f32);
    let steps: Vec<(f32, [f32; 3])> = cascade
        .steps
        .iter()
        .map(|s| ((s.width_mm / pixel_mm) as f32, s.weights.map(|v| v as f32)))
        .collect();
    let want = exact(&img, &fit.profile, pixel_mm);
    // The interior, 3 standard deviations of the widest Gaussian from every edge.
    let margin = (3.0 * fit.profile.widest_sigma() / pixel_mm).ceil() as usize;
    let error = |half: u32| {
        let got = screen::cascade(&img, &surf, identity, &steps, half, 0.0);
        let (mut num, mut den) = (0.0, 0.0);
        for y in margin..h - margin {
            for x in margin..w - margin {
                let i = y * w + x;
                for (g, e) in got.data[i].iter().zip(want[i]) {
                    num += (*g as f64 - e).powi(2);
                    den += e * e;
                }
            }
        }
        (num / den).sqrt()
    };
    let errors: Vec<f64> = [1u32, 2, 4, 8].into_iter().map(error).collect();
    assert!(
        errors[0] > 0.1,
        "3 taps cannot hold these blurs: {errors:?}"
    );
    assert!(errors[2] < 0.01 && errors[3] < 0.01, "{errors:?}");
    assert!(errors[3] <= errors[1], "{errors:?}");
}
