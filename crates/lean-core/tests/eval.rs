//! The LEAN lobe against analytic integrals and brute force, and its numerical guards.

use glam::{DMat3, DVec2, DVec3};
use lean_core::eval::{self, Lobe};

/// Riemann sum of the density over a wide slope grid.
fn integrate_slopes(lobe: &Lobe, half_width: f64, n: usize) -> f64 {
    let step = 2.0 * half_width / n as f64;
    let mut sum = 0.0;
    for i in 0..n {
        for j in 0..n {
            let s = DVec2::new(
                -half_width + (i as f64 + 0.5) * step,
                -half_width + (j as f64 + 0.5) * step,
            );
            sum += lobe.density(s);
        }
    }
    sum * step * step
}

#[test]
fn density_integrates_to_one_over_the_slope_plane() {
    let lobe = Lobe::from_moments(
        DVec2::new(0.2, -0.1),
        [0.2f64.powi(2) + 0.05, 0.01 + 0.02, -0.02 + 0.01],
        0.01,
    );
    let total = integrate_slopes(&lobe, 3.0, 600);
    assert!((total - 1.0).abs() < 1e-3, "integral {total}");
}

#[test]
fn ndf_is_normalised_over_the_hemisphere() {
    // Integral of D(h) (h.z) over directions = 1 for a projected-area normalised NDF.
    let lobe = Lobe::from_covariance(DVec2::new(0.1, 0.05), [0.04, 0.02, 0.005], 0.0);
    let (nt, np) = (800, 400);
    let mut sum = 0.0;
    for i in 0..nt {
        let theta = (i as f64 + 0.5) / nt as f64 * std::f64::consts::FRAC_PI_2;
        for j in 0..np {
            let phi = (j as f64 + 0.5) / np as f64 * 2.0 * std::f64::consts::PI;
            let h = DVec3::new(
                theta.sin() * phi.cos(),
                theta.sin() * phi.sin(),
                theta.cos(),
            );
            sum += lobe.ndf(h) * h.z * theta.sin();
        }
    }
    sum *= (std::f64::consts::FRAC_PI_2 / nt as f64) * (2.0 * std::f64::consts::PI / np as f64);
    assert!((sum - 1.0).abs() < 2e-3, "hemisphere integral {sum}");
}

#[test]
fn isotropic_lobe_matches_the_closed_form_gaussian() {
    let v = 0.03;
    let lobe = Lobe::from_covariance(DVec2::ZERO, [0.0, 0.0, 0.0], v);
    for s in [DVec2::ZERO, DVec2::new(0.1, 0.0), DVec2::new(0.05, -0.2)] {
        let want = (-s.length_squared() / (2.0 * v)).exp() / (2.0 * std::f64::consts::PI * v);
        assert!((lobe.density(s) - want).abs() < 1e-12 * want.max(1.0));
    }
}

#[test]
fn guards_never_produce_nan_or_inf() {
    let cases: Vec<(DVec2, [f64; 3], f64)> = vec![
        (DVec2::ZERO, [0.0, 0.0, 0.0], 0.0), // mirror, no base variance
        (DVec2::new(1.0, 0.0), [0.5, 0.0, 0.0], 1.0 / 256.0), // M < B^2 (rounding)
        (DVec2::new(0.3, 0.3), [0.09, 0.09, 0.5], 0.0), // indefinite covariance
        (DVec2::new(11.4, -11.4), [130.0, 130.0, -130.0], 1e-4), // grazing slopes
        (DVec2::new(f64::NAN, 0.0), [f64::INFINITY, 0.0, 0.0], 0.01),
    ];
    let dirs = [
        DVec3::Z,
        DVec3::new(0.999, 0.0, 0.0447).normalize(),
        DVec3::new(0.0, 1.0, 1e-9).normalize(),
        DVec3::new(0.3, 0.2, -0.5),
    ];
    for (b, m, v) in cases {
        let lobe = Lobe::from_moments(b, m, v);
        assert!(lobe.det() > 0.0 && lobe.det().is_finite());
        for h in dirs {
            let h = h.normalize();
            for value in [
                lobe.ndf(h),
                eval::specular_thesis(&lobe, h, DVec3::Z),
                eval::specular_microfacet(&lobe, h, DVec3::Z, 0.04),
            ] {
                assert!(
                    value.is_finite() && value >= 0.0,
                    "b {b:?} m {m:?}: {value}"
                );
            }
        }
    }
}

#[test]
fn degenerate_covariance_falls_back_to_the_base_lobe() {
    let base = 1.0 / 64.0;
    let degenerate = Lobe::from_covariance(DVec2::new(0.1, 0.0), [0.0, 0.0, 0.3], 0.0);
    assert_eq!(
        degenerate.cov,
        [eval::MIN_VARIANCE, eval::MIN_VARIANCE, 0.0]
    );
    let with_base = Lobe::from_covariance(DVec2::new(0.1, 0.0), [-1.0, -1.0, 0.0], base);
    assert_eq!(with_base.cov, [base, base, 0.0]);
}

