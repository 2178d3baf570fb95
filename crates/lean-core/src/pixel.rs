//! The variance a pixel sees (SPEC section 9): the CPU twins of projection.wgsl's pixel
//! terms (`pixel_footprint`, `level0_share`, `level0_grid_taps`, `bilinear_spread`,
//! `view_slope_change`, `smooth_variance` in shaders/lean/functions.wgsl, and the grid of
//! `level0_grid` in material.wgsl), with the same guards and constants.
//!
//! A MIP level's covariance holds the slopes under each of its texels; a pixel sees those
//! under its own footprint plus what turns across it: the mesh's curvature, and when
//! magnified the map's smooth variation between texels.

use glam::{DMat3, DVec2, DVec3};

use crate::eval::guard_z;

/// The texel size of the level a square pixel's footprint takes, over the pixel's size in
/// texels. Bilinear filtering at a level of texel size `s` (in level-0 texels) mixes the
/// texel's own content, a box of `s`, with a tent of `s`: spatial variance
/// `s^2 / 12 + s^2 / 6 = s^2 / 4` per axis. A box pixel covering `p` texels has `p^2 / 12`. The
/// two agree at `s = p / sqrt(3)`; for a slope field linear across the kernel the reported
/// covariance is then the footprint's. The hardware's trilinear choice, `s = p`, reports three
/// times it.
pub const FOOTPRINT_SCALE: f64 = 0.577_350_269_189_625_8;

/// Most taps a [`Footprint`] takes along its major axis before the level coarsens instead.
pub const FOOTPRINT_MAX_TAPS: u32 = 8;

/// A fetch that matches a box pixel's footprint (functions.wgsl `pixel_footprint`): `taps`
/// bilinear samples `spacing` texels apart along `axis`, at the level of texel size
/// `2^level`. The footprint's covariance in texels^2 is `K = (ddx ddx^T + ddy ddy^T) / 12`;
/// the level's kernel `s^2 / 4` matches its minor eigenvalue and the taps'
/// `spacing^2 (taps^2 - 1) / 12` the rest of the major one, with no gap wider than a texel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Footprint {
    /// `log2` of the texel size read; at or below 0, level 0 (magnified).
    pub level: f64,
    /// The major axis, unit, in texels.
    pub axis: DVec2,
    /// Between taps, in texels.
    pub spacing: f64,
    pub taps: u32,
}

impl Footprint {
    /// The footprint of a pixel whose texel-space derivatives are `ddx`, `ddy`.
    pub fn of(ddx: DVec2, ddy: DVec2) -> Self {
        let (kxx, kyy, kxy) = (
            (ddx.x * ddx.x + ddy.x * ddy.x) / 12.0,
            (ddx.y * ddx.y + ddy.y * ddy.y) / 12.0,
            (ddx.x * ddx.y + ddy.x * ddy.y) / 12.0,
        );
        let half_trace = 0.5 * (kxx + kyy);
        let d = (0.25 * (kxx - kyy) * (kxx - kyy) + kxy * kxy)
            .max(0.0)
            .sqrt();
        let (major, minor) = (half_trace + d, (half_trace - d).max(0.0));
        let axis = if kxy.abs() > 1e-20 {
            DVec2::new(major - kyy, kxy).normalize()
        } else if kyy > kxx {
            DVec2::Y
        } else {
            DVec2::X
        };
        let mut s = (2.0 * minor.sqrt()).max(1e-6);
        let extra = major - minor;
        let needed = ((12.0 * extra / (s * s) + 1.0).sqrt() - 1e-4).ceil();
        let taps = needed.clamp(1.0, FOOTPRINT_MAX_TAPS as f64) as u32;
        let n2 = (taps * taps) as f64;
        let mut spacing = 0.0;
        if taps > 1 {
            spacing = (12.0 * extra / (n2 - 1.0)).sqrt();
            if spacing > s {
                s = (12.0 * major / (n2 + 2.0)).sqrt();
                spacing = s;
            }
        }
        let level = s.log2();
        if level <= 0.0 {
            // Level 0 holds no spread of its own: one fetch (its bilinear spread comes off
            // and the smooth term carries the map's variation).
            return Self {
                level,
                axis,
                spacing: 0.0,
                taps: 1,
            };
        }
        Self {
            level,
            axis,
            spacing,
            taps,
        }
    }

