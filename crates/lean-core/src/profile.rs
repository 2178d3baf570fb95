//! Diffusion profiles as sums of Gaussians (SPEC section 6) for the screen-space SSS passes.
//!
//! `R(r) = sum_i w_i G(v_i, r)`, `G(v, r) = exp(-r^2 / 2v) / (2 pi v)`, variances in mm^2,
//! weights per RGB channel. [`Profile::skin`] is d'Eon's six-Gaussian fit; [`Profile::marble`]
//! is fitted here to Jensen et al. 2001's dipole with their measured marble parameters;
//! [`Profile::for_pixel_scale`] keeps only the Gaussians a given pixel size can show.

use std::f64::consts::PI;

pub mod fit;
pub mod surface;

pub use fit::{FitMetric, SumFit, Weights, fit_sequence};

/// One Gaussian of a profile.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gaussian {
    /// Variance in mm^2 (0: no blur, the identity).
    pub variance: f64,
    /// Weight per RGB channel.
    pub weights: [f64; 3],
}

/// A sum-of-Gaussians diffusion profile.
#[derive(Debug, Clone, PartialEq)]
pub struct Profile {
    /// Sorted by variance, narrowest first.
    pub gaussians: Vec<Gaussian>,
}

/// The 2D Gaussian `G(v, r)` (a delta when `v = 0`).
pub fn gaussian(v: f64, r: f64) -> f64 {
    if v <= 0.0 {
        return 0.0;
    }
    (-r * r / (2.0 * v)).exp() / (2.0 * PI * v)
}

/// Jensen et al. 2001 dipole diffuse reflectance `R_d(r)` (r in mm, coefficients in 1/mm).
pub fn dipole(r: f64, sigma_s_reduced: f64, sigma_a: f64, eta: f64) -> f64 {
    let sigma_t = sigma_a + sigma_s_reduced;
    let alpha = sigma_s_reduced / sigma_t;
    let sigma_tr = (3.0 * sigma_a * sigma_t).sqrt();
    let f_dr = -1.440 / (eta * eta) + 0.710 / eta + 0.668 + 0.0636 * eta;
    let a = (1.0 + f_dr) / (1.0 - f_dr);
    let zr = 1.0 / sigma_t;
    let zv = zr * (1.0 + 4.0 * a / 3.0);
    let dr = (r * r + zr * zr).sqrt();
    let dv = (r * r + zv * zv).sqrt();
    let term = |z: f64, d: f64| z * (sigma_tr * d + 1.0) * (-sigma_tr * d).exp() / (d * d * d);
    alpha / (4.0 * PI) * (term(zr, dr) + term(zv, dv))
}

/// Jensen et al. 2001 marble: reduced scattering, absorption (1/mm, RGB) and eta.
pub const MARBLE_SIGMA_S: [f64; 3] = [2.19, 2.62, 3.00];
pub const MARBLE_SIGMA_A: [f64; 3] = [0.0021, 0.0041, 0.0071];
pub const MARBLE_ETA: f64 = 1.3;

/// A fit and its error.
#[derive(Debug, Clone, PartialEq)]
pub struct Fit {
    pub profile: Profile,
    /// Largest over RGB of the relative 2D L2 error `sqrt(int (R - F)^2 r dr / int R^2 r dr)`.
    pub error: f64,
}

impl Profile {
    /// No scattering: all the weight in a Gaussian of variance 0, the identity.
    pub fn identity() -> Self {
        Self {
            gaussians: vec![Gaussian {
                variance: 0.0,
                weights: [1.0; 3],
            }],
        }
    }

    /// All the weight in one Gaussian of `variance` (mm^2), after the identity term with
    /// weight 0 (the narrowest entry a cascade starts from).
    pub fn single(variance: f64) -> Self {
        Self {
            gaussians: vec![
                Gaussian {
                    variance: 0.0,
                    weights: [0.0; 3],
                },
                Gaussian {
                    variance,
                    weights: [1.0; 3],
                },
            ],
        }
    }

    /// Standard deviation (mm) of the widest Gaussian.
    pub fn widest_sigma(&self) -> f64 {
        self.gaussians
            .iter()
            .map(|g| g.variance)
            .fold(0.0, f64::max)
            .sqrt()
    }

    /// d'Eon, Luebke & Enderton's skin (GPU Gems 3, ch. 14, table 14-1).
    pub fn skin() -> Self {
        let g = |v: f64, r: f64, gr: f64, b: f64| Gaussian {
            variance: v,
            weights: [r, gr, b],
        };
        Profile {
            gaussians: vec![
                g(0.0064, 0.233, 0.455, 0.649),
                g(0.0484, 0.100, 0.336, 0.344),
                g(0.187, 0.118, 0.198, 0.0),
                g(0.567, 0.113, 0.007, 0.007),
                g(1.99, 0.358, 0.004, 0.0),
                g(7.41, 0.078, 0.0, 0.0),
            ],
        }
    }

