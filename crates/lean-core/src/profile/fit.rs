//! Fitting a sum of Gaussians to a radial diffusion profile (Jensen's dipole for marble).
//!
//! The variances are shared by the three channels, the weights are each channel's own and
//! non-negative. For given variances the weights are a linear least-squares problem
//! (non-negative, solved exactly); what is hard is the variances, a non-convex search. The
//! fit grows one Gaussian at a time: each count starts from the previous count's variances
//! plus the candidate (on a log grid) that lowers the error most, then refines every
//! variance by a pattern search in log variance that accepts only improvements. So the
//! error can never rise with the count: a count that cannot improve on the previous one
//! keeps it (and returns fewer Gaussians). The greedy merge of an over-complete grid that
//! came before could, and did: marble lost with 3 Gaussians against 2 (0.4998 against
//! 0.4946).
//!
//! Two norms of the relative error, per channel, the largest over RGB reported:
//! * [`FitMetric::Area`], `int (R - F)^2 r dr / int R^2 r dr`: the 2D L2 distance of the
//!   kernels, what an image convolved with them differs by; its weight sits near the centre,
//!   where the profile peaks.
//! * [`FitMetric::Radial`], the L2 distance of `r R(r)`: the density of what a blur spreads
//!   to distance `r`, weighing the far field more.

use std::f64::consts::PI;

use super::{Gaussian, Profile, gaussian};

/// Which relative L2 error a fit minimises (both are reported).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FitMetric {
    /// The 2D L2 distance of the kernels (weight `r`).
    Area,
    /// The L2 distance of `r R(r)` (weight `r^2`).
    Radial,
}

impl FitMetric {
    fn weight(self, r: f64) -> f64 {
        match self {
            FitMetric::Area => r,
            FitMetric::Radial => r * r,
        }
    }
}

/// A fitted profile and its errors in both norms (largest over RGB).
#[derive(Debug, Clone, PartialEq)]
pub struct SumFit {
    pub profile: Profile,
    /// Relative 2D L2 error of the kernel ([`FitMetric::Area`]).
    pub area_error: f64,
    /// Relative L2 error of `r R(r)` ([`FitMetric::Radial`]).
    pub radial_error: f64,
}

/// The sampled target and what evaluating a set of variances needs.
struct Problem {
    rs: Vec<f64>,
    /// The target per channel, normalised to unit integral `2 pi int R r dr`.
    target: [Vec<f64>; 3],
    metric: FitMetric,
    weights: Weights,
}

/// Candidate variances per decade of the search range, and the pattern search's finest step
/// (in log variance).
const GRID_PER_DECADE: f64 = 12.0;
const FINEST_STEP: f64 = 1e-3;

impl Problem {
    fn new(
        target: &dyn Fn(f64) -> [f64; 3],
        r_max: f64,
        metric: FitMetric,
        weights: Weights,
    ) -> Self {
        let n = 800;
        let rs: Vec<f64> = (0..n)
            .map(|i| (i as f64 + 0.5) / n as f64 * r_max)
            .collect();
        let raw: Vec<[f64; 3]> = rs.iter().map(|&r| target(r)).collect();
        let dr = r_max / n as f64;
        let target = std::array::from_fn(|c| {
            let norm = rs.iter().zip(&raw).map(|(r, v)| v[c] * r).sum::<f64>() * dr * 2.0 * PI;
            raw.iter().map(|v| v[c] / norm).collect()
        });
        Self {
            rs,
            target,
            metric,
            weights,
        }
    }

    /// Each channel's best weights for `variances` in the metric (non-negative; summing to
    /// 1 where the fit asks).
    fn weights(&self, variances: &[f64]) -> Vec<[f64; 3]> {
        let basis: Vec<Vec<f64>> = variances
            .iter()
            .map(|&v| self.rs.iter().map(|&r| gaussian(v, r)).collect())
            .collect();
        let w: Vec<f64> = self.rs.iter().map(|&r| self.metric.weight(r)).collect();
        let mut out = vec![[0.0; 3]; variances.len()];
        for c in 0..3 {
            let x = nnls(&basis, &self.target[c], &w, self.weights);
            for (o, xi) in out.iter_mut().zip(x) {
                o[c] = xi;
            }
        }
        out
    }

