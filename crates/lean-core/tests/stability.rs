//! Numerical stability suite and accuracy claims (issue 6): hard maps through every format,
//! the accuracy analysis, and evaluation, with no NaN or Inf anywhere; LEAN beating naive
//! filtering where slopes really vary; float16 costing little over float32.

use glam::{DVec2, DVec3, Vec3};
use lean_core::accuracy::{self, StoredFormats};
use lean_core::eval::{self, Lobe};
use lean_core::input::{RawImage, Samples, SourceInfo};
use lean_core::mip::{EdgeMode, LeanChain, Precision};
use lean_core::normal::{DecodeOptions, NormalMap, decode_normals};

struct Lcg(u64);
impl Lcg {
    fn uniform(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        let (a, b) = (self.uniform(), self.uniform());
        (-2.0 * a.ln()).sqrt() * (2.0 * std::f64::consts::PI * b).cos()
    }
}

/// Slopes drawn from a Gaussian of standard deviation `sigma` (a rough, crisp surface).
fn gaussian_slopes(size: u32, sigma: f64, seed: u64) -> NormalMap {
    let mut r = Lcg(seed);
    let data = (0..size * size)
        .map(|_| {
            Vec3::new(
                (r.normal() * sigma) as f32,
                (r.normal() * sigma) as f32,
                1.0,
            )
            .normalize()
        })
        .collect();
    NormalMap::new(size, size, data).unwrap()
}

fn hard_maps() -> Vec<(&'static str, NormalMap)> {
    let z = lean_core::normal::DEFAULT_Z_MIN;
    let graze = (1.0 - z * z).sqrt();
    vec![
        (
            "grazing at the clamp",
            NormalMap::from_fn(16, 16, |x, y| {
                if (x + y) % 2 == 0 {
                    Vec3::new(graze, 0.0, z)
                } else {
                    Vec3::new(0.0, -graze, z)
                }
            }),
        ),
        // Columns tilted +-84 degrees: each coarse footprint is two spikes 20 slopes apart.
        (
            "grazing stripes",
            NormalMap::from_fn(32, 32, |x, _| {
                Vec3::new(if x % 2 == 0 { 0.99 } else { -0.99 }, 0.0, 0.1)
            }),
        ),
        (
            "constant",
            NormalMap::from_fn(8, 8, |_, _| Vec3::new(0.3, 0.2, 1.0)),
        ),
        (
            "checkerboard",
            NormalMap::from_fn(32, 32, |x, y| {
                if (x + y) % 2 == 0 {
                    Vec3::new(0.8, 0.0, 1.0)
                } else {
                    Vec3::new(-0.8, 0.0, 1.0)
                }
            }),
        ),
        // Slopes ~220: second moments ~48000, close to float16's 65504.
        (
            "near float16 limit",
            NormalMap::from_fn(4, 4, |x, _| {
                if x % 2 == 0 {
                    Vec3::new(220.0, 0.0, 1.0)
                } else {
                    Vec3::Z
                }
            }),
        ),
        (
            "1x1",
            NormalMap::from_fn(1, 1, |_, _| Vec3::new(-0.5, 0.5, 1.0)),
        ),
        ("odd 37x5", gaussian_slopes(37, 0.4, 3)),
        ("large slopes", gaussian_slopes(16, 3.0, 4)),
    ]
}

#[test]
fn hard_maps_stay_finite_in_every_format_analysis_and_evaluation() {
    let dirs: Vec<DVec3> = (0..50)
        .map(|i| {
            let a = i as f64 * 0.37;
            DVec3::new(
                a.cos() * (i as f64 / 50.0),
                a.sin() * (i as f64 / 50.0),
                1.0 - i as f64 / 55.0,
            )
            .normalize()
        })
        .collect();
    for (name, map) in hard_maps() {
        let chain = LeanChain::build(&map, EdgeMode::Wrap, Precision::F64);
        let stored = StoredFormats::pack(&chain).unwrap_or_else(|e| panic!("{name}: {e}"));
        for (format, packed) in &stored.formats {
            assert!(packed.max_power.is_finite() && packed.max_power > 0.0);
            for lvl in &packed.levels {
                for t in format.decode_level(packed.scale, &lvl.lean1, &lvl.lean2) {
                    assert!(
                        t.to_array().iter().all(|v| v.is_finite()),
                        "{name} {format:?}: {t:?}"
                    );
                    for base in [0.0, 1.0 / 1024.0, 1.0 / 8.0] {
                        let lobe = Lobe::from_moments(
                            DVec2::new(t.b[0] as f64, t.b[1] as f64),
                            [t.m_xx as f64, t.m_yy as f64, t.m_xy as f64],
                            base,
                        );
                        for &h in &dirs {
                            for v in [
                                lobe.ndf(h),
                                eval::specular_thesis(&lobe, h, DVec3::Z),
                                eval::specular_microfacet(
                                    &lobe,
                                    h,
                                    DVec3::new(0.3, 0.0, 0.95).normalize(),
                                    0.04,
                                ),
                            ] {
                                assert!(v.is_finite() && v >= 0.0, "{name} {format:?}: {v}");
                            }
                        }
                    }
                }
            }
        }
        // Every method's lobe is at least as wide as the base lobe, so against a mixture of K
        // base lobes its relative L2 error is at most sqrt(K + 1): a measure that resolves
        // the mixture never reports more (grazing stripes once gave 4e138 on a coarse grid).
        let bound = (accuracy::MAX_COMPONENTS as f64 + 1.0).sqrt();
        for lvl in accuracy::analyze(&chain, &stored, 64.0, 64) {
            for (m, e) in &lvl.methods {
                assert!(
                    e.mean.is_finite() && e.p99.is_finite() && e.mean >= 0.0 && e.p99 <= bound,
                    "{name} L{} {m}: {e:?}",
                    lvl.level
                );
            }
        }
    }
}

