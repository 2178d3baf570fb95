//! SPEC section 9 against brute force: the pixel terms of `lean_core::pixel` (the CPU twins of
//! projection.wgsl's) compared with what sampling a pixel's footprint finds.
//!
//! * Curvature: a sphere and a cylinder carrying an analytic normal map, seen through a
//!   pinhole camera; thousands of rays a pixel give the mean and covariance of the view-plane
//!   slope `mu_v` over the pixel's square, which `smooth_variance` of `view_slope_change`
//!   (fed the frame's and the map's change across the pixel) must reproduce.
//! * Footprint: a map whose slope is linear along x, MIP-filtered by the baker's own chain and
//!   bilinearly sampled here at the level `Footprint` picks for a square pixel, must report the box
//!   footprint's variance; at the hardware's own level it reports about three times that.

use glam::{DMat3, DVec2, DVec3, Vec3};
use lean_core::eval::view_slope;
use lean_core::mip::{EdgeMode, LeanChain, Precision};
use lean_core::normal::NormalMap;
use lean_core::pixel::{
    BOX_PIXEL_VARIANCE, FOOTPRINT_SCALE, Footprint, smooth_variance, view_slope_change,
};

/// A surface point seen by a ray: its tangent frame (columns t, b, n, view space) and uv.
struct Hit {
    frame: DMat3,
    uv: DVec2,
}

/// The shapes, in view space (camera at the origin looking down -z).
#[derive(Clone, Copy)]
enum Shape {
    /// Unit sphere at (0, 0, -6); u longitude, v colatitude.
    Sphere,
    /// Unit cylinder along y at (0, 0, -5): curved across, straight along; u around, v = y / 4.
    Cylinder,
}

const FOCAL_PX: f64 = 150.0;

impl Shape {
    fn hit(self, pixel: DVec2) -> Option<Hit> {
        let d = DVec3::new(pixel.x / FOCAL_PX, -pixel.y / FOCAL_PX, -1.0).normalize();
        let (c, radial) = match self {
            Shape::Sphere => (DVec3::new(0.0, 0.0, -6.0), DVec3::ONE),
            Shape::Cylinder => (DVec3::new(0.0, 0.0, -5.0), DVec3::new(1.0, 0.0, 1.0)),
        };
        // |radial * (t d - c)|^2 = 1, nearest root.
        let (dr, cr) = (d * radial, c * radial);
        let (a, b, k) = (dr.dot(dr), -2.0 * dr.dot(cr), cr.dot(cr) - 1.0);
        let disc = b * b - 4.0 * a * k;
        if disc <= 0.0 {
            return None;
        }
        let t = (-b - disc.sqrt()) / (2.0 * a);
        let p = d * t - c;
        let phi = p.x.atan2(p.z);
        let tangent = DVec3::new(phi.cos(), 0.0, -phi.sin());
        let (n, uv) = match self {
            Shape::Sphere => (
                p,
                DVec2::new(
                    phi / std::f64::consts::TAU,
                    p.y.acos() / std::f64::consts::PI,
                ),
            ),
            Shape::Cylinder => (
                DVec3::new(p.x, 0.0, p.z),
                DVec2::new(phi / std::f64::consts::TAU, p.y / 4.0),
            ),
        };
        let b = n.cross(tangent);
        Some(Hit {
            frame: DMat3::from_cols(tangent, b, n),
            uv,
        })
    }
}

/// The map's mean slope at uv: smooth, with different rates along u and v.
fn map_slope(uv: DVec2) -> DVec2 {
    let tau = std::f64::consts::TAU;
    DVec2::new(
        0.3 * (tau * 3.0 * uv.x).sin(),
        0.25 * (tau * 2.0 * uv.y).cos(),
    )
}

fn mu_at(shape: Shape, pixel: DVec2) -> Option<DVec2> {
    shape
        .hit(pixel)
        .map(|h| view_slope(&h.frame, map_slope(h.uv)))
}

