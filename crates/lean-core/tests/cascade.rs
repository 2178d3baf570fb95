//! The separable blurs of the SSS cascade (`lean_core::screen`, the CPU twin of `blur.wgsl`):
//! each blur's taps have exactly the variance asked for, and the cascade converges with the
//! taps to the exact convolution of the image with the profile, computed here independently
//! (each Gaussian's mass over each pixel by a midpoint sum over 32 sub-samples, separably).

use lean_core::profile::Profile;
use lean_core::screen::{self, BlurTaps, Image, KernelSpace, Surface, SurfaceMetric};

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
    let surf = vec![Surface::facing(1.0, true); w * h];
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
        let got = screen::cascade(
            &img,
            &surf,
            identity,
            &steps,
            (half, 0.0),
            KernelSpace::Screen,
        );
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

#[test]
fn per_pixel_taps_have_the_blurs_variance() {
    // A blur of the row (x - c)^2 leaves at c the variance of its taps (the mean of o^2).
    // On a surface facing the camera at the focus depth the surface's kernel is the blur's
    // own width, so the per-pixel taps must spread by sigma^2, over the widths a tilted or
    // distant surface gives; and the centre tap's weight, which makes the variance exact,
    // keeps the kernel a sampled Gaussian's shape for blurs of a pixel or more (within 0.8-1).
    let n = 601usize;
    let c = n / 2;
    let metric = SurfaceMetric::centred(0.8, (n as u32, 1), 2.0);
    let surf = vec![Surface::facing(2.0, true); n];
    let img = Image {
        width: n,
        height: 1,
        data: (0..n)
            .map(|x| {
                let d = x as f32 - c as f32;
                [d * d]
            })
            .collect(),
    };
    for half in [3u32, 6] {
        let mut sigma = 0.3f32;
        while sigma < 80.0 {
            let blur = screen::Bilateral {
                sigma_px: sigma,
                half_taps: half,
                sensitivity: 0.0,
            };
            let out =
                screen::bilateral_pass(&img, &surf, (1, 0), blur, KernelSpace::Surface(metric));
            let got = (out.data[c][0] as f64).sqrt() / sigma as f64;
            assert!(
                (got - 1.0).abs() < 1e-3,
                "half {half}, sigma {sigma}: the taps spread {got} sigma"
            );
            let taps = BlurTaps::local(sigma, half);
            if sigma >= 1.0 {
                assert!(
                    (0.8..1.001).contains(&taps.centre_weight),
                    "half {half}, sigma {sigma}: centre weight {}",
                    taps.centre_weight
                );
            }
            sigma *= 1.07;
        }
        // At the floor it does not blur; above it, it does.
        assert_eq!(BlurTaps::local(0.1, half).half_taps, 0);
        assert!(BlurTaps::local(0.11, half).centre_weight > 0.0);
    }
}

/// The depth along pixel rays of the plane through `(0, 0, -d)` tilted `tilt` radians about
/// the view's x axis (its top away from the camera), for `metric`'s rays.
fn tilted_plane_depth(metric: &SurfaceMetric, d: f64, tilt: f64, (x, y): (f64, f64)) -> f64 {
    let r = [
        x * metric.rays[0] as f64 + metric.rays[2] as f64,
        y * metric.rays[1] as f64 + metric.rays[3] as f64,
        -1.0,
    ];
    let n = [0.0, tilt.sin(), tilt.cos()];
    // n . (depth r) = n . (0, 0, -d)
    -d * n[2] / (n[0] * r[0] + n[1] * r[1] + n[2] * r[2])
}

fn tilted_plane(metric: &SurfaceMetric, d: f64, tilt: f64, (w, h): (usize, usize)) -> Vec<Surface> {
    let mut out = Vec::with_capacity(w * h);
    for y in 0..h {
        for x in 0..w {
            let p = (x as f64 + 0.5, y as f64 + 0.5);
            let at = |dx: f64, dy: f64| tilted_plane_depth(metric, d, tilt, (p.0 + dx, p.1 + dy));
            // The derivative per pixel, by a small centred difference.
            let e = 1e-4;
            out.push(Surface {
                depth: at(0.0, 0.0) as f32,
                gradient: [
                    ((at(e, 0.0) - at(-e, 0.0)) / (2.0 * e)) as f32,
                    ((at(0.0, e) - at(0.0, -e)) / (2.0 * e)) as f32,
                ],
                scatters: true,
            });
        }
    }
    out
}