    /// The spatial covariance `[xx, yy, xy]` (texels^2) of this fetch's kernel on levels
    /// above 0: the level's `s^2 / 4` and the taps' spread along the axis.
    pub fn kernel_covariance(&self) -> [f64; 3] {
        let s2 = 4f64.powf(self.level);
        let along = self.spacing * self.spacing * ((self.taps * self.taps) as f64 - 1.0) / 12.0;
        let a = self.axis;
        [
            s2 / 4.0 + along * a.x * a.x,
            s2 / 4.0 + along * a.y * a.y,
            along * a.x * a.y,
        ]
    }
}

/// The pixel filter of a box pixel, `k = 1/12` px^2 per axis: the filter `render --reference`
/// integrates (uniform samples over the pixel's square).
pub const BOX_PIXEL_VARIANCE: f64 = 1.0 / 12.0;

/// Tokuyoshi & Kaplanyan 2019's clamp on the added variance (their `kappa`).
pub const SMOOTH_CLAMP: f64 = 0.18;

/// The spread bilinear filtering adds by mixing texels of mean slopes `m` with weights `w`
/// (summing to 1): `sum w m m^T - (sum w m)(sum w m)^T`, as `[xx, yy, xy]`.
pub fn bilinear_spread(m: [DVec2; 4], w: [f64; 4]) -> [f64; 3] {
    let mean = m.iter().zip(w).map(|(m, w)| *m * w).sum::<DVec2>();
    let mut c = [0.0; 3];
    for (m, w) in m.iter().zip(w) {
        let d = *m - mean;
        c[0] += w * d.x * d.x;
        c[1] += w * d.y * d.y;
        c[2] += w * d.x * d.y;
    }
    c
}

/// The first-order change of the view-plane mean slope `mu = m.xy / m.z`, with
/// `m = t b.x + b b.y + n` (`frame` columns `t, b, n` in view space, the same `m.z` guard as
/// [`crate::eval::view_slope`]), for a change `dframe` of the frame and `dmean` of the
/// tangent-space mean slope.
pub fn view_slope_change(frame: &DMat3, mean: DVec2, dframe: &DMat3, dmean: DVec2) -> DVec2 {
    let m = *frame * DVec3::new(mean.x, mean.y, 1.0);
    let mz = guard_z(m.z);
    let dm =
        *dframe * DVec3::new(mean.x, mean.y, 1.0) + frame.x_axis * dmean.x + frame.y_axis * dmean.y;
    (DVec2::new(dm.x, dm.y) - DVec2::new(m.x, m.y) / mz * dm.z) / mz
}

/// `Sigma_smooth = k (dmu/dx dmu/dx^T + dmu/dy dmu/dy^T)` for a pixel filter of variance `k`
/// (px^2 per axis), scaled down so that its trace is at most `kappa`. As `[xx, yy, xy]`.
pub fn smooth_variance(dmu_dx: DVec2, dmu_dy: DVec2, k: f64, kappa: f64) -> [f64; 3] {
    let c = [
        k * (dmu_dx.x * dmu_dx.x + dmu_dy.x * dmu_dy.x),
        k * (dmu_dx.y * dmu_dx.y + dmu_dy.y * dmu_dy.y),
        k * (dmu_dx.x * dmu_dx.y + dmu_dy.x * dmu_dy.y),
    ];
    let trace = c[0] + c[1];
    if trace > kappa {
        c.map(|v| v * kappa / trace)
    } else {
        c
    }
}

/// The share of level 0 in a footprint-matched fetch (`level` from [`Footprint`]): 1 at or
/// below level 0, 0 from level 1, linear between (trilinear's weight). That share is read
/// as a [`level0_grid_points`] grid over the footprint.
pub fn level0_share(level: f64) -> f64 {
    1.0 - level.clamp(0.0, 1.0)
}

/// Taps an axis of the level-0 grid in level 0's share of the default fetch.
pub const LEVEL0_GRID_TAPS: u32 = 2;