/// Mean and covariance `[xx, yy, xy]` of `mu_v` over the pixel's square (n x n midpoints).
fn brute_force(shape: Shape, centre: DVec2, n: usize) -> Option<(DVec2, [f64; 3])> {
    let mut samples = Vec::with_capacity(n * n);
    for j in 0..n {
        for i in 0..n {
            let o = DVec2::new((i as f64 + 0.5) / n as f64, (j as f64 + 0.5) / n as f64) - 0.5;
            samples.push(mu_at(shape, centre + o)?);
        }
    }
    let mean = samples.iter().sum::<DVec2>() / samples.len() as f64;
    let mut c = [0.0; 3];
    for s in &samples {
        let d = *s - mean;
        c[0] += d.x * d.x;
        c[1] += d.y * d.y;
        c[2] += d.x * d.y;
    }
    Some((mean, c.map(|v| v / samples.len() as f64)))
}

/// The formula at the pixel's centre: the frame's and the map's change across one pixel
/// (central differences of the surface, as a quad's derivatives see them to first order).
fn formula(shape: Shape, centre: DVec2) -> Option<(DVec2, DVec2, [f64; 3])> {
    let h = 1e-3;
    let at = shape.hit(centre)?;
    let mean = map_slope(at.uv);
    let mut d = [DVec2::ZERO; 2];
    for (axis, step) in [DVec2::new(h, 0.0), DVec2::new(0.0, h)]
        .into_iter()
        .enumerate()
    {
        let (p, m) = (shape.hit(centre + step)?, shape.hit(centre - step)?);
        let dframe = (p.frame - m.frame) * (1.0 / (2.0 * h));
        let dmean = (map_slope(p.uv) - map_slope(m.uv)) / (2.0 * h);
        d[axis] = view_slope_change(&at.frame, mean, &dframe, dmean);
    }
    let sigma = smooth_variance(d[0], d[1], BOX_PIXEL_VARIANCE, f64::INFINITY);
    Some((d[0], d[1], sigma))
}

#[test]
fn view_slope_change_is_the_derivative_of_the_view_slope() {
    for shape in [Shape::Sphere, Shape::Cylinder] {
        for pixel in [
            DVec2::new(3.0, -4.0),
            DVec2::new(-12.0, 9.0),
            DVec2::new(15.0, 2.0),
        ] {
            let (dx, dy, _) = formula(shape, pixel).unwrap();
            let h = 1e-4;
            let fd = |s: DVec2| {
                (mu_at(shape, pixel + s).unwrap() - mu_at(shape, pixel - s).unwrap()) / (2.0 * h)
            };
            let (ex, ey) = (fd(DVec2::new(h, 0.0)), fd(DVec2::new(0.0, h)));
            assert!(
                (dx - ex).length() < 1e-5 * (1.0 + ex.length()),
                "{dx} vs {ex}"
            );
            assert!(
                (dy - ey).length() < 1e-5 * (1.0 + ey.length()),
                "{dy} vs {ey}"
            );
        }
    }
}

#[test]
fn the_smooth_term_is_the_covariance_over_a_curved_pixel() {
    let mut compared = 0;
    for shape in [Shape::Sphere, Shape::Cylinder] {
        let mut anisotropy: f64 = 1.0;
        for y in (-20..=20).step_by(5) {
            for x in (-20..=20).step_by(5) {
                let centre = DVec2::new(x as f64, y as f64);
                // Pixels whose square lies wholly on the surface, away from grazing angles.
                let Some(at) = shape.hit(centre) else {
                    continue;
                };
                let view = -DVec3::new(x as f64 / FOCAL_PX, -y as f64 / FOCAL_PX, -1.0).normalize();
                if at.frame.z_axis.dot(view) < 0.4 {
                    continue;
                }
                let Some((_, truth)) = brute_force(shape, centre, 48) else {
                    continue;
                };
                let (_, _, sigma) = formula(shape, centre).unwrap();
                let scale = truth[0] + truth[1];
                assert!(
                    scale > 1e-5,
                    "the pixel's slopes must vary to test anything"
                );
                for k in 0..3 {
                    assert!(
                        (sigma[k] - truth[k]).abs() < 0.03 * scale,
                        "pixel {centre}: {sigma:?} against brute force {truth:?}"
                    );
                }
                let (a, b) = (truth[0].max(truth[1]), truth[0].min(truth[1]).max(1e-12));
                anisotropy = anisotropy.max(a / b);
                compared += 1;
            }
        }
        // The cases are anisotropic, so that the full 2x2 shape is what is compared.
        assert!(anisotropy > 3.0, "anisotropy {anisotropy}");
    }
    assert!(compared > 40, "{compared} pixels compared");
}