    fn profile(&self, variances: &[f64]) -> Profile {
        let gaussians = variances
            .iter()
            .zip(self.weights(variances))
            .map(|(&variance, weights)| Gaussian { variance, weights })
            .collect();
        Profile { gaussians }
    }

    /// The relative error of `profile` in `metric`, the largest over RGB.
    fn error_of(&self, profile: &Profile, metric: FitMetric) -> f64 {
        let fitted: Vec<[f64; 3]> = self.rs.iter().map(|&r| profile.eval(r)).collect();
        (0..3)
            .map(|c| {
                let (mut num, mut den) = (0.0, 0.0);
                for ((r, f), t) in self.rs.iter().zip(&fitted).zip(&self.target[c]) {
                    let w = metric.weight(*r);
                    num += (f[c] - t).powi(2) * w;
                    den += t * t * w;
                }
                (num / den).sqrt()
            })
            .fold(0.0, f64::max)
    }

    fn error(&self, variances: &[f64]) -> f64 {
        self.error_of(&self.profile(variances), self.metric)
    }

    /// Refine `variances` (error `err`) by a pattern search in log variance within
    /// `range`, accepting only moves that lower the error; the final error.
    fn refine(&self, variances: &mut [f64], mut err: f64, range: (f64, f64), step: f64) -> f64 {
        let mut step = step;
        while step > FINEST_STEP {
            let mut moved = false;
            for i in 0..variances.len() {
                for dir in [1.0, -1.0] {
                    let old = variances[i];
                    variances[i] = (old * (dir * step).exp()).clamp(range.0, range.1);
                    let e = self.error(variances);
                    if e < err {
                        err = e;
                        moved = true;
                    } else {
                        variances[i] = old;
                    }
                }
            }
            if !moved {
                step /= 2.0;
            }
        }
        err
    }
}

/// Fit 1, 2, ... up to `max_count` (at most [`MAX_GAUSSIANS`]) Gaussians with variances in
/// `[v_min, v_max]` mm^2 to `target` on `r` in `[0, r_max]` mm, minimising `metric`, the
/// target normalised to unit integral first; the fits in one run, each count grown from the
/// one before (a count that cannot improve on it repeats it), so the error never rises with
/// the count.
pub fn fit_sequence(
    target: &dyn Fn(f64) -> [f64; 3],
    max_count: usize,
    (v_min, v_max): (f64, f64),
    r_max: f64,
    (metric, weights): (FitMetric, Weights),
) -> Vec<SumFit> {
    let problem = Problem::new(target, r_max, metric, weights);
    let decades = (v_max / v_min).log10();
    let n = (decades * GRID_PER_DECADE).ceil().max(1.0) as usize;
    let grid: Vec<f64> = (0..=n)
        .map(|i| v_min * (v_max / v_min).powf(i as f64 / n as f64))
        .collect();
    let step = (v_max / v_min).ln() / n as f64;
    let mut best: Vec<f64> = Vec::new();
    let mut best_err = f64::INFINITY;
    let mut fits = Vec::new();
    for _ in 0..max_count.clamp(1, MAX_GAUSSIANS) {
        let (mut vs, mut err) = (Vec::new(), f64::INFINITY);
        for &v in &grid {
            let mut cand = best.clone();
            cand.push(v);
            let e = problem.error(&cand);
            if e < err {
                (vs, err) = (cand, e);
            }
        }
        let err = problem.refine(&mut vs, err, (v_min, v_max), step);
        if err < best_err {
            (best, best_err) = (vs, err);
        }
        let mut sorted = best.clone();
        sorted.sort_by(f64::total_cmp);
        let profile = problem.profile(&sorted);
        fits.push(SumFit {
            area_error: problem.error_of(&profile, FitMetric::Area),
            radial_error: problem.error_of(&profile, FitMetric::Radial),
            profile,
        });
    }
    fits
}

