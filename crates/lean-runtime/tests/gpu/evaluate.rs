//! Shading functions evaluated on the GPU (GGX, the geometric term, the pixel terms), against their CPU twins.

use glam::{DVec2, DVec3};

use crate::support::gpu;

#[test]
fn ggx_and_the_geometric_term_match_their_cpu_twins() {
    use lean_core::ggx::{self, TK_KAPPA, TK_SIGMA2};
    use lean_runtime::evaluate::{GgxInput, ggx_terms};
    let Some(gpu) = gpu() else { return };
    // Roughness from mirror-like to fully rough, n.h from grazing to 1, derivatives from
    // none to past the clamp; the knobs at their defaults and elsewhere.
    let mut inputs = Vec::new();
    for r in [0.03f32, 0.1, 0.3, 0.6, 1.0] {
        for n_dot_h in [0.0f32, 0.2, 0.7, 0.95, 0.999, 1.0] {
            for (d, sigma2, kappa) in [
                (0.0f32, TK_SIGMA2 as f32, TK_KAPPA as f32),
                (0.05, TK_SIGMA2 as f32, TK_KAPPA as f32),
                (0.4, TK_SIGMA2 as f32, TK_KAPPA as f32),
                (3.0, TK_SIGMA2 as f32, TK_KAPPA as f32),
                (0.4, 0.5, 0.05),
            ] {
                inputs.push(GgxInput {
                    n_dot_h,
                    alpha2: r.powi(4),
                    dndx: [d, -0.5 * d, 0.2 * d],
                    dndy: [0.3 * d, d, 0.0],
                    sigma2,
                    kappa,
                });
            }
        }
    }
    let got = ggx_terms(&gpu, &inputs);
    assert_eq!(got.len(), inputs.len());
    let v3 = |a: [f32; 3]| DVec3::new(a[0] as f64, a[1] as f64, a[2] as f64);
    let close = |g: f32, w: f64, what: &str, x: &GgxInput| {
        // f32 arithmetic: the NDF near a mirror's peak (alpha^2 ~ 1e-6) divides by a
        // squared small number, so relative, not absolute.
        assert!(
            (g as f64 - w).abs() <= 2e-4 * w.abs() + 1e-6,
            "{what}: GPU {g} vs CPU {w} at {x:?}"
        );
    };
    for (x, g) in inputs.iter().zip(&got) {
        let (nh, a2) = (x.n_dot_h as f64, x.alpha2 as f64);
        let filtered =
            ggx::geometric_aa_alpha2(a2, v3(x.dndx), v3(x.dndy), x.sigma2 as f64, x.kappa as f64);
        close(g.ndf, ggx::ggx_ndf(nh, a2), "ndf", x);
        close(g.filtered_alpha2, filtered, "filtered alpha^2", x);
        close(
            g.filtered_ndf,
            ggx::ggx_ndf(nh, filtered),
            "filtered ndf",
            x,
        );
    }
}

#[test]
fn the_pixel_footprint_and_smooth_term_match_their_cpu_twins() {
    use lean_core::pixel::{
        Footprint, LEVEL0_GRID_TAPS, level0_grid_taps, level0_share, smooth_share, smooth_variance,
    };
    use lean_runtime::evaluate::{PixelInput, pixel_terms};
    let Some(gpu) = gpu() else { return };
    // Footprints from magnified to minified, square to 40:1 oblique, at several turns;
    // smooth terms under and past the clamp.
    let mut inputs = Vec::new();
    for minor in [0.3f32, 1.0, 2.5, 7.0, 30.0] {
        for ratio in [1.0f32, 1.7, 4.0, 12.0, 40.0] {
            for turn in [0.0f32, 0.4, 1.1, 2.7] {
                let (c, s) = (turn.cos(), turn.sin());
                let d = minor * ratio * 0.05;
                inputs.push(PixelInput {
                    ddx: [c * minor * ratio, s * minor * ratio],
                    ddy: [-s * minor, c * minor],
                    dmu_dx: [d, -0.3 * d],
                    dmu_dy: [0.2 * d, d],
                    k: 1.0 / 12.0,
                    kappa: 0.18,
                    exact_taps: 16,
                });
            }
        }
    }
    let got = pixel_terms(&gpu, &inputs);
    assert_eq!(got.len(), inputs.len());
    let v2 = |a: [f32; 2]| DVec2::new(a[0] as f64, a[1] as f64);
    for (x, g) in inputs.iter().zip(&got) {
        let f = Footprint::of(v2(x.ddx), v2(x.ddy));
        assert_eq!(g.taps, f.taps, "{x:?}: {g:?} vs {f:?}");
        assert!(
            (g.level as f64 - f.level).abs() < 1e-4,
            "{x:?}: {g:?} vs {f:?}"
        );
        let s = 2f64.powf(f.level);
        assert!(
            (g.spacing as f64 - f.spacing).abs() < 1e-4 * s.max(1.0),
            "{g:?} vs {f:?}"
        );
        // The axis is a direction: either sign.
        let dot = v2(g.axis).dot(f.axis).abs();
        assert!(dot > 1.0 - 1e-4 || ratio_of(x) < 1.0001, "{g:?} vs {f:?}");
        assert!(
            (g.level0_share as f64 - level0_share(f.level)).abs() < 1e-4,
            "{g:?} vs {f:?}"
        );
        let share = smooth_share(level0_share(f.level), g.grid_taps);
        assert!(
            (g.smooth_share as f64 - share).abs() < 1e-4,
            "{g:?} vs {share}"
        );
        // Tap counts round up twice the longer edge: compared away from where it is whole.
        let edge = v2(x.ddx).length().max(v2(x.ddy).length());
        if ((2.0 * edge) - (2.0 * edge).round()).abs() > 1e-4 {
            let (dx, dy) = (v2(x.ddx), v2(x.ddy));
            assert_eq!(
                g.grid_taps,
                level0_grid_taps(dx, dy, LEVEL0_GRID_TAPS),
                "{x:?}"
            );
            assert_eq!(
                g.exact_grid_taps,
                level0_grid_taps(dx, dy, x.exact_taps),
                "{x:?}"
            );
        }
        let want = smooth_variance(v2(x.dmu_dx), v2(x.dmu_dy), x.k as f64, x.kappa as f64);
        for k in 0..3 {
            assert!(
                (g.smooth[k] as f64 - want[k]).abs() <= 1e-5 * (want[0] + want[1]) + 1e-9,
                "{x:?}: {:?} vs {want:?}",
                g.smooth
            );
        }
    }
}

/// A footprint's major over minor axis length (1: square, its axis arbitrary).
fn ratio_of(x: &lean_runtime::evaluate::PixelInput) -> f64 {
    let (a, b) = (
        DVec2::new(x.ddx[0] as f64, x.ddx[1] as f64).length(),
        DVec2::new(x.ddy[0] as f64, x.ddy[1] as f64).length(),
    );
    a.max(b) / a.min(b)
}