    /// Marble: at most `count` Gaussians fitted to the dipole of Jensen's marble over 0-60
    /// mm, each channel normalised to sum 1 (the albedo lives in the colour texture). The fit
    /// minimises the 2D L2 error of the kernel ([`FitMetric::Area`]), the norm in which
    /// [`Profile::for_pixel_scale`]'s budget then measures what dropping Gaussians costs: one
    /// norm from the fit to the image.
    pub fn marble(count: usize) -> SumFit {
        Self::marble_fits(count).pop().expect("at least one fit")
    }

    /// [`Profile::marble`] of 1, 2, ... up to `max_count` Gaussians, in one run.
    pub fn marble_fits(max_count: usize) -> Vec<SumFit> {
        let target = |r: f64| -> [f64; 3] {
            std::array::from_fn(|c| dipole(r, MARBLE_SIGMA_S[c], MARBLE_SIGMA_A[c], MARBLE_ETA))
        };
        fit_sequence(
            &target,
            max_count,
            (0.01, 400.0),
            60.0,
            (FitMetric::Area, Weights::SumToOne),
        )
    }

    /// `R(r)` per channel.
    pub fn eval(&self, r: f64) -> [f64; 3] {
        let mut out = [0.0; 3];
        for g in &self.gaussians {
            let v = gaussian(g.variance, r);
            for (o, w) in out.iter_mut().zip(g.weights) {
                *o += w * v;
            }
        }
        out
    }

    /// Sum of the weights per channel.
    pub fn total(&self) -> [f64; 3] {
        let mut t = [0.0; 3];
        for g in &self.gaussians {
            for (o, w) in t.iter_mut().zip(g.weights) {
                *o += w;
            }
        }
        t
    }

    /// The fewest Gaussians that reproduce this profile within `budget` as seen at a pixel
    /// of `pixel_mm` millimetres. The error is the relative L2 distance between the 2D kernels
    /// the separable cascade really applies (discrete Gaussians at whole pixels). Gaussians
    /// narrower than half a pixel become the identity (variance 0: no blur, no cost; this
    /// step is taken whatever it costs and is included in the reported error), then
    /// neighbours are merged (moment-preserving) while the error stays within budget.
    pub fn for_pixel_scale(&self, pixel_mm: f64, budget: f64) -> Fit {
        let half_px2 = (0.5 * pixel_mm).powi(2);
        let mut gs: Vec<Gaussian> = self
            .gaussians
            .iter()
            .map(|g| Gaussian {
                variance: if g.variance < half_px2 {
                    0.0
                } else {
                    g.variance
                },
                ..*g
            })
            .collect();
        merge_equal_variances(&mut gs);
        let radius = pixel_radius(self, pixel_mm);
        let seen = |p: &Profile| pixel_kernel(p, pixel_mm, radius);
        let reference = seen(self);
        loop {
            if gs.len() <= 1 {
                break;
            }
            // Try every adjacent merge; keep the best if it fits the budget.
            let mut best: Option<(f64, Vec<Gaussian>)> = None;
            for i in 0..gs.len() - 1 {
                let mut cand = gs.clone();
                let (a, b) = (cand[i], cand[i + 1]);
                let wa: f64 = a.weights.iter().sum();
                let wb: f64 = b.weights.iter().sum();
                let v = if a.variance == 0.0 {
                    0.0
                } else {
                    (a.variance * wa + b.variance * wb) / (wa + wb).max(1e-300)
                };
                cand[i] = Gaussian {
                    variance: v,
                    weights: std::array::from_fn(|c| a.weights[c] + b.weights[c]),
                };
                cand.remove(i + 1);
                let e = relative_error_flat(
                    &reference,
                    &seen(&Profile {
                        gaussians: cand.clone(),
                    }),
                );
                if best.as_ref().is_none_or(|(be, _)| e < *be) {
                    best = Some((e, cand));
                }
            }
            match best {
                Some((e, cand)) if e <= budget => gs = cand,
                _ => break,
            }
        }
        let profile = Profile { gaussians: gs };
        let error = relative_error_flat(&reference, &seen(&profile));
        Fit { profile, error }
    }