/// A 256 x 4 map whose slope along x is `g (x - 128)`, constant along y.
fn linear_map(g: f64) -> NormalMap {
    NormalMap::from_fn(256, 4, |x, _| {
        let b = g * (x as f64 - 128.0);
        Vec3::new(-b as f32, 0.0, 1.0).normalize()
    })
}

/// The covariance along x that bilinear filtering of level `k` reports at level-0 texel
/// coordinate `x0` (texel centres at integers), from the chain's stored moments.
fn bilinear_variance(chain: &LeanChain, k: usize, x0: f64) -> f64 {
    let s = (1u64 << k) as f64;
    let xf = (x0 + 0.5) / s - 0.5;
    let i = xf.floor();
    let w = xf - i;
    let texel = |i: f64| chain.texel_f64(k, i as u32, 0);
    let (a, b) = (texel(i), texel(i + 1.0));
    // Layout order: n.xyz, M.xy, B.x, B.y, M.xx, M.yy.
    let mean = (1.0 - w) * a[4] + w * b[4];
    let second = (1.0 - w) * a[6] + w * b[6];
    second - mean * mean
}

#[test]
fn the_footprint_scale_makes_the_filter_report_the_footprint() {
    let g = 0.002;
    let chain = LeanChain::build(&linear_map(g), EdgeMode::Clamp, Precision::F64);
    // The slope of each level-0 texel, as the chain stores it.
    let slope = |x: u32| chain.texel_f64(0, x, 0)[4];
    let gx = (slope(200) - slope(56)) / 144.0;
    for k in 2..=4usize {
        let s = (1u64 << k) as f64;
        // The square pixel whose footprint reads level k.
        let p = s / FOOTPRINT_SCALE;
        let f = Footprint::of(DVec2::new(p, 0.0), DVec2::new(0.0, p));
        assert!((f.level - k as f64).abs() < 1e-9 && f.taps == 1, "{f:?}");
        // Mean over positions away from the edges: the kernel's average, not one phase.
        let (mut sum, mut n) = (0.0, 0);
        let mut x = 64.0;
        while x < 192.0 {
            sum += bilinear_variance(&chain, k, x);
            n += 1;
            x += 1.0 / 64.0;
        }
        let reported = sum / n as f64 / (gx * gx);
        // A box pixel covering p texels of a linear field: p^2 / 12. Texels of level k hold
        // s points one texel apart (variance (s^2 - 1) / 12), the tent adds s^2 / 6.
        let footprint = p * p / 12.0;
        assert!(
            (reported - (footprint - 1.0 / 12.0)).abs() < 1e-3 * footprint,
            "level {k}: reported {reported}, footprint {footprint}"
        );
        // The level the hardware picks for that footprint (texel size p) reports ~3x.
        let hardware = p * p / 4.0 - 1.0 / 12.0;
        assert!(hardware / footprint > 2.9);
    }
}

/// Slopes on the texel centres of a 32 x 32 map (wrapping), features of 2 to 11 texels: a
/// field no grid lines up with.
fn texel_slope(x: i64, y: i64) -> DVec2 {
    let (x, y) = (x.rem_euclid(32) as f64, y.rem_euclid(32) as f64);
    let t = std::f64::consts::TAU / 32.0;
    DVec2::new(
        0.4 * (3.0 * t * x + 1.0).sin() + 0.2 * (11.0 * t * (x + y)).cos(),
        0.3 * (5.0 * t * y - 0.5).sin() + 0.25 * (14.0 * t * x).sin(),
    )
}

