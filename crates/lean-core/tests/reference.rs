//! The LEAN chain and every storage format against an independent float64 reference.
//!
//! The reference below is written from the definitions (SPEC sections 2-3), not from the
//! library: level-0 moments from the normals, then each level as the area average of the
//! level above over the coarse texel's footprint `[i*w/d, (i+1)*w/d)`, computed with f64
//! interval intersection.

use glam::Vec3;
use lean_core::mip::{EdgeMode, LeanChain, Precision, level_count, level_size};
use lean_core::normal::NormalMap;
use lean_core::storage::{PackOptions, StorageFormat};

/// 8 values per texel: n.x n.y n.z m_xy b.x b.y m_xx m_yy.
type RefLevel = (usize, usize, Vec<[f64; 8]>);

fn reference_chain(map: &NormalMap) -> Vec<RefLevel> {
    let (w, h) = (map.width() as usize, map.height() as usize);
    let l0: Vec<[f64; 8]> = map
        .data()
        .iter()
        .map(|n| {
            let (x, y, z) = (n.x as f64, n.y as f64, n.z as f64);
            let (bx, by) = (x / z, y / z);
            [x, y, z, bx * by, bx, by, bx * bx, by * by]
        })
        .collect();
    let mut levels = vec![(w, h, l0)];
    while levels.last().map(|l| l.0 > 1 || l.1 > 1).unwrap() {
        let (sw, sh, src) = levels.last().unwrap();
        let (dw, dh) = ((sw / 2).max(1), (sh / 2).max(1));
        let cover = |s: usize, d: usize, i: usize, j: usize| {
            let (lo, hi) = (
                i as f64 * s as f64 / d as f64,
                (i + 1) as f64 * s as f64 / d as f64,
            );
            ((hi.min(j as f64 + 1.0) - lo.max(j as f64)).max(0.0)) / (s as f64 / d as f64)
        };
        let mut dst = vec![[0.0; 8]; dw * dh];
        for oy in 0..dh {
            for ox in 0..dw {
                let mut acc = [0.0; 8];
                for y in 0..*sh {
                    let wy = cover(*sh, dh, oy, y);
                    if wy == 0.0 {
                        continue;
                    }
                    for x in 0..*sw {
                        let wx = cover(*sw, dw, ox, x);
                        for c in 0..8 {
                            acc[c] += wx * wy * src[y * sw + x][c];
                        }
                    }
                }
                dst[oy * dw + ox] = acc;
            }
        }
        levels.push((dw, dh, dst));
    }
    levels
}

/// Deterministic pseudo-random numbers (no dependency, reproducible).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f32 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 40) as f32) / (1u64 << 24) as f32
    }
}

fn random_map(w: u32, h: u32, seed: u64, tilt: f32) -> NormalMap {
    let mut r = Lcg(seed);
    let data: Vec<Vec3> = (0..w * h)
        .map(|_| {
            Vec3::new(
                (r.next() - 0.5) * 2.0 * tilt,
                (r.next() - 0.5) * 2.0 * tilt,
                1.0,
            )
            .normalize()
        })
        .collect();
    NormalMap::new(w, h, data).unwrap()
}

fn checkerboard(w: u32, h: u32, t: f32) -> NormalMap {
    NormalMap::from_fn(w, h, |x, y| {
        if (x + y) % 2 == 0 {
            Vec3::new(t, 0.0, 1.0)
        } else {
            Vec3::new(-t, 0.0, 1.0)
        }
    })
}

fn maps() -> Vec<(&'static str, NormalMap)> {
    vec![
        ("random 64x64", random_map(64, 64, 1, 1.0)),
        ("random 37x5", random_map(37, 5, 2, 2.0)),
        ("random 3x200", random_map(3, 200, 3, 0.5)),
        (
            "1x1",
            NormalMap::from_fn(1, 1, |_, _| Vec3::new(0.2, -0.4, 1.0)),
        ),
        ("checker 16x16", checkerboard(16, 16, 0.7)),
        (
            "constant 10x6",
            NormalMap::from_fn(10, 6, |_, _| Vec3::new(-0.3, 0.25, 1.0)),
        ),
        // Grazing up to the default clamp: slopes near tan(85 deg).
        (
            "grazing 9x9",
            NormalMap::from_fn(9, 9, |x, y| {
                let a = (x as f32 / 8.0 - 0.5) * 2.0 * 11.4;
                let b = (y as f32 / 8.0 - 0.5) * 2.0 * 11.4;
                Vec3::new(a, b, 1.0)
            }),
        ),
    ]
}

