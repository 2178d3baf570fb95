//! How an engine shades the roughness layout: the GGX (Trowbridge-Reitz) normal distribution
//! with `alpha = r^2` from the baked perceptual roughness `r`, and the optional run-time
//! geometric term of Tokuyoshi & Kaplanyan 2019 ("Improved Geometric Specular
//! Antialiasing"), which widens `alpha^2` by the variance of the shading normal across the
//! pixel footprint (its screen-space derivatives): what a MIP chain cannot know, the
//! curvature of the mesh under the texture. The baked roughness carries the normal map's
//! variance; this term adds the geometry's. CPU twins of functions.wgsl's `ggx_ndf` and
//! `geometric_aa_alpha2`.

use glam::DVec3;

/// The default screen-space variance of the pixel filter, `sigma^2` in pixels^2 (a Gaussian
/// of half a pixel's standard deviation).
pub const TK_SIGMA2: f64 = 0.25;
/// The default clamp `kappa` on the added `alpha^2`: bounds how rough a sharp silhouette can
/// make a surface.
pub const TK_KAPPA: f64 = 0.18;

/// `alpha` of a perceptual roughness: `r^2`.
pub fn alpha_of(r: f64) -> f64 {
    r * r
}

/// The GGX NDF `D(h) = alpha^2 / (pi ((n.h)^2 (alpha^2 - 1) + 1)^2)` for `n_dot_h` in
/// `[0, 1]` (0 below the surface), normalised so that `D (n.h)` integrates to 1 over the
/// hemisphere.
pub fn ggx_ndf(n_dot_h: f64, alpha2: f64) -> f64 {
    if n_dot_h <= 0.0 {
        return 0.0;
    }
    let d = n_dot_h * n_dot_h * (alpha2 - 1.0) + 1.0;
    alpha2 / (std::f64::consts::PI * d * d)
}

/// Tokuyoshi & Kaplanyan's filtered `alpha^2`: `clamp(alpha^2 + min(2 sigma^2 (|dn/dx|^2 +
/// |dn/dy|^2), kappa), 0, 1)`, with `dndx`, `dndy` the shading normal's screen-space
/// derivatives (per pixel).
pub fn geometric_aa_alpha2(alpha2: f64, dndx: DVec3, dndy: DVec3, sigma2: f64, kappa: f64) -> f64 {
    let variance = sigma2 * (dndx.length_squared() + dndy.length_squared());
    (alpha2 + (2.0 * variance).min(kappa)).clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ndf_is_normalised_over_the_hemisphere() {
        // integral of D(h) cos(theta) d omega = 2 pi integral_0^1 D(mu) mu d mu.
        for alpha in [0.05, 0.2, 0.5, 1.0] {
            let a2: f64 = alpha * alpha;
            let n = 200_000;
            let sum: f64 = (0..n)
                .map(|i| {
                    let mu = (i as f64 + 0.5) / n as f64;
                    ggx_ndf(mu, a2) * mu
                })
                .sum::<f64>()
                * 2.0
                * std::f64::consts::PI
                / n as f64;
            assert!((sum - 1.0).abs() < 2e-3, "alpha {alpha}: {sum}");
        }
    }

    #[test]
    fn the_geometric_term_adds_the_footprint_variance_up_to_kappa() {
        let flat = DVec3::ZERO;
        assert_eq!(
            geometric_aa_alpha2(0.1, flat, flat, TK_SIGMA2, TK_KAPPA),
            0.1
        );
        let d = DVec3::new(0.1, 0.0, 0.0);
        // 2 * 0.25 * (0.01 + 0.01) = 0.01.
        let got = geometric_aa_alpha2(0.1, d, d, TK_SIGMA2, TK_KAPPA);
        assert!((got - 0.11).abs() < 1e-12, "{got}");
        let steep = DVec3::new(2.0, 0.0, 0.0);
        assert!((geometric_aa_alpha2(0.1, steep, flat, TK_SIGMA2, TK_KAPPA) - 0.28).abs() < 1e-12);
        assert_eq!(
            geometric_aa_alpha2(0.95, steep, steep, TK_SIGMA2, TK_KAPPA),
            1.0
        );
    }
}
