//! Diffusion profiles: d'Eon's table, the marble fit against Jensen's dipole, and the
//! pixel-scale fitter.

use lean_core::profile::{self, FitMetric, Profile, Weights};

#[test]
fn skin_weights_sum_to_one_per_channel() {
    let t = Profile::skin().total();
    for c in t {
        assert!((c - 1.0).abs() < 0.002, "{t:?}");
    }
}

#[test]
fn each_gaussian_integrates_to_one_in_2d() {
    for v in [0.0064, 0.5, 7.41] {
        let r_max = 10.0 * f64::sqrt(v);
        let n = 20_000;
        let dr = r_max / n as f64;
        let s: f64 = (0..n)
            .map(|i| {
                let r = (i as f64 + 0.5) * dr;
                profile::gaussian(v, r) * 2.0 * std::f64::consts::PI * r * dr
            })
            .sum();
        assert!((s - 1.0).abs() < 1e-6, "v {v}: {s}");
    }
}

#[test]
fn dipole_is_positive_and_decreasing() {
    let mut prev = f64::INFINITY;
    for i in 0..200 {
        let r = i as f64 * 0.2;
        let v = profile::dipole(r, 2.19, 0.0021, 1.3);
        assert!(v > 0.0 && v < prev, "r {r}");
        prev = v;
    }
}

/// The dipole's profile integrates over the plane to Jensen et al. 2001's closed form of the
/// total diffuse reflectance, `R_d = a'/2 (1 + exp(-4/3 A sqrt(3(1 - a')))) exp(-sqrt(3(1 -
/// a')))` (their equation 6 integrated: a separate expression, not the profile's), for
/// marble's three channels and for a thin, bright and a dark material.
#[test]
fn the_dipole_integrates_to_jensens_total_diffuse_reflectance() {
    let mut media: Vec<(f64, f64, f64)> = (0..3)
        .map(|c| {
            (
                profile::MARBLE_SIGMA_S[c],
                profile::MARBLE_SIGMA_A[c],
                profile::MARBLE_ETA,
            )
        })
        .collect();
    media.extend([(0.74, 0.032, 1.3), (1.0, 0.5, 1.5)]);
    for (sigma_s, sigma_a, eta) in media {
        let alpha = sigma_s / (sigma_s + sigma_a);
        let f_dr = -1.440 / (eta * eta) + 0.710 / eta + 0.668 + 0.0636 * eta;
        let a = (1.0 + f_dr) / (1.0 - f_dr);
        let s = (3.0 * (1.0 - alpha)).sqrt();
        let closed = alpha / 2.0 * (1.0 + (-4.0 / 3.0 * a * s).exp()) * (-s).exp();
        // int 2 pi r R(r) dr = int 2 pi r^2 R(r) d(ln r): trapezoids in ln r from 1e-6 mm to
        // 1e5 mm, where the profile is negligible at both ends.
        let (lo, hi, n) = (1e-6f64.ln(), 1e5f64.ln(), 200_000);
        let h = (hi - lo) / n as f64;
        let f = |u: f64| {
            let r = u.exp();
            2.0 * std::f64::consts::PI * r * r * profile::dipole(r, sigma_s, sigma_a, eta)
        };
        let sum: f64 = (1..n).map(|i| f(lo + i as f64 * h)).sum::<f64>() + 0.5 * (f(lo) + f(hi));
        let integral = sum * h;
        assert!(
            (integral / closed - 1.0).abs() < 1e-4,
            "sigma_s' {sigma_s}, sigma_a {sigma_a}: the profile integrates to {integral}, \
             Jensen's R_d is {closed}"
        );
    }
}

#[test]
fn marble_fit_error_never_rises_with_more_gaussians_and_six_fit_well() {
    let fits = Profile::marble_fits(8);
    let errs: Vec<f64> = fits.iter().map(|f| f.area_error).collect();
    // Strictly better up to six (each count has room to improve), never worse after.
    assert!(errs[..6].windows(2).all(|w| w[1] < w[0]), "{errs:?}");
    assert!(errs.windows(2).all(|w| w[1] <= w[0]), "{errs:?}");
    assert!(errs[5] < 0.02, "six Gaussians: {errs:?}");
    let fit = &fits[5].profile;
    assert!(fit.gaussians.len() <= 6);
    for c in fit.total() {
        assert!((c - 1.0).abs() < 1e-9, "weights sum to 1: {c}");
    }
    // Marble scatters further than skin: its widest Gaussian is wider.
    let widest = |p: &Profile| p.gaussians.iter().map(|g| g.variance).fold(0.0, f64::max);
    assert!(widest(fit) > widest(&Profile::skin()));
}