fn assert_close(what: &str, got: f64, want: f64, abs: f64, rel: f64) {
    let tol = abs + rel * want.abs();
    assert!(
        (got - want).abs() <= tol,
        "{what}: got {got}, want {want} (tol {tol})"
    );
}

#[test]
fn chain_matches_f64_reference_at_every_level() {
    for (name, map) in maps() {
        let reference = reference_chain(&map);
        for precision in [Precision::F32, Precision::F64] {
            let chain = LeanChain::build(&map, EdgeMode::Wrap, precision);
            assert_eq!(chain.level_count(), reference.len(), "{name}: level count");
            assert_eq!(
                chain.level_count() as u32,
                level_count(map.width(), map.height())
            );
            for (k, (w, h, texels)) in reference.iter().enumerate() {
                assert_eq!(
                    chain.level_dims(k),
                    (*w as u32, *h as u32),
                    "{name} level {k} size"
                );
                assert_eq!(*w as u32, level_size(map.width(), k as u32));
                let rel = if precision == Precision::F32 {
                    2e-6
                } else {
                    1e-12
                };
                for y in 0..*h {
                    for x in 0..*w {
                        let got = chain.texel_f64(k, x as u32, y as u32);
                        let want = texels[y * w + x];
                        for c in 0..8 {
                            assert_close(
                                &format!("{name} {precision:?} L{k} ({x},{y}) c{c}"),
                                got[c],
                                want[c],
                                rel,
                                rel,
                            );
                        }
                    }
                }
            }
        }
    }
}

/// Per-channel tolerance of a format on values of magnitude `sc` (linear units).
fn tolerance(format: StorageFormat, sc: f64) -> (f64, f64) {
    match format {
        StorageFormat::Rgba32F => (1e-6, 1e-6),
        // Rounding of M plus a PSD nudge that covers the rounding of B^2: ~3 half ulps.
        StorageFormat::Rgba16F => (1e-4, 3.0 / 1024.0),
        _ => (unorm_bound(format, sc, 0), 0.0),
    }
}

/// The spacing of half floats at `v` (subnormal spacing below the normal range).
fn half_step(v: f64) -> f64 {
    let e = v.abs().max(2f64.powi(-14)).log2().floor() as i32;
    2f64.powi(e - 10)
}

/// A unorm channel's bound, in linear units: half of its own code step (rounding), and for
/// the second moments what the PSD repair may add: the stored B's rounding moves B^2 (and
/// B.x B.y) by up to `2 |B| dB <= sc * Bstep`, two codes of M.xx (one of M.xy), and the
/// repair steps one code past that. Steps: N.x, N.y `2q`, N.z `q`, B `2q sc`, M.xx, M.yy
/// `q sc^2`, M.xy `2q sc^2`, with `q = 1 / (2^bits - 1)`.
fn unorm_bound(format: StorageFormat, sc: f64, c: usize) -> f64 {
    let q = match format {
        StorageFormat::Rgba16Unorm => 1.0 / 65535.0,
        StorageFormat::Rgba8Unorm => 1.0 / 255.0,
        _ => unreachable!("float formats have their own tolerance"),
    };
    let sc2 = sc * sc;
    let (step, repair_steps) = match c {
        0 | 1 => (2.0 * q, 0.0),
        2 => (q, 0.0),
        4 | 5 => (2.0 * q * sc, 0.0),
        3 => (2.0 * q * sc2, 2.0),
        _ => (q * sc2, 3.0),
    };
    // f32 decoding of the stored codes adds a few ulps.
    step * (0.5 + repair_steps) + 1e-6 * sc2.max(1.0)
}

