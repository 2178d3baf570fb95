//! The layouts other than the thesis pair against a float64 reference written here: the
//! moments of every level box-filtered from the level-0 normals with this file's own area
//! weights (and the roughness map's fourth power alike), the formulas applied.
//!
//! The roughness export (SPEC section 8): random maps of every small size, analytic cases (a
//! checkerboard of two slopes, a constant map), grazing slopes that clamp, 1x1 and odd sizes,
//! the refusals. CLEAN: its channels, its lobe against LEAN's where the footprint is isotropic
//! and against the analytic mean variance where it is not, and the accuracy analysis seeing
//! the anisotropy CLEAN gives up.

use glam::DVec2;
use glam::Vec3;
use lean_core::accuracy;
use lean_core::clean::{self, CleanTexel};
use lean_core::eval::Lobe;
use lean_core::mip::{EdgeMode, LeanChain, Precision};
use lean_core::normal::NormalMap;
use lean_core::roughness::{BaseRoughness, RoughnessMap, export};
use lean_core::storage::StorageFormat;
use lean_core::{Error, Param};
use proptest::prelude::*;

#[path = "support/roughness_reference.rs"]
mod roughness_reference;
use roughness_reference::{reference, reference_levels, rounding_bound};

fn normal(bx: f32, by: f32) -> Vec3 {
    Vec3::new(bx, by, 1.0).normalize()
}

fn arb_case() -> impl Strategy<Value = (u32, u32, Vec<Vec3>, Vec<f32>)> {
    (1u32..24, 1u32..24).prop_flat_map(|(w, h)| {
        let n = (w * h) as usize;
        (
            Just(w),
            Just(h),
            prop::collection::vec((-3.0f32..3.0, -3.0f32..3.0), n)
                .prop_map(|v| v.into_iter().map(|(x, y)| normal(x, y)).collect()),
            prop::collection::vec(0.0f32..=1.0, n),
        )
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, failure_persistence: None, ..ProptestConfig::default() })]

    /// Every level of a random map of any size (odd ones leave partial footprints), with a
    /// random roughness map, matches the float64 reference: in an f64 chain to f32 rounding,
    /// in an f32 chain to the cancellation `M - B^2` allows.
    #[test]
    fn every_level_matches_the_float64_reference((w, h, normals, rough) in arb_case(), f64_chain in any::<bool>()) {
        let map = NormalMap::new(w, h, normals.clone()).unwrap();
        let precision = if f64_chain { Precision::F64 } else { Precision::F32 };
        let chain = LeanChain::from_normals(map.clone(), EdgeMode::Wrap, precision);
        let base = BaseRoughness::Map(RoughnessMap::new(w, h, rough.clone()).unwrap());
        let got = export(&chain, &base).unwrap();
        let stored = map.data();
        let want = reference(&stored, &rough.iter().map(|&r| r as f64).collect::<Vec<_>>(), w as usize, h as usize);
        prop_assert_eq!(got.len(), want.len());
        let eps = if f64_chain { f64::EPSILON } else { f32::EPSILON as f64 };
        for (k, (g, r)) in got.iter().zip(&want).enumerate() {
            prop_assert_eq!(g.roughness.len(), r.len());
            for (i, (gn, gr)) in g.normals.iter().zip(&g.roughness).enumerate() {
                let (rn, rr, m) = r[i];
                let tol = 2e-6 + if k == 0 { 0.0 } else { rounding_bound(eps, m) };
                prop_assert!((*gr as f64 - rr).abs() <= tol, "level {} texel {}: roughness {} vs {}", k, i, gr, rr);
                for c in 0..3 {
                    prop_assert!((gn[c] as f64 - rn[c]).abs() <= 2e-6, "level {} texel {}: normal {:?} vs {:?}", k, i, gn, rn);
                }
            }
        }
        // Level 0 is the base roughness and the map's own normals.
        prop_assert_eq!(&got[0].roughness, &rough);
    }
}