#[test]
fn on_a_tilted_plane_the_kernel_shrinks_by_the_cosine_across_the_tilt() {
    // At the frame's centre a plane at depth d tilted by t spans d k / cos t a pixel step
    // along y and d k along x (k the rays' pixel angle): the kernel is focus/d wide along x,
    // and cos t times that along y.
    let (w, h) = (65usize, 49usize);
    let metric = SurfaceMetric::centred(0.8, (w as u32, h as u32), 2.5);
    for (d, tilt_deg) in [(2.5f64, 0.0f64), (2.5, 45.0), (4.0, 70.0), (1.5, 80.0)] {
        let tilt = tilt_deg.to_radians();
        let surf = tilted_plane(&metric, d, tilt, (w, h));
        let c = (h / 2) * w + w / 2;
        let p = ((w / 2) as f32 + 0.5, (h / 2) as f32 + 0.5);
        let along_x = metric.scale(p, &surf[c], (1.0, 0.0)) as f64;
        let along_y = metric.scale(p, &surf[c], (0.0, 1.0)) as f64;
        let facing = 2.5 / d;
        assert!(
            (along_x / facing - 1.0).abs() < 1e-4,
            "d {d} tilt {tilt_deg}: x {along_x} vs {facing}"
        );
        assert!(
            (along_y / (facing * tilt.cos()) - 1.0).abs() < 2e-3,
            "d {d} tilt {tilt_deg}: y {along_y} vs {}",
            facing * tilt.cos()
        );
    }
    // The rays of a centred perspective matrix are those of its field of view.
    let (tan, aspect) = (0.4f32.tan(), w as f32 / h as f32);
    let mut proj = [[0.0f32; 4]; 4];
    proj[0][0] = 1.0 / (tan * aspect);
    proj[1][1] = 1.0 / tan;
    let of_matrix = SurfaceMetric::of_projection(proj, (w as u32, h as u32), 2.5);
    for (a, b) in of_matrix.rays.iter().zip(metric.rays) {
        assert!((a - b).abs() < 1e-6 * b.abs().max(1.0), "{a} vs {b}");
    }
}

#[test]
fn a_surface_kernel_blurs_a_tilted_plane_by_surface_distance() {
    // A blur adds its variance to a quadratic: the mean of o^2 over the kernel is its
    // variance. Blurring the image (y - y_c)^2 (pixels) along y on a tilted plane therefore
    // measures the kernel's width there: sigma cos(t) focus/d on the surface, sigma in pixels
    // (the thesis's kernel), whatever the tilt.
    let (w, h) = (33usize, 121usize);
    let metric = SurfaceMetric::centred(0.8, (w as u32, h as u32), 2.5);
    let tilt = 60f64.to_radians();
    let surf = tilted_plane(&metric, 2.5, tilt, (w, h));
    let img = Image {
        width: w,
        height: h,
        data: (0..w * h)
            .map(|i| {
                let y = (i / w) as f32 - (h / 2) as f32;
                [y * y]
            })
            .collect(),
    };
    let blur = screen::Bilateral {
        sigma_px: 6.0,
        half_taps: 6,
        sensitivity: 10.0,
    };
    let c = (h / 2) * w + w / 2;
    let p = ((w / 2) as f32 + 0.5, (h / 2) as f32 + 0.5);
    let spread = |kernel: KernelSpace| {
        let out = screen::bilateral_pass(&img, &surf, (0, 1), blur, kernel);
        ((out.data[c][0] - img.data[c][0]) as f64).sqrt()
    };
    let on_surface = spread(KernelSpace::Surface(metric));
    let want = 6.0 * metric.scale(p, &surf[c], (0.0, 1.0)) as f64;
    assert!((want / (6.0 * tilt.cos()) - 1.0).abs() < 2e-3);
    assert!(
        (on_surface / want - 1.0).abs() < 0.02,
        "on the surface: {on_surface} px against {want}"
    );
    // In pixels, the depth weight cuts the kernel along a slope (the thesis's blur).
    let in_pixels = spread(KernelSpace::Screen);
    assert!(
        in_pixels < 0.9 * 6.0,
        "in pixels the slope's depth change cuts the kernel: {in_pixels}"
    );
    // Without the depth weight, the pixel kernel is its full width.
    let unweighted = {
        let out = screen::bilateral_pass(
            &img,
            &surf,
            (0, 1),
            screen::Bilateral {
                sensitivity: 0.0,
                ..blur
            },
            KernelSpace::Screen,
        );
        ((out.data[c][0] - img.data[c][0]) as f64).sqrt()
    };
    assert!(
        (unweighted / 6.0 - 1.0).abs() < 0.02,
        "in pixels: {unweighted}"
    );
}