/// The level-0 surface at texel coordinates `p` (texel centres at half-integers): the slopes
/// bilinearly interpolated, as the reference's samples see them.
fn interpolated(p: DVec2) -> DVec2 {
    let q = p - 0.5;
    let (x0, y0) = (q.x.floor(), q.y.floor());
    let (fx, fy) = (q.x - x0, q.y - y0);
    let (x0, y0) = (x0 as i64, y0 as i64);
    texel_slope(x0, y0) * (1.0 - fx) * (1.0 - fy)
        + texel_slope(x0 + 1, y0) * fx * (1.0 - fy)
        + texel_slope(x0, y0 + 1) * (1.0 - fx) * fy
        + texel_slope(x0 + 1, y0 + 1) * fx * fy
}

/// Mean and covariance `[xx, yy, xy]` of `slope` over `points`.
fn moments(points: impl Iterator<Item = DVec2>) -> (DVec2, [f64; 3]) {
    let v: Vec<DVec2> = points.collect();
    let mean = v.iter().sum::<DVec2>() / v.len() as f64;
    let mut c = [0.0; 3];
    for d in v.iter().map(|s| *s - mean) {
        c[0] += d.x * d.x / v.len() as f64;
        c[1] += d.y * d.y / v.len() as f64;
        c[2] += d.x * d.y / v.len() as f64;
    }
    (mean, c)
}

/// The exact bound's grid (`level0_grid_points` with `level0_grid_taps` at 16 an axis, taps
/// at most half a texel apart) with the smooth term's share of the map's variation against
/// the interpolated surface's moments over the pixel's box by 200 x 200 samples, for pixels
/// of 1 to 7 texels, turned and sheared.
#[test]
fn the_exact_grid_finds_the_interpolated_surfaces_moments_over_the_box() {
    use lean_core::pixel::{level0_grid_points, level0_grid_taps, smooth_share};
    let mut worst: f64 = 0.0;
    for k in 0..40 {
        let f = k as f64;
        let size = 1.0 + 6.0 * ((f * 0.618_034) % 1.0);
        let angle = f * 0.7;
        let ddx = DVec2::new(angle.cos(), angle.sin()) * size;
        let ddy = DVec2::new(-angle.sin(), angle.cos()) * size * (0.6 + 0.8 * ((f * 0.414) % 1.0));
        let centre = DVec2::new(3.0 + 2.9 * f, 7.0 + 1.3 * f);
        let m = 200;
        let dense = moments((0..m * m).map(|i| {
            let (a, b) = (
                ((i % m) as f64 + 0.5) / m as f64 - 0.5,
                ((i / m) as f64 + 0.5) / m as f64 - 0.5,
            );
            interpolated(centre + ddx * a + ddy * b)
        }));
        let n = level0_grid_taps(ddx, ddy, 16);
        let mut grid =
            moments(level0_grid_points(n).map(|p| interpolated(centre + ddx * p.x + ddy * p.y)));
        // The smooth term: the mean's change across a pixel, as the shader's derivatives.
        let change = |d: DVec2| interpolated(centre + d * 0.5) - interpolated(centre - d * 0.5);
        let smooth = smooth_variance(change(ddx), change(ddy), BOX_PIXEL_VARIANCE, f64::INFINITY);
        for (g, s) in grid.1.iter_mut().zip(smooth) {
            *g += smooth_share(1.0, n) * s;
        }
        let scale = dense.1[0] + dense.1[1];
        let err = (grid.0 - dense.0).length().max(
            (0..3)
                .map(|c| (grid.1[c] - dense.1[c]).abs())
                .fold(0.0, f64::max)
                / scale,
        );
        worst = worst.max(err);
        assert!(
            (grid.0 - dense.0).length() < 0.02
                && (0..3).all(|c| (grid.1[c] - dense.1[c]).abs() < 0.1 * scale),
            "pixel {k} ({size:.1} texels, {n} taps): grid {grid:?} vs dense {dense:?}"
        );
    }
    eprintln!("worst: {worst:.4}");
}