#[test]
fn a_checkerboard_of_two_slopes_gets_its_variance_analytically() {
    // Slopes +s and -s in x alternate: every 2x2 footprint has B = 0 and M.xx = s^2, so
    // var = s^2 / 2 and alpha^2 = r^4 + s^2 at every level above 0.
    for (s, r) in [(0.25f32, 0.3f32), (1.0, 0.0), (0.05, 0.8)] {
        let map = NormalMap::from_fn(16, 16, |x, y| {
            normal(if (x + y) % 2 == 0 { s } else { -s }, 0.0)
        });
        for precision in [Precision::F32, Precision::F64] {
            let chain = LeanChain::from_normals(map.clone(), EdgeMode::Wrap, precision);
            let levels = export(&chain, &BaseRoughness::Constant(r)).unwrap();
            assert_eq!(levels.len(), 5);
            let n0 = normal(s, 0.0);
            assert!((levels[0].normals[0][0] - n0.x).abs() < 1e-6);
            assert!(
                levels[0].roughness.iter().all(|&v| v == r),
                "level 0 is the base"
            );
            let want = ((r as f64).powi(4) + (s as f64).powi(2))
                .powf(0.25)
                .min(1.0);
            for l in &levels[1..] {
                for (n, &got) in l.normals.iter().zip(&l.roughness) {
                    assert!(
                        (got as f64 - want).abs() < 1e-5,
                        "s {s} r {r}: {got} vs {want}"
                    );
                    assert!(n[0].abs() < 1e-6 && n[1].abs() < 1e-6 && (n[2] - 1.0).abs() < 1e-6);
                }
            }
        }
    }
}

#[test]
fn a_constant_map_keeps_its_normal_and_base_roughness_at_every_level() {
    // No variance at any level: what the export adds is the chain's rounding alone, within
    // `rounding_bound` (a zero base roughness is the steepest case).
    let n = normal(0.4, -0.7);
    let m = (0.4f64 * 0.4) + (0.7 * 0.7);
    for (w, h) in [(1, 1), (7, 3), (32, 32), (1, 9)] {
        let map = NormalMap::from_fn(w, h, |_, _| n);
        for (precision, eps) in [
            (Precision::F32, f32::EPSILON as f64),
            (Precision::F64, f64::EPSILON),
        ] {
            let chain = LeanChain::from_normals(map.clone(), EdgeMode::Wrap, precision);
            for r in [0.0f32, 0.5, 1.0] {
                let levels = export(&chain, &BaseRoughness::Constant(r)).unwrap();
                assert_eq!(levels.len(), chain.level_count());
                assert!(
                    levels[0].roughness.iter().all(|&v| v == r),
                    "level 0 is the base"
                );
                let exact = (r as f64).powi(4);
                for l in &levels {
                    assert_eq!(l.roughness.len(), (l.width * l.height) as usize);
                    for (nm, &got) in l.normals.iter().zip(&l.roughness) {
                        // The bound on alpha^2's error, through the fourth root at this base.
                        let worst = (exact + rounding_bound(eps, m).powi(4)).powf(0.25) - r as f64;
                        assert!(
                            (got as f64 - r as f64).abs() <= worst + 1e-6,
                            "{w}x{h} {precision:?}: {got} vs {r}"
                        );
                        assert!((Vec3::from(*nm) - n).length() < 1e-6);
                    }
                }
            }
        }
    }
}

#[test]
fn grazing_slopes_clamp_the_roughness_at_one() {
    // z_min-like slopes (about 11.4): a variance far beyond alpha = 1.
    let map = NormalMap::from_fn(8, 8, |x, _| {
        normal(if x % 2 == 0 { 11.4 } else { -11.4 }, 0.0)
    });
    let chain = LeanChain::from_normals(map, EdgeMode::Wrap, Precision::F32);
    let levels = export(&chain, &BaseRoughness::Constant(0.2)).unwrap();
    assert!(levels[0].roughness.iter().all(|&r| r == 0.2));
    for l in &levels[1..] {
        assert!(l.roughness.iter().all(|&r| r == 1.0), "{:?}", l.roughness);
        assert!(l.normals.iter().flatten().all(|c| c.is_finite()));
    }
}