    /// The cascade that runs this profile on screen at a pixel of `pixel_mm` millimetres:
    /// [`Profile::for_pixel_scale`] within `budget`, then the two narrowest blurred
    /// Gaussians merged (moment-preserving) until at most `max_blurs` blurs remain. The
    /// runtime's passes and the CPU reference ([`crate::screen::cascade`]) both run this.
    pub fn cascade(&self, pixel_mm: f64, budget: f64, max_blurs: usize) -> Cascade {
        let mut fit = self.for_pixel_scale(pixel_mm, budget);
        let gs = &mut fit.profile.gaussians;
        while gs.iter().filter(|g| g.variance > 0.0).count() > max_blurs {
            let i = gs
                .iter()
                .position(|g| g.variance > 0.0)
                .expect("more blurred Gaussians than max_blurs");
            let (a, b) = (gs[i], gs[i + 1]);
            let (wa, wb): (f64, f64) = (a.weights.iter().sum(), b.weights.iter().sum());
            gs[i] = Gaussian {
                variance: (a.variance * wa + b.variance * wb) / (wa + wb).max(1e-300),
                weights: std::array::from_fn(|c| a.weights[c] + b.weights[c]),
            };
            gs.remove(i + 1);
        }
        let widths = fit.profile.cascade_widths();
        let gs = &fit.profile.gaussians;
        let identity = gs
            .iter()
            .filter(|g| g.variance == 0.0)
            .fold([0.0; 3], |acc, g| {
                std::array::from_fn(|c| acc[c] + g.weights[c])
            });
        let steps = gs
            .iter()
            .filter(|g| g.variance > 0.0)
            .zip(widths)
            .map(|(g, width_mm)| CascadeStep {
                width_mm,
                weights: g.weights,
            })
            .collect();
        Cascade {
            identity,
            steps,
            error: fit.error,
        }
    }

    /// Standard deviations of the cascade's blurs, in mm: blur i widens the previous result by
    /// `sqrt(v_i - v_{i-1})` (the identity term, variance 0, needs no blur).
    pub fn cascade_widths(&self) -> Vec<f64> {
        let mut prev = 0.0;
        self.gaussians
            .iter()
            .filter(|g| g.variance > 0.0)
            .map(|g| {
                let w = (g.variance - prev).max(0.0).sqrt();
                prev = g.variance;
                w
            })
            .collect()
    }
}

/// A profile as the screen-space cascade runs it ([`Profile::cascade`]): the input times
/// `identity`, plus each step's blur of the running image times its weights.
#[derive(Debug, Clone, PartialEq)]
pub struct Cascade {
    /// RGB weights of the unblurred input (the Gaussians narrower than half a pixel).
    pub identity: [f64; 3],
    pub steps: Vec<CascadeStep>,
    /// The fit's relative error before the merges down to `max_blurs`
    /// ([`Fit::error`]).
    pub error: f64,
}

/// One blur of a [`Cascade`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CascadeStep {
    /// Standard deviation of this blur in mm (it widens the previous result).
    pub width_mm: f64,
    /// RGB weights of its result.
    pub weights: [f64; 3],
}

fn merge_equal_variances(gs: &mut Vec<Gaussian>) {
    gs.sort_by(|a, b| a.variance.partial_cmp(&b.variance).unwrap());
    let mut out: Vec<Gaussian> = Vec::with_capacity(gs.len());
    for g in gs.drain(..) {
        match out.last_mut() {
            Some(last) if last.variance == g.variance => {
                for c in 0..3 {
                    last.weights[c] += g.weights[c];
                }
            }
            _ => out.push(g),
        }
    }
    *gs = out;
}

/// The 2D kernel the separable cascade applies at `pixel_mm` per pixel: each Gaussian as a
/// normalised discrete Gaussian sampled at whole pixels in x and y (variance 0: a delta), on a
/// grid wide enough for the widest one. Flattened, per channel.
fn pixel_kernel(p: &Profile, pixel_mm: f64, radius: i64) -> Vec<[f64; 3]> {
    let side = (2 * radius + 1) as usize;
    let mut k = vec![[0.0; 3]; side * side];
    for g in &p.gaussians {
        let sigma = g.variance.sqrt() / pixel_mm;
        let w1: Vec<f64> = (-radius..=radius)
            .map(|x| {
                if sigma <= 0.0 {
                    (x == 0) as u8 as f64
                } else {
                    (-(x * x) as f64 / (2.0 * sigma * sigma)).exp()
                }
            })
            .collect();
        let sum: f64 = w1.iter().sum();
        for (iy, wy) in w1.iter().enumerate() {
            for (ix, wx) in w1.iter().enumerate() {
                let w = wx * wy / (sum * sum);
                for (o, gw) in k[iy * side + ix].iter_mut().zip(g.weights) {
                    *o += gw * w;
                }
            }
        }
    }
    k
}

fn pixel_radius(p: &Profile, pixel_mm: f64) -> i64 {
    let widest = p.widest_sigma() / pixel_mm;
    (3.0 * widest).ceil().clamp(1.0, 256.0) as i64
}

/// Relative L2 distance per channel (largest over RGB) of two flattened kernels.
fn relative_error_flat(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    (0..3)
        .map(|c| {
            let num: f64 = a.iter().zip(b).map(|(x, y)| (x[c] - y[c]).powi(2)).sum();
            let den: f64 = a.iter().map(|x| x[c] * x[c]).sum();
            if den > 0.0 { (num / den).sqrt() } else { 0.0 }
        })
        .fold(0.0, f64::max)
}
