//! Evaluating the LEAN lobe (SPEC section 4) and moving it into the view plane (section 7.1).
//!
//! These are the CPU references for the shader pack: every guard here has its twin in
//! `shaders/lean/functions.wgsl`, and the runtime's tests compare the two pixel by pixel.

use glam::{DMat3, DVec2, DVec3};
use std::f64::consts::PI;

/// Below this determinant the covariance is treated as degenerate and the base lobe is used.
pub const DET_EPS: f64 = 1e-12;
/// Variance floor when the base variance is zero too (a mirror would be a delta).
pub const MIN_VARIANCE: f64 = 1e-6;
/// `h.z` (or `m.z`) is kept at least this far from zero.
pub const Z_EPS: f64 = 1e-4;
/// Thesis Fresnel reflectance at normal incidence (skin / marble dielectric).
pub const THESIS_F0: f64 = 0.028;

/// Base variance of a Blinn-Phong exponent as the thesis defines it: `1 / (s + 2)`.
pub fn base_variance_of_power(s: f64) -> f64 {
    1.0 / (s + 2.0)
}

/// A 2D Gaussian over slopes: mean and covariance `(xx, yy, xy)`, guarded.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lobe {
    pub mean: DVec2,
    pub cov: [f64; 3],
    det: f64,
}

impl Lobe {
    /// From first and second moments (`m = (xx, yy, xy)`) plus a base variance, with the
    /// guards: negative variances clamp to 0, a non-positive determinant falls back to the
    /// isotropic base lobe, and a zero base variance is floored at [`MIN_VARIANCE`].
    pub fn from_moments(b: DVec2, m: [f64; 3], base_variance: f64) -> Self {
        let base = if base_variance.is_finite() {
            base_variance.max(0.0)
        } else {
            0.0
        };
        let sxx = (m[0] - b.x * b.x).max(0.0);
        let syy = (m[1] - b.y * b.y).max(0.0);
        let sxy = m[2] - b.x * b.y;
        Self::from_covariance(b, [sxx, syy, sxy], base)
    }

    /// From a covariance (without base variance) plus the base variance, guarded.
    pub fn from_covariance(mean: DVec2, cov: [f64; 3], base_variance: f64) -> Self {
        let base = base_variance.max(0.0);
        let mean = if mean.is_finite() { mean } else { DVec2::ZERO };
        let (mut xx, mut yy, mut xy) = (cov[0].max(0.0) + base, cov[1].max(0.0) + base, cov[2]);
        if !(xx.is_finite() && yy.is_finite() && xy.is_finite()) {
            (xx, yy, xy) = (base, base, 0.0);
        }
        let mut det = xx * yy - xy * xy;
        if det <= DET_EPS {
            let v = base.max(MIN_VARIANCE);
            (xx, yy, xy) = (v, v, 0.0);
            det = v * v;
        }
        Self {
            mean,
            cov: [xx, yy, xy],
            det,
        }
    }

    /// Determinant of the (guarded) covariance.
    pub fn det(&self) -> f64 {
        self.det
    }

    /// Slope-space density `P(x)` (normalised over the slope plane; paper errata: `2 pi`).
    pub fn density(&self, slope: DVec2) -> f64 {
        let d = slope - self.mean;
        let [xx, yy, xy] = self.cov;
        let e = (d.x * d.x * yy + d.y * d.y * xx - 2.0 * d.x * d.y * xy) / self.det;
        (-0.5 * e).exp() / (2.0 * PI * self.det.sqrt())
    }

    /// NDF over half-vector directions in the lobe's own frame: `P(h.xy/h.z) / h.z^4`.
    pub fn ndf(&self, h: DVec3) -> f64 {
        if h.z <= 0.0 {
            return 0.0;
        }
        let hz = h.z.max(Z_EPS);
        self.density(DVec2::new(h.x, h.y) / hz) / hz.powi(4)
    }

    /// Variance of the slopes along the azimuth of direction `w` (for Smith masking).
    fn variance_along(&self, w: DVec3) -> f64 {
        let r2 = w.x * w.x + w.y * w.y;
        if r2 < 1e-20 {
            return self.cov[0].max(self.cov[1]);
        }
        (w.x * w.x * self.cov[0] + w.y * w.y * self.cov[1] + 2.0 * w.x * w.y * self.cov[2]) / r2
    }

    /// Smith masking for a Gaussian (Beckmann) slope distribution along `w`, with Walter et
    /// al.'s rational approximation of Lambda. The mean slope offset is ignored.
    pub fn smith_g1(&self, w: DVec3) -> f64 {
        if w.z <= 0.0 {
            return 0.0;
        }
        let tan = (1.0 - w.z * w.z).max(0.0).sqrt() / w.z;
        if tan < 1e-9 {
            return 1.0;
        }
        let a = 1.0 / ((2.0 * self.variance_along(w)).sqrt() * tan);
        if a >= 1.6 {
            return 1.0;
        }
        let lambda = (1.0 - 1.259 * a + 0.396 * a * a) / (3.535 * a + 2.181 * a * a);
        1.0 / (1.0 + lambda)
    }
}