/// Whether a fit's weights are free or each channel's sum to 1.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Weights {
    /// Each channel's weights sum to 1: the profile conserves energy (the albedo lives in
    /// the colour texture). What a profile the passes blur with needs.
    SumToOne,
    /// Any non-negative weights: the plain least-squares fit, to compare with other fits.
    Free,
}

/// The most Gaussians `nnls` solves for (it tries every subset of them).
pub const MAX_GAUSSIANS: usize = 10;

/// Non-negative least squares `min sum_i w_i (A x - y)_i^2`, with `sum x = 1` where
/// `weights` asks, solved exactly: the optimum is the unconstrained (or equality
/// constrained) optimum on its support, so every support is solved by its normal equations
/// and the best non-negative solution kept (2^k small systems; k is at most
/// [`MAX_GAUSSIANS`]).
fn nnls(basis: &[Vec<f64>], y: &[f64], w: &[f64], weights: Weights) -> Vec<f64> {
    let k = basis.len();
    assert!(k <= MAX_GAUSSIANS, "at most {MAX_GAUSSIANS} Gaussians");
    let dot = |a: &[f64], b: &[f64]| {
        a.iter()
            .zip(b)
            .zip(w)
            .map(|((x, y), w)| x * y * w)
            .sum::<f64>()
    };
    let gram: Vec<Vec<f64>> = (0..k)
        .map(|i| (0..k).map(|j| dot(&basis[i], &basis[j])).collect())
        .collect();
    let rhs: Vec<f64> = (0..k).map(|i| dot(&basis[i], y)).collect();
    // The objective up to the constant y^T W y.
    let cost = |x: &[f64]| -> f64 {
        (0..k)
            .map(|i| x[i] * ((0..k).map(|j| gram[i][j] * x[j]).sum::<f64>() - 2.0 * rhs[i]))
            .sum()
    };
    let mut best = (f64::INFINITY, vec![0.0; k]);
    for support in 1u32..(1 << k) {
        let idx: Vec<usize> = (0..k).filter(|i| support & (1 << i) != 0).collect();
        let m = idx.len();
        let constrained = weights == Weights::SumToOne;
        let n = m + constrained as usize;
        // [G_SS 1; 1^T 0] [x; mu] = [b_S; 1], or G_SS x = b_S.
        let mut a = vec![vec![0.0; n + 1]; n];
        for (r, &i) in idx.iter().enumerate() {
            for (c, &j) in idx.iter().enumerate() {
                a[r][c] = gram[i][j];
            }
            a[r][n] = rhs[i];
            if constrained {
                a[r][m] = 1.0;
                a[m][r] = 1.0;
            }
        }
        if constrained {
            a[m][n] = 1.0;
        }
        let Some(sol) = solve(a) else { continue };
        if sol[..m].iter().any(|&v| v < 0.0) {
            continue;
        }
        let mut x = vec![0.0; k];
        for (r, &i) in idx.iter().enumerate() {
            x[i] = sol[r];
        }
        let c = cost(&x);
        if c < best.0 {
            best = (c, x);
        }
    }
    best.1
}

/// Solve the augmented system `a` (n rows of n + 1) by Gaussian elimination with partial
/// pivoting; `None` where it is singular.
fn solve(mut a: Vec<Vec<f64>>) -> Option<Vec<f64>> {
    let n = a.len();
    let scale = a
        .iter()
        .flat_map(|r| r[..n].iter())
        .fold(0.0f64, |m, v| m.max(v.abs()));
    for col in 0..n {
        let p = (col..n).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[p][col].abs() <= 1e-13 * scale {
            return None;
        }
        a.swap(col, p);
        let (top, rest) = a.split_at_mut(col + 1);
        let pivot = &top[col];
        for row in rest {
            let f = row[col] / pivot[col];
            for (v, p) in row[col..].iter_mut().zip(&pivot[col..]) {
                *v -= f * p;
            }
        }
    }
    let mut x = vec![0.0; n];
    for r in (0..n).rev() {
        let s: f64 = (r + 1..n).map(|c| a[r][c] * x[c]).sum();
        x[r] = (a[r][n] - s) / a[r][r];
    }
    Some(x)
}