#[test]
fn non_finite_float_input_never_reaches_the_normals() {
    let samples = vec![
        f32::NAN,
        0.0,
        1.0,
        0.0,
        f32::INFINITY,
        1.0,
        0.2,
        0.1,
        0.97,
        f32::NEG_INFINITY,
        0.0,
        0.0,
    ];
    let raw = RawImage {
        width: 4,
        height: 1,
        channels: 3,
        channel_names: vec![],
        samples: Samples::F32(samples),
        info: SourceInfo {
            container: "exr",
            bit_depth: 32,
            ..Default::default()
        },
    };
    let opts = DecodeOptions {
        float_encoding: lean_core::normal::FloatEncoding::Signed,
        ..Default::default()
    };
    let (map, stats) = decode_normals(&raw, &opts).unwrap();
    assert_eq!(stats.non_finite, 3);
    assert!(
        map.data()
            .iter()
            .all(|n| n.is_finite() && (n.length() - 1.0).abs() < 1e-5 && n.z > 0.0)
    );
}

#[test]
fn lean_beats_naive_by_2x_at_every_coarse_level_where_slopes_vary() {
    // (Footprints of a few texels with lobes 20 base deviations apart, e.g. sigma 0.6 at
    // s = 1024, are mixtures of separate spikes that no single Gaussian fits: see
    // docs/ACCURACY.md.)
    for (sigma, power) in [(0.3, 256.0), (0.15, 64.0), (0.1, 256.0)] {
        let map = gaussian_slopes(64, sigma, 11);
        let chain = LeanChain::build(&map, EdgeMode::Wrap, Precision::F32);
        let stored = StoredFormats::pack(&chain).unwrap();
        let report = accuracy::analyze(&chain, &stored, power, 256);
        for lvl in &report[1..] {
            let (naive, f32e, f16e) = (
                lvl.methods["naive"].mean,
                lvl.methods["lean-f32"].mean,
                lvl.methods["lean-f16"].mean,
            );
            assert!(
                f32e * 2.0 <= naive,
                "sigma {sigma} s {power} L{}: LEAN {f32e} vs naive {naive}",
                lvl.level
            );
            // float16 costs little over float32.
            assert!(
                f16e <= f32e + 0.01,
                "sigma {sigma} L{}: f16 {f16e} vs f32 {f32e}",
                lvl.level
            );
        }
        // Level 0 is one lobe per texel: every method is exact up to storage precision.
        for m in ["naive", "lean-f32", "lean-f16"] {
            assert!(
                report[0].methods[m].mean < 0.02,
                "L0 {m}: {:?}",
                report[0].methods[m]
            );
        }
    }
}

#[test]
fn the_lean_error_of_a_gaussian_mixture_shrinks_with_the_footprint_spread() {
    // A footprint of i.i.d. Gaussian slopes tends to a Gaussian: LEAN's single Gaussian fits
    // coarse levels better than fine ones (where the mixture is a few separate lobes).
    let map = gaussian_slopes(64, 0.3, 5);
    let chain = LeanChain::build(&map, EdgeMode::Wrap, Precision::F32);
    let stored = StoredFormats::pack(&chain).unwrap();
    let r = accuracy::analyze(&chain, &stored, 256.0, 128);
    let e = |k: usize| r[k].methods["lean-f32"].mean;
    assert!(e(5) < e(1), "level 5 {} vs level 1 {}", e(5), e(1));
}