#[test]
fn every_format_stores_the_reference_within_its_precision_and_psd() {
    for (name, map) in maps() {
        let reference = reference_chain(&map);
        let chain = LeanChain::build(&map, EdgeMode::Wrap, Precision::F32);
        for format in StorageFormat::ALL {
            let packed = format.pack_chain(&chain, &PackOptions::default()).unwrap();
            let sc = packed.scale as f64;
            // The scale bounds every slope: |B| <= sc (unorm) or sc == 1 (float).
            let max_b = reference[0]
                .2
                .iter()
                .map(|t| t[4].abs().max(t[5].abs()))
                .fold(0.0, f64::max);
            if format.is_float() {
                assert_eq!(packed.scale, 1.0);
            } else {
                assert!(
                    sc >= max_b && sc <= max_b * 1.0001 + 1.0 / 64.0,
                    "{name} {format:?}: sc {sc} vs max|B| {max_b}"
                );
            }
            let (abs, rel) = tolerance(format, sc);
            for (k, (_, _, texels)) in reference.iter().enumerate() {
                let lvl = &packed.levels[k];
                let decoded = format.decode_level(packed.scale, &lvl.lean1, &lvl.lean2);
                for (i, (d, want)) in decoded.iter().zip(texels).enumerate() {
                    let got = d.to_array();
                    for c in 0..8 {
                        let abs = if format.is_float() {
                            // Second moments carry the magnitude of slopes squared.
                            let mag = if matches!(c, 3 | 6 | 7) {
                                1.0f64.max(max_b * max_b)
                            } else {
                                1.0f64.max(max_b)
                            };
                            abs * mag
                        } else {
                            // Each channel by its own code step: the scale is already in it.
                            unorm_bound(format, sc, c)
                        };
                        // Half codes are not evenly spaced: where the determinant needs a
                        // raise, the nearest PSD texel may move one diagonal by up to the
                        // other's code step (whichever costs less covariance error).
                        let trade = if format == StorageFormat::Rgba16F && matches!(c, 6 | 7) {
                            half_step(want[6]).max(half_step(want[7]))
                        } else {
                            0.0
                        };
                        assert_close(
                            &format!("{name} {format:?} L{k} #{i} c{c}"),
                            got[c] as f64,
                            want[c],
                            abs + trade,
                            rel,
                        );
                    }
                    // PSD after storage, computed the way the shader does (f32 in, f64 here).
                    let [sxx, syy, sxy] = d.covariance();
                    assert!(
                        sxx >= -1e-6 * mag2(max_b) && syy >= -1e-6 * mag2(max_b),
                        "{name} {format:?} L{k} #{i}: negative variance {sxx} {syy}"
                    );
                    assert!(
                        sxx * syy - sxy * sxy >= -1e-6 * mag2(max_b).powi(2),
                        "{name} {format:?} L{k} #{i}: indefinite ({sxx}, {syy}, {sxy})"
                    );
                }
            }
        }
    }
}

fn mag2(b: f64) -> f64 {
    1.0f64.max(b * b)
}

#[test]
fn checkerboard_has_the_analytic_variance_at_level_1() {
    // Opposite tilts +-t: B averages to 0 and the x variance is exactly t^2 (the maximum a
    // 2x2 footprint of these two normals can have).
    let t = 0.7f64;
    let map = checkerboard(16, 16, t as f32);
    let chain = LeanChain::build(&map, EdgeMode::Wrap, Precision::F64);
    let slope = (t as f32 / Vec3::new(t as f32, 0.0, 1.0).length()) as f64
        / (1.0 / Vec3::new(t as f32, 0.0, 1.0).length()) as f64;
    for y in 0..8 {
        for x in 0..8 {
            let tex = chain.texel(1, x, y);
            let [sxx, syy, sxy] = tex.covariance();
            assert!(tex.b[0].abs() < 1e-6 && tex.b[1].abs() < 1e-6);
            assert_close("xx", sxx, slope * slope, 1e-5, 1e-5);
            assert_close("yy", syy, 0.0, 1e-9, 0.0);
            assert_close("xy", sxy, 0.0, 1e-9, 0.0);
        }
    }
}

#[test]
fn constant_map_has_zero_covariance_at_every_level() {
    let map = NormalMap::from_fn(13, 7, |_, _| Vec3::new(0.4, -0.1, 1.0));
    let chain = LeanChain::build(&map, EdgeMode::Clamp, Precision::F32);
    for k in 0..chain.level_count() {
        let (w, h) = chain.level_dims(k);
        for y in 0..h {
            for x in 0..w {
                let c = chain.texel(k, x, y).covariance();
                assert!(c.iter().all(|v| v.abs() < 1e-6), "level {k}: {c:?}");
            }
        }
    }
}

#[test]
fn float16_refuses_moments_beyond_its_range() {
    // z_min far below the default lets slopes reach ~1e3: M ~ 1e6 overflows half.
    let map = NormalMap::from_fn(2, 2, |x, _| {
        if x == 0 {
            Vec3::new(1.0, 0.0, 0.0009)
        } else {
            Vec3::Z
        }
    });
    let chain = LeanChain::build(&map, EdgeMode::Wrap, Precision::F32);
    let err = StorageFormat::Rgba16F
        .pack_chain(&chain, &PackOptions::default())
        .unwrap_err();
    assert!(err.to_string().contains("rgba32f"), "{err}");
    assert!(
        StorageFormat::Rgba32F
            .pack_chain(&chain, &PackOptions::default())
            .is_ok()
    );
}