/// Schlick's Fresnel approximation.
pub fn schlick(f0: f64, v_dot_h: f64) -> f64 {
    let c = (1.0 - v_dot_h.clamp(0.0, 1.0)).powi(5);
    f0 + (1.0 - f0) * c
}

/// Thesis-compatible specular: slope density at `h` times Schlick Fresnel (F0 = 0.028), no G,
/// no Jacobian. `h`, `v` in the lobe's frame, unit length.
pub fn specular_thesis(lobe: &Lobe, h: DVec3, v: DVec3) -> f64 {
    if h.z <= 0.0 {
        return 0.0;
    }
    let hz = h.z.max(Z_EPS);
    lobe.density(DVec2::new(h.x, h.y) / hz) * schlick(THESIS_F0, v.dot(h))
}

/// Full microfacet specular `F D G / (4 (n.l)(n.v))` in the lobe's frame (n = +z).
pub fn specular_microfacet(lobe: &Lobe, l: DVec3, v: DVec3, f0: f64) -> f64 {
    if l.z <= 0.0 || v.z <= 0.0 {
        return 0.0;
    }
    let h = (l + v).normalize_or_zero();
    if h == DVec3::ZERO {
        return 0.0;
    }
    let d = lobe.ndf(h);
    let g = lobe.smith_g1(l) * lobe.smith_g1(v);
    schlick(f0, v.dot(h)) * d * g / (4.0 * l.z.max(Z_EPS) * v.z.max(Z_EPS))
}

/// The view-plane slope map of SPEC 7.1: a tangent slope `x` has direction
/// `m = T (x, 1)` and view-plane slope `m.xy / m.z`. `frame` columns are `t, b, n` in view
/// space (z toward the viewer).
pub fn view_slope(frame: &DMat3, x: DVec2) -> DVec2 {
    let m = *frame * DVec3::new(x.x, x.y, 1.0);
    let mz = guard_z(m.z);
    DVec2::new(m.x, m.y) / mz
}

/// `m.z` pushed at least [`VIEW_MZ_MIN`] away from zero (keeping its sign) near silhouettes.
pub(crate) fn guard_z(z: f64) -> f64 {
    if z.abs() >= VIEW_MZ_MIN {
        z
    } else {
        VIEW_MZ_MIN.copysign(if z == 0.0 { 1.0 } else { z })
    }
}

/// Smallest |m.z| used by the view-plane transform: facets seen within ~3 degrees of edge-on.
pub const VIEW_MZ_MIN: f64 = 0.05;

/// Mean and covariance of the slope distribution moved into the view plane (linearised at the
/// mean): `mu_v = s(B)`, `Sigma_v = J (Sigma_t + base I) J^T`. Returns `(mu_v, [xx, yy, xy])`.
pub fn to_view_plane(
    frame: &DMat3,
    b: DVec2,
    cov_t: [f64; 3],
    base_variance: f64,
) -> (DVec2, [f64; 3]) {
    let t = frame.x_axis;
    let bt = frame.y_axis;
    let m = *frame * DVec3::new(b.x, b.y, 1.0);
    let mz = guard_z(m.z);
    let mu = DVec2::new(m.x, m.y) / mz;
    // Quotient rule: d(m.xy/m.z)/dx_i = (dm_i.xy - mu * dm_i.z) / m.z
    let j1 = (DVec2::new(t.x, t.y) - mu * t.z) / mz;
    let j2 = (DVec2::new(bt.x, bt.y) - mu * bt.z) / mz;
    let (sxx, syy, sxy) = (
        cov_t[0].max(0.0) + base_variance,
        cov_t[1].max(0.0) + base_variance,
        cov_t[2],
    );
    // J = [j1 j2] (columns); Sigma_v = J S J^T.
    let js = |a: DVec2, c: DVec2| a.x * c.x * sxx + a.y * c.y * syy + (a.x * c.y + a.y * c.x) * sxy;
    let row_x = DVec2::new(j1.x, j2.x);
    let row_y = DVec2::new(j1.y, j2.y);
    (mu, [js(row_x, row_x), js(row_y, row_y), js(row_x, row_y)])
}

/// The view-space NDF of SPEC 7.1: `P_v(h.xy/h.z) / ((h.z)^3 (h . n))` with `n` the direction
/// of the mean view slope. `lobe` holds `mu_v` and `Sigma_v` (base variance included).
pub fn ndf_view(lobe: &Lobe, h: DVec3) -> f64 {
    if h.z <= 0.0 {
        return 0.0;
    }
    let n = DVec3::new(lobe.mean.x, lobe.mean.y, 1.0).normalize();
    let hn = h.dot(n);
    if hn <= 0.0 {
        return 0.0;
    }
    let hz = h.z.max(Z_EPS);
    lobe.density(DVec2::new(h.x, h.y) / hz) / (hz.powi(3) * hn.max(Z_EPS))
}