/// Taps an axis of a level-0 grid over a footprint whose texel-space derivatives are `ddx`,
/// `ddy`: the fewest no more than half a texel apart along its longer edge, at most
/// `max_taps` ([`LEVEL0_GRID_TAPS`] in the default fetch; more for the exact bound).
pub fn level0_grid_taps(ddx: DVec2, ddy: DVec2, max_taps: u32) -> u32 {
    let edge = ddx.length().max(ddy.length());
    (2.0 * edge).ceil().clamp(1.0, max_taps as f64) as u32
}

/// The `n x n` grid's taps as fractions `(a, b)` of the footprint's edges: the tap at
/// `uv + a ddx + b ddy`, the midpoints of the pixel's square split `n` ways each axis. Each
/// tap fetches the level-0 mean slope, bilinearly interpolated, as a reference sample sees
/// it; the texels' own covariance comes from the centre, its fetch less its four texels'
/// [`bilinear_spread`] less its mean's square.
pub fn level0_grid_points(n: u32) -> impl Iterator<Item = DVec2> {
    let step = 1.0 / n as f64;
    (0..n * n).map(move |k| {
        let (i, j) = ((k % n) as f64, (k / n) as f64);
        DVec2::new((i + 0.5) * step - 0.5, (j + 0.5) * step - 0.5)
    })
}