#[test]
fn bad_base_roughness_is_refused_naming_the_parameter() {
    let map = NormalMap::from_fn(4, 4, |_, _| Vec3::Z);
    let chain = LeanChain::from_normals(map, EdgeMode::Wrap, Precision::F32);
    for r in [-0.1f32, 1.5, f32::NAN, f32::INFINITY] {
        match export(&chain, &BaseRoughness::Constant(r)) {
            Err(Error::Invalid {
                param: Param::BaseRoughness,
                ..
            }) => {}
            other => panic!("{r}: {other:?}"),
        }
    }
    let e = RoughnessMap::new(2, 2, vec![0.1, 0.2, 1.2, 0.0]).unwrap_err();
    assert!(e.to_string().contains("texel (0, 1)"), "{e}");
    assert!(RoughnessMap::new(2, 2, vec![0.1; 3]).is_err());
    let wrong_size = BaseRoughness::Map(RoughnessMap::new(2, 2, vec![0.5; 4]).unwrap());
    let e = export(&chain, &wrong_size).unwrap_err();
    assert!(e.to_string().contains("same size"), "{e}");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, failure_persistence: None, ..ProptestConfig::default() })]

    /// CLEAN's channels `(B.x, B.y, (M.xx + M.yy) / 2, 1)` at every level of a random map of
    /// any size match the float64 reference, and its variance is the reference's mean of
    /// `Sigma.xx` and `Sigma.yy`; the float texture the bake writes holds them, its stored
    /// variance `m - |B|^2 / 2` never negative (the repair raises `m` by at most an f32 step).
    #[test]
    fn clean_channels_match_the_float64_reference((w, h, normals, _r) in arb_case(), f64_chain in any::<bool>()) {
        let map = NormalMap::new(w, h, normals).unwrap();
        let precision = if f64_chain { Precision::F64 } else { Precision::F32 };
        let chain = LeanChain::from_normals(map.clone(), EdgeMode::Wrap, precision);
        let want = reference_levels(&map.data(), &vec![0.0; (w * h) as usize], w as usize, h as usize);
        let tol = if f64_chain { 1e-12 } else { 1e-5 };
        let texture = clean::texture(&chain, StorageFormat::Rgba32F.into(), 0.0).unwrap().texture;
        for (k, level) in want.iter().enumerate() {
            for (i, t) in level.iter().enumerate() {
                let (lw, _) = chain.level_dims(k);
                let (x, y) = ((i % lw as usize) as u32, (i / lw as usize) as u32);
                let got = CleanTexel::of_chain(&chain, k, x, y);
                let m = (t[2] + t[3]) / 2.0;
                let scale = 1.0 + t[2] + t[3];
                prop_assert!((got.b[0] - t[0]).abs() <= tol * scale && (got.b[1] - t[1]).abs() <= tol * scale, "level {} texel {}", k, i);
                prop_assert!((got.m - m).abs() <= tol * scale, "level {} texel {}: m {} vs {}", k, i, got.m, m);
                let var = (((t[2] - t[0] * t[0]) + (t[3] - t[1] * t[1])) / 2.0).max(0.0);
                prop_assert!((got.variance() - var).abs() <= 4.0 * tol * scale, "level {} texel {}: variance", k, i);
                let stored = texture.texel(k, x, y).map(f64::from);
                // f32 storage: B rounds to its nearest float, m up to one step more.
                let f32_step = 2.0 * f32::EPSILON as f64 * scale;
                prop_assert!((stored[0] - t[0]).abs() <= tol * scale + f32_step && (stored[1] - t[1]).abs() <= tol * scale + f32_step, "level {} texel {}: stored B", k, i);
                prop_assert!((stored[2] - m).abs() <= tol * scale + 2.0 * f32_step, "level {} texel {}: stored m {} vs {}", k, i, stored[2], m);
                let stored_var = stored[2] - (stored[0] * stored[0] + stored[1] * stored[1]) / 2.0;
                prop_assert!(stored_var >= 0.0, "level {} texel {}: stored variance {}", k, i, stored_var);
                prop_assert_eq!(stored[3], 1.0);
            }
        }
    }
}