/// An independent least-squares fit of the same dipole (Jensen 2001's marble, red channel,
/// `r R(r)` over 0-30 mm, free non-negative weights), quoted in issue #15: 45, 17, 7.0, 2.9,
/// 1.3 and 0.54 % for 1 to 6 Gaussians. A fitter stuck in a local minimum lies above it.
#[test]
fn the_free_fit_reaches_an_independent_fits_errors_and_the_constraint_costs_what_it_must() {
    let red = |r: f64| {
        [profile::dipole(
            r,
            profile::MARBLE_SIGMA_S[0],
            profile::MARBLE_SIGMA_A[0],
            profile::MARBLE_ETA,
        ); 3]
    };
    let fit = |w| profile::fit_sequence(&red, 6, (0.01, 400.0), 30.0, (FitMetric::Radial, w));
    let (free, normalised) = (fit(Weights::Free), fit(Weights::SumToOne));
    let theirs = [0.45, 0.17, 0.070, 0.029, 0.013, 0.0054];
    for (k, t) in theirs.iter().enumerate() {
        let ours = free[k].radial_error;
        // Their figures have two digits: within 5%, above or below.
        assert!(
            (ours / t - 1.0).abs() < 0.05,
            "{} Gaussians: {ours} against {t}",
            k + 1
        );
        // Weights that must sum to 1 can only fit worse, and they too improve with the count.
        assert!(normalised[k].radial_error >= ours - 1e-12);
        if k > 0 {
            assert!(normalised[k].radial_error < normalised[k - 1].radial_error);
        }
    }
}

#[test]
fn coarse_pixels_need_fewer_gaussians_and_drop_sub_pixel_ones() {
    let skin = Profile::skin();
    let fine = skin.for_pixel_scale(0.01, 0.02);
    let coarse = skin.for_pixel_scale(1.0, 0.02);
    // Budget 0 only drops the sub-half-pixel Gaussians: that error is the floor.
    let drop_only = skin.for_pixel_scale(1.0, 0.0);
    assert!(fine.error <= 0.02, "fine {}", fine.error);
    assert!(
        coarse.error <= drop_only.error + 0.02,
        "coarse {} vs floor {}",
        coarse.error,
        drop_only.error
    );
    let blurs = |f: &profile::Fit| f.profile.cascade_widths().len();
    assert!(
        blurs(&coarse) < blurs(&fine),
        "{} vs {} blurs",
        blurs(&coarse),
        blurs(&fine)
    );
    // At 1 mm pixels every Gaussian narrower than half a pixel (sigma < 0.5 mm) is the identity.
    for g in &coarse.profile.gaussians {
        assert!(g.variance == 0.0 || g.variance.sqrt() >= 0.5, "{g:?}");
    }
    // Weights are preserved by merging.
    for (a, b) in coarse.profile.total().iter().zip(skin.total()) {
        assert!((a - b).abs() < 1e-12);
    }
    // The cascade skips the identity term.
    assert_eq!(
        coarse.profile.cascade_widths().len(),
        coarse
            .profile
            .gaussians
            .iter()
            .filter(|g| g.variance > 0.0)
            .count()
    );
}

/// The cascade of a profile keeps its total weight per channel (the merges preserve it), its
/// blurs widen one another so that blur i's accumulated variance is the i-th blurred
/// Gaussian's, Gaussians under half a pixel go to the identity, and `max_blurs` bounds the
/// blurs, merging the narrowest first with the weight-averaged variance.
#[test]
fn the_cascade_keeps_weights_chains_variances_and_respects_the_blur_limit() {
    use lean_core::profile::Gaussian;
    let p = Profile {
        gaussians: vec![
            Gaussian {
                variance: 0.0001,
                weights: [0.2, 0.1, 0.1],
            },
            Gaussian {
                variance: 0.04,
                weights: [0.3, 0.2, 0.1],
            },
            Gaussian {
                variance: 0.25,
                weights: [0.1, 0.3, 0.2],
            },
            Gaussian {
                variance: 1.0,
                weights: [0.4, 0.4, 0.6],
            },
        ],
    };
    let pixel_mm = 0.1; // half a pixel: variance 0.0025; the first Gaussian is sub-pixel
    let total = |c: &profile::Cascade| -> [f64; 3] {
        std::array::from_fn(|k| c.identity[k] + c.steps.iter().map(|s| s.weights[k]).sum::<f64>())
    };
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs().max(1.0);
    // Budget 0: nothing merged but the sub-pixel Gaussian into the identity.
    let full = p.cascade(pixel_mm, 0.0, usize::MAX);
    assert_eq!(full.identity, [0.2, 0.1, 0.1]);
    assert_eq!(full.steps.len(), 3);
    let mut acc = 0.0;
    for (s, v) in full.steps.iter().zip([0.04, 0.25, 1.0]) {
        acc += s.width_mm * s.width_mm;
        assert!(close(acc, v), "accumulated variance {acc} against {v}");
    }
    for k in 0..3 {
        assert!(close(total(&full)[k], p.total()[k]));
    }
    // At most one blur: the three blurred Gaussians merged, weights kept, variance the
    // weight-averaged one (merged narrowest first: ((0.04 w1 + 0.25 w2) / (w1 + w2)) then
    // with the widest, which is the plain weighted mean of all three).
    let one = p.cascade(pixel_mm, 0.0, 1);
    assert_eq!(one.steps.len(), 1);
    let w = [0.6, 0.6, 1.4];
    let v = (0.04 * w[0] + 0.25 * w[1] + 1.0 * w[2]) / (w[0] + w[1] + w[2]);
    assert!(close(one.steps[0].width_mm.powi(2), v), "{:?}", one.steps);
    for k in 0..3 {
        assert!(close(total(&one)[k], p.total()[k]));
    }
    assert_eq!(one.identity, full.identity);
}