#[test]
fn supported_power_follows_format_precision() {
    // Slopes in [-1, 1]: SPEC says unorm8 caps s near 128, float16 supports thousands.
    let map = random_map(64, 64, 7, 1.0);
    let chain = LeanChain::build(&map, EdgeMode::Wrap, Precision::F32);
    let power = |f: StorageFormat| {
        f.pack_chain(&chain, &PackOptions::default())
            .unwrap()
            .max_power
    };
    let (p8, p16, ph, pf) = (
        power(StorageFormat::Rgba8Unorm),
        power(StorageFormat::Rgba16Unorm),
        power(StorageFormat::Rgba16F),
        power(StorageFormat::Rgba32F),
    );
    // Each format's power is 1 / its largest covariance error: recomputed here from the
    // decoded levels against the float64 reference chain (the packer measures against the
    // f32 chain, which differs by far less than these formats' errors).
    let reference = reference_chain(&map);
    for (format, power) in [
        (StorageFormat::Rgba8Unorm, p8),
        (StorageFormat::Rgba16Unorm, p16),
        (StorageFormat::Rgba16F, ph),
    ] {
        let packed = format.pack_chain(&chain, &PackOptions::default()).unwrap();
        let mut worst = 0.0f64;
        for (k, (_, _, texels)) in reference.iter().enumerate() {
            let l = &packed.levels[k];
            let decoded = format.decode_level(packed.scale, &l.lean1, &l.lean2);
            for (d, t) in decoded.iter().zip(texels) {
                let got = d.covariance();
                let want = [t[6] - t[4] * t[4], t[7] - t[5] * t[5], t[3] - t[4] * t[5]];
                for c in 0..3 {
                    worst = worst.max((got[c] - want[c]).abs());
                }
            }
        }
        assert!(
            (power * worst - 1.0).abs() < 0.02,
            "{format:?}: s_max {power}, but the largest covariance error is {worst} (1/{})",
            1.0 / worst
        );
    }
    // SPEC: unorm8 caps s near 128 on slopes in [-1, 1]; float16 supports thousands.
    assert!(p8 < 1000.0 && ph > 300.0, "unorm8 {p8}, f16 {ph}");
    assert!(p16 > 30.0 * p8, "unorm16 {p16} vs unorm8 {p8}");
    assert!(pf > 100.0 * ph, "f32 {pf} vs f16 {ph}");
}

#[test]
fn baked_base_variance_adds_to_the_diagonal_only() {
    let map = random_map(8, 8, 9, 0.5);
    let chain = LeanChain::build(&map, EdgeMode::Wrap, Precision::F32);
    let v = 1.0 / 64.0;
    for format in StorageFormat::ALL {
        let pure = format.pack_chain(&chain, &PackOptions::default()).unwrap();
        let baked = format
            .pack_chain(
                &chain,
                &PackOptions {
                    scale: None,
                    base_variance: v,
                },
            )
            .unwrap();
        let (a, b) = (&pure.levels[0], &baked.levels[0]);
        let da = format.decode_level(pure.scale, &a.lean1, &a.lean2);
        let db = format.decode_level(baked.scale, &b.lean1, &b.lean2);
        let sc = baked.scale as f64;
        for (p, q) in da.iter().zip(&db) {
            // Level 0 holds one normal a texel: its stored covariance is the baked variance
            // alone, within what the format stores of M (and its repair).
            let cq = q.covariance();
            let m = q.to_array();
            let (diagonal, off) = match format {
                StorageFormat::Rgba32F => (1e-6, 1e-6),
                StorageFormat::Rgba16F => {
                    // A few half ulps of the moments, which carry B^2 beside v.
                    let ulp = 2f64.powi(-10) * (m[6].max(m[7]) as f64).max(v);
                    (3.0 * ulp, 3.0 * ulp)
                }
                _ => (unorm_bound(format, sc, 6), unorm_bound(format, sc, 3)),
            };
            assert!(
                diagonal < v / 2.0,
                "{format:?}: a bound {diagonal} that cannot see v"
            );
            assert_close(&format!("{format:?} xx"), cq[0], v, diagonal, 0.0);
            assert_close(&format!("{format:?} yy"), cq[1], v, diagonal, 0.0);
            assert_close(&format!("{format:?} xy"), cq[2], 0.0, off, 0.0);
            // And the unbaked texel's is zero: the difference is the baked variance alone.
            let cp = p.covariance();
            assert_close(&format!("{format:?} pure xx"), cp[0], 0.0, diagonal, 0.0);
        }
    }
}