#[test]
fn clean_is_lean_where_the_footprint_is_isotropic_and_the_mean_variance_where_not() {
    let s = 0.3f32;
    // A 2x2 footprint of slopes (+-s, 0) and (0, +-s): Sigma = diag(s^2/2, s^2/2), B = 0.
    let iso = NormalMap::from_fn(2, 2, |x, y| match (x, y) {
        (0, 0) => normal(s, 0.0),
        (1, 0) => normal(0.0, s),
        (0, 1) => normal(0.0, -s),
        _ => normal(-s, 0.0),
    });
    // Ridges along y: slopes +-s in x only, Sigma = diag(s^2, 0).
    let ridge = NormalMap::from_fn(2, 2, |x, _| normal(if x == 0 { s } else { -s }, 0.0));
    let base = 1.0 / 256.0;
    for precision in [Precision::F32, Precision::F64] {
        let chain = LeanChain::from_normals(iso.clone(), EdgeMode::Wrap, precision);
        let t = chain.texel_f64(1, 0, 0);
        let lean = Lobe::from_moments(DVec2::new(t[4], t[5]), [t[6], t[7], t[3]], base);
        let clean = CleanTexel::of_chain(&chain, 1, 0, 0).lobe(base);
        for c in 0..3 {
            assert!(
                (lean.cov[c] - clean.cov[c]).abs() < 1e-7,
                "{precision:?} {:?} vs {:?}",
                lean.cov,
                clean.cov
            );
        }
        let want = (s as f64).powi(2) / 2.0 + base;
        assert!((clean.cov[0] - want).abs() < 1e-7 && clean.cov[2] == 0.0);

        let chain = LeanChain::from_normals(ridge.clone(), EdgeMode::Wrap, precision);
        let clean = CleanTexel::of_chain(&chain, 1, 0, 0).lobe(base);
        let want = (s as f64).powi(2) / 2.0 + base;
        assert!((clean.cov[0] - want).abs() < 1e-7 && (clean.cov[1] - want).abs() < 1e-7);
    }
    // A flat map: no variance, the base lobe (with the lobe's own floor when the base is 0).
    let flat = LeanChain::from_normals(
        NormalMap::from_fn(4, 4, |_, _| normal(0.2, 0.1)),
        EdgeMode::Wrap,
        Precision::F32,
    );
    let t = CleanTexel::of_chain(&flat, 2, 0, 0);
    assert!(t.variance() < 1e-7);
    assert!((t.lobe(base).cov[0] - base).abs() < 1e-7);
    assert_eq!(t.lobe(0.0).cov[0], lean_core::eval::MIN_VARIANCE);
}

#[test]
fn the_accuracy_analysis_sees_the_anisotropy_clean_gives_up() {
    // Ridges (slopes varying in x only) at every scale: LEAN's anisotropic lobe fits, CLEAN's
    // isotropic one spreads half the variance into y. On a map of bumps in both directions
    // with equal spread the two agree. (Measured here, levels 1-3: ridges 0.72 against 0.49,
    // bumps 0.69 against 0.67.)
    let ridges = NormalMap::from_fn(32, 32, |x, _| normal(0.4 * ((x as f32) * 0.9).sin(), 0.0));
    let bumps = NormalMap::from_fn(32, 32, |x, y| {
        normal(
            0.4 * ((x as f32) * 0.9).sin(),
            0.4 * ((y as f32) * 0.9).sin(),
        )
    });
    let mean = |map: NormalMap, method: &str| {
        let chain = LeanChain::from_normals(map, EdgeMode::Wrap, Precision::F32);
        let stored = accuracy::StoredFormats::pack(&chain).unwrap();
        let levels = accuracy::analyze(&chain, &stored, 256.0, 64);
        levels[1..4]
            .iter()
            .map(|l| l.methods[method].mean)
            .sum::<f64>()
            / 3.0
    };
    let (ridge_lean, ridge_clean) = (
        mean(ridges.clone(), "lean-f32"),
        mean(ridges.clone(), "clean-f32"),
    );
    assert!(
        ridge_clean > 1.3 * ridge_lean,
        "ridges: clean {ridge_clean} vs lean {ridge_lean}"
    );
    let (bump_lean, bump_clean) = (
        mean(bumps.clone(), "lean-f32"),
        mean(bumps.clone(), "clean-f32"),
    );
    assert!(
        (bump_clean - bump_lean).abs() < 0.25 * bump_lean + 0.02,
        "bumps: clean {bump_clean} vs lean {bump_lean}"
    );
    // The roughness layout is CLEAN's lobe with the base variance folded into the roughness
    // (r^4 = 2 v + 2 var, so its variance r^4 / 2 is CLEAN's plus v): in f32 it matches
    // CLEAN, to f32 rounding of the texels (a float64 CLEAN lobe in the test would be the
    // same computation).
    let ridge_rough = mean(ridges, "roughness-f32");
    assert!(
        (ridge_rough - ridge_clean).abs() < 0.02 * ridge_clean + 1e-3,
        "ridges: roughness {ridge_rough} vs clean {ridge_clean}"
    );
    let bump_rough = mean(bumps, "roughness-f32");
    assert!(
        (bump_rough - bump_clean).abs() < 0.02 * bump_clean + 1e-3,
        "bumps: roughness {bump_rough} vs clean {bump_clean}"
    );
}