/// Box-Muller normal deviates from a reproducible LCG.
fn gaussians(n: usize, seed: u64) -> Vec<(f64, f64)> {
    let mut s = seed;
    let mut u = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((s >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    };
    (0..n)
        .map(|_| {
            let (a, b) = (u(), u());
            let r = (-2.0 * a.ln()).sqrt();
            (
                r * (2.0 * std::f64::consts::PI * b).cos(),
                r * (2.0 * std::f64::consts::PI * b).sin(),
            )
        })
        .collect()
}

#[test]
fn view_plane_transform_matches_brute_force_sampling() {
    // A tangent frame tilted 40 degrees from the view axis and twisted.
    let n = DVec3::new(0.5, 0.3, 0.8).normalize();
    let t = DVec3::new(1.0, 0.0, -0.5).cross(n).cross(n).normalize() * -1.0;
    let b = n.cross(t);
    let frame = DMat3::from_cols(t, b, n);
    let mean = DVec2::new(0.05, -0.03);
    let cov = [0.004, 0.002, 0.0008];
    let base = 0.001;
    let (mu, sv) = eval::to_view_plane(&frame, mean, cov, base);

    // Sample x ~ N(mean, cov + base I) via Cholesky and map through s(x).
    let (a, c) = (cov[0] + base, cov[1] + base);
    let l11 = a.sqrt();
    let l21 = cov[2] / l11;
    let l22 = (c - l21 * l21).sqrt();
    let samples = gaussians(200_000, 42);
    let mapped: Vec<DVec2> = samples
        .iter()
        .map(|&(g1, g2)| eval::view_slope(&frame, mean + DVec2::new(l11 * g1, l21 * g1 + l22 * g2)))
        .collect();
    let m = mapped.iter().fold(DVec2::ZERO, |s, v| s + *v) / mapped.len() as f64;
    let (mut xx, mut yy, mut xy) = (0.0, 0.0, 0.0);
    for v in &mapped {
        let d = *v - m;
        xx += d.x * d.x;
        yy += d.y * d.y;
        xy += d.x * d.y;
    }
    let k = mapped.len() as f64;
    let (xx, yy, xy) = (xx / k, yy / k, xy / k);
    // Linearisation error is second order in the spread (~0.07 in slope): a few percent.
    assert!(
        (mu - m).length() < 0.01 * (1.0 + m.length()),
        "mean {mu:?} vs {m:?}"
    );
    for (got, want, what) in [(sv[0], xx, "xx"), (sv[1], yy, "yy"), (sv[2], xy, "xy")] {
        assert!(
            (got - want).abs() < 0.05 * xx.max(yy),
            "{what}: formula {got} vs sampled {want}"
        );
    }
}

#[test]
fn view_ndf_reduces_to_the_tangent_ndf_when_frames_agree() {
    let lobe = Lobe::from_covariance(DVec2::ZERO, [0.02, 0.01, 0.0], 0.0);
    for h in [
        DVec3::Z,
        DVec3::new(0.1, 0.05, 1.0).normalize(),
        DVec3::new(-0.2, 0.1, 0.9).normalize(),
    ] {
        let a = eval::ndf_view(&lobe, h);
        let b = lobe.ndf(h);
        assert!((a - b).abs() < 1e-9 * b.max(1.0), "{a} vs {b}");
    }
}

/// With a mean slope the two NDFs differ (the view NDF is measured against the mean normal
/// `n`), and each keeps its own normalisation, checked by brute force over the hemisphere:
/// `int D_v(h) (h . n) dw = 1` and `int D(h) h.z dw = 1`, for a tilted, anisotropic,
/// correlated lobe.
#[test]
fn the_view_ndf_of_a_tilted_lobe_is_normalised_against_its_mean_normal() {
    let mean = DVec2::new(0.3, -0.2);
    let lobe = Lobe::from_covariance(mean, [0.02, 0.01, 0.004], 0.0);
    let n = DVec3::new(mean.x, mean.y, 1.0).normalize();
    let (nt, np) = (1500, 1500);
    let (dt, dp) = (
        std::f64::consts::FRAC_PI_2 / nt as f64,
        2.0 * std::f64::consts::PI / np as f64,
    );
    let (mut view, mut tangent, mut differ) = (0.0, 0.0, 0.0f64);
    for i in 0..nt {
        let theta = (i as f64 + 0.5) * dt;
        let dw = theta.sin() * dt * dp;
        for j in 0..np {
            let phi = (j as f64 + 0.5) * dp;
            let h = DVec3::new(
                theta.sin() * phi.cos(),
                theta.sin() * phi.sin(),
                theta.cos(),
            );
            let (a, b) = (eval::ndf_view(&lobe, h), lobe.ndf(h));
            view += a * h.dot(n).max(0.0) * dw;
            tangent += b * h.z * dw;
            differ = differ.max((a - b).abs() / b.max(1e-300));
        }
    }
    assert!((view - 1.0).abs() < 2e-3, "int D_v (h.n) dw = {view}");
    assert!((tangent - 1.0).abs() < 2e-3, "int D h.z dw = {tangent}");
    // At the mean's direction D_v / D = h.z / (h . n) = n.z: a test that both are not one
    // expression.
    assert!(
        differ > 0.01,
        "the view NDF equals the tangent NDF: {differ}"
    );
    let h = n;
    let ratio = eval::ndf_view(&lobe, h) / lobe.ndf(h);
    assert!((ratio - h.z / h.dot(n)).abs() < 1e-12, "{ratio}");
}