/// The share of the map's variation the smooth term carries for a fetch whose level-0 share
/// is `level0` read by an `n x n` grid: what the grid misses of a box pixel's variance,
/// exactly `1 / n^2` of it for a slope field linear across the pixel (a midpoint grid's
/// variance is `(1 - 1/n^2)` of the box's). A variance share: the smooth term scales the mean
/// slope's derivatives by its square root.
pub fn smooth_share(level0: f64, n: u32) -> f64 {
    level0 / (n * n) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_square_pixel_reads_the_level_of_the_footprint_scale() {
        for p in [2.0, 5.5, 40.0] {
            let f = Footprint::of(DVec2::new(p, 0.0), DVec2::new(0.0, p));
            assert_eq!(f.taps, 1);
            assert!((2f64.powf(f.level) - p * FOOTPRINT_SCALE).abs() < 1e-12 * p);
        }
        assert!((FOOTPRINT_SCALE - 1.0 / 3f64.sqrt()).abs() < 1e-15);
    }

    #[test]
    fn the_kernel_covariance_is_the_footprints() {
        // Pixels seen ever more obliquely, turned: until the taps run out the kernel is the
        // footprint's covariance; past that it covers the major axis and widens the minor.
        let mut rng = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            (rng >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..500 {
            let (angle, minor, ratio) = (next() * 6.3, 2.0 + 30.0 * next(), 1.0 + 12.0 * next());
            let (c, s) = (angle.cos(), angle.sin());
            let ddx = DVec2::new(c, s) * minor * ratio;
            let ddy = DVec2::new(-s, c) * minor * (0.5 + next());
            let f = Footprint::of(ddx, ddy);
            let k = [
                (ddx.x * ddx.x + ddy.x * ddy.x) / 12.0,
                (ddx.y * ddx.y + ddy.y * ddy.y) / 12.0,
                (ddx.x * ddx.y + ddy.x * ddy.y) / 12.0,
            ];
            if f.level <= 0.0 {
                assert_eq!(f.taps, 1, "magnified: one fetch");
                continue;
            }
            let got = f.kernel_covariance();
            let scale = k[0] + k[1];
            let s = 2f64.powf(f.level);
            assert!(
                f.taps <= 1 || f.spacing <= s * (1.0 + 1e-9),
                "a gap between taps"
            );
            if f.taps < FOOTPRINT_MAX_TAPS {
                for i in 0..3 {
                    assert!(
                        (got[i] - k[i]).abs() < 1e-9 * scale,
                        "{f:?}: {got:?} vs {k:?}"
                    );
                }
            } else {
                // Along the major axis exactly, never narrower anywhere.
                let along = |c: [f64; 3], a: DVec2| {
                    c[0] * a.x * a.x + c[1] * a.y * a.y + 2.0 * c[2] * a.x * a.y
                };
                assert!((along(got, f.axis) - along(k, f.axis)).abs() < 1e-9 * scale);
                let across = f.axis.perp();
                assert!(along(got, across) >= along(k, across) * (1.0 - 1e-9));
            }
        }
    }

    #[test]
    fn bilinear_spread_is_the_weighted_covariance() {
        // Two texels at slopes 0 and 1 on x, half each: variance 1/4; y constant.
        let m = [DVec2::ZERO, DVec2::X, DVec2::ZERO, DVec2::X];
        let c = bilinear_spread(m, [0.25; 4]);
        assert!((c[0] - 0.25).abs() < 1e-15 && c[1] == 0.0 && c[2] == 0.0);
        // One texel carries all the weight: no spread.
        assert_eq!(bilinear_spread(m, [0.0, 1.0, 0.0, 0.0]), [0.0; 3]);
    }

    #[test]
    fn the_smooth_term_is_clamped_on_its_trace() {
        let c = smooth_variance(DVec2::new(3.0, 0.0), DVec2::new(0.0, 4.0), 1.0, 0.5);
        assert!((c[0] + c[1] - 0.5).abs() < 1e-12);
        assert!(
            (c[0] / c[1] - 9.0 / 16.0).abs() < 1e-12,
            "the shape is kept"
        );
        let small = smooth_variance(DVec2::new(0.1, 0.0), DVec2::ZERO, 1.0 / 12.0, 0.18);
        assert!((small[0] - 0.01 / 12.0).abs() < 1e-15);
    }

    #[test]
    fn a_linear_fields_grid_and_smooth_share_make_the_box_pixels_variance() {
        // A slope linear across the pixel, g(p) = G p, over the box uv + a ddx + b ddy with a,
        // b uniform in (-1/2, 1/2): variance (|G ddx|^2 + |G ddy|^2) / 12 (per component),
        // which the grid's taps and the smooth term's share of k (G ddx)^2 + k (G ddy)^2 must
        // make between them for every n.
        let g = glam::DMat2::from_cols_array(&[0.3, -0.2, 0.7, 0.1]);
        let (ddx, ddy) = (DVec2::new(2.5, 0.4), DVec2::new(-0.3, 1.7));
        let (gx, gy) = (g * ddx, g * ddy);
        let want = [
            (gx.x * gx.x + gy.x * gy.x) / 12.0,
            (gx.y * gx.y + gy.y * gy.y) / 12.0,
            (gx.x * gx.y + gy.x * gy.y) / 12.0,
        ];
        for n in 1..=6 {
            let taps: Vec<DVec2> = level0_grid_points(n)
                .map(|p| g * (ddx * p.x + ddy * p.y))
                .collect();
            assert_eq!(taps.len(), (n * n) as usize);
            let mean = taps.iter().sum::<DVec2>() / taps.len() as f64;
            assert!(mean.length() < 1e-12, "the grid is centred");
            let mut got = [0.0; 3];
            for t in &taps {
                got[0] += t.x * t.x / taps.len() as f64;
                got[1] += t.y * t.y / taps.len() as f64;
                got[2] += t.x * t.y / taps.len() as f64;
            }
            let smooth = smooth_variance(gx, gy, BOX_PIXEL_VARIANCE, f64::INFINITY);
            let share = smooth_share(1.0, n);
            for c in 0..3 {
                let total = got[c] + share * smooth[c];
                assert!(
                    (total - want[c]).abs() < 1e-12,
                    "n {n}: {total} vs {}",
                    want[c]
                );
            }
        }
    }

    #[test]
    fn the_grid_takes_taps_half_a_texel_apart_up_to_its_cap() {
        let d = |x: f64| DVec2::new(x, 0.0);
        assert_eq!(
            level0_grid_taps(d(0.3), d(0.1), 16),
            1,
            "magnified: one tap"
        );
        assert_eq!(level0_grid_taps(d(0.6), d(0.1), 16), 2);
        assert_eq!(level0_grid_taps(d(1.0), DVec2::new(0.0, 3.2), 16), 7);
        assert_eq!(level0_grid_taps(d(40.0), d(1.0), 16), 16);
        assert_eq!(level0_grid_taps(d(3.0), d(1.0), LEVEL0_GRID_TAPS), 2);
    }

    #[test]
    fn level0_share_follows_trilinear() {
        assert_eq!(level0_share(-2.0), 1.0);
        assert_eq!(level0_share(0.25), 0.75);
        assert_eq!(level0_share(3.0), 0.0);
    }
}