/// The bake's path, which exports, encodes and drops one band of rows at a time, writes the
/// textures the whole export gives, for a map base (filtered level by level) on odd sizes, in every
/// texel type; and the f32 levels of an ORM channel are the f64 ones, rounded once.
#[test]
fn the_roughness_textures_level_by_level_equal_those_of_the_whole_export() {
    use lean_core::normal::YConvention;
    use lean_core::roughness::{
        Bands, filter_levels, filter_levels_f32, textures, textures_of_chain,
    };
    use lean_core::storage::LevelOrder;
    use lean_core::storage::TextureFormat;
    // 150 and 131 rows: levels of several bands of 64, the last short and not a multiple of 4.
    for (w, h) in [(37, 23), (1, 9), (16, 16), (5, 150), (70, 131)] {
        let map = NormalMap::from_fn(w, h, |x, y| {
            normal(0.6 * (x as f32 * 0.9).sin(), 0.4 * (y as f32 * 1.7).cos())
        });
        let chain = LeanChain::from_normals(map, EdgeMode::Wrap, Precision::F64);
        let values: Vec<f32> = (0..w * h).map(|i| (i % 7) as f32 / 6.0).collect();
        let base = BaseRoughness::Map(RoughnessMap::new(w, h, values.clone()).unwrap());
        let levels = export(&chain, &base).unwrap();
        for format in TextureFormat::ALL {
            for y in [YConvention::YUp, YConvention::YDown] {
                let whole = textures(&levels, format, y, None).unwrap();
                let streamed = textures_of_chain(&chain, &base, format, y, None).unwrap();
                assert_eq!(whole, streamed, "{w}x{h} {format:?} {y:?}");
                // Smallest level first (KTX2's order), each band handed over as it is made.
                let bands = Bands {
                    chain: &chain,
                    base: &base,
                    format,
                    y,
                    orm: None,
                };
                let mut seen: Vec<usize> = Vec::new();
                let mut got = [
                    vec![Vec::new(); levels.len()],
                    vec![Vec::new(); levels.len()],
                ];
                let worst = bands
                    .encode(None, LevelOrder::CoarsestFirst, |k, band| {
                        let (n, r) = band.expect("nothing placed without a placer");
                        if seen.last() != Some(&k) {
                            seen.push(k);
                        }
                        got[0][k].extend_from_slice(n);
                        got[1][k].extend_from_slice(r);
                        Ok(())
                    })
                    .unwrap();
                let order: Vec<usize> = (0..levels.len()).rev().collect();
                assert_eq!(seen, order, "{w}x{h}: coarsest first, each level once");
                let bytes = |t: &lean_core::storage::PlainTexture| -> Vec<Vec<u8>> {
                    t.levels.iter().map(|l| l.bytes.clone()).collect()
                };
                assert_eq!(got[0], bytes(&whole.normal), "{w}x{h} normal");
                assert_eq!(got[1], bytes(&whole.roughness), "{w}x{h} roughness");
                assert_eq!(worst, whole.max_error);
                let shapes = lean_core::roughness::shapes(format, false, (w, h));
                assert_eq!(shapes, [whole.normal.shape(), whole.roughness.shape()]);
            }
        }
        let wide: Vec<f64> = values.iter().map(|&v| v as f64).collect();
        let expected: Vec<Vec<f32>> = filter_levels(wide.clone(), w, h)
            .into_iter()
            .map(|l| l.into_iter().map(|v| v as f32).collect())
            .collect();
        assert_eq!(filter_levels_f32(wide, w, h), expected, "{w}x{h}");
    }
}
