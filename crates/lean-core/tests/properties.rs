//! Property tests: moment invariants on random maps, and decoders that never panic on
//! damaged files.

use glam::Vec3;
use lean_core::input;
use lean_core::mip::{EdgeMode, LeanChain, Precision};
use lean_core::normal::{DEFAULT_Z_MIN, DecodeOptions, NormalMap, decode_normals};
use lean_core::storage::{PackOptions, StorageFormat};
use proptest::prelude::*;

fn arb_map() -> impl Strategy<Value = NormalMap> {
    (1u32..24, 1u32..24).prop_flat_map(|(w, h)| {
        proptest::collection::vec((-12.0f32..12.0, -12.0f32..12.0), (w * h) as usize).prop_map(
            move |slopes| {
                // Slopes up to the default clamp (tan 85 deg ~ 11.4) and a bit beyond.
                let data = slopes
                    .into_iter()
                    .map(|(x, y)| {
                        let n = Vec3::new(x, y, 1.0).normalize();
                        if n.z < DEFAULT_Z_MIN {
                            Vec3::new(n.x, n.y, DEFAULT_Z_MIN).normalize()
                        } else {
                            n
                        }
                    })
                    .collect();
                NormalMap::new(w, h, data).unwrap()
            },
        )
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn every_level_is_a_valid_slope_distribution(map in arb_map()) {
        let chain = LeanChain::build(&map, EdgeMode::Wrap, Precision::F64);
        let l0: Vec<_> = map.data().iter().map(|n| (n.x / n.z, n.y / n.z)).collect();
        let (min_x, max_x) = l0.iter().fold((f32::MAX, f32::MIN), |a, b| (a.0.min(b.0), a.1.max(b.0)));
        for k in 0..chain.level_count() {
            let (w, h) = chain.level_dims(k);
            for y in 0..h {
                for x in 0..w {
                    let t = chain.texel_f64(k, x, y);
                    let (bx, by) = (t[4], t[5]);
                    let (sxx, syy, sxy) = (t[6] - bx * bx, t[7] - by * by, t[3] - bx * by);
                    let tol = 1e-9 * (1.0 + t[6].max(t[7]));
                    prop_assert!(sxx >= -tol && syy >= -tol, "variance {sxx} {syy}");
                    prop_assert!(sxx * syy - sxy * sxy >= -tol * (1.0 + t[6].max(t[7])), "det");
                    // A mean of normals is no longer than 1; a mean slope lies in the hull.
                    prop_assert!(t[0] * t[0] + t[1] * t[1] + t[2] * t[2] <= 1.0 + 1e-6); // f32 unit normals
                    prop_assert!(bx >= min_x as f64 - 1e-5 && bx <= max_x as f64 + 1e-5);
                }
            }
        }
    }

    #[test]
    fn stored_covariance_is_psd_in_every_format(map in arb_map(), base in 0.0f64..0.05) {
        let chain = LeanChain::build(&map, EdgeMode::Clamp, Precision::F32);
        for format in StorageFormat::ALL {
            let packed = format.pack_chain(&chain, &PackOptions { scale: None, base_variance: base }).unwrap();
            prop_assert!(packed.max_power > 0.0 && packed.max_power.is_finite());
            for lvl in &packed.levels {
                for t in format.decode_level(packed.scale, &lvl.lean1, &lvl.lean2) {
                    prop_assert!(t.to_array().iter().all(|v| v.is_finite()));
                    let [sxx, syy, sxy] = t.covariance();
                    let mag = 1.0 + t.m_xx.max(t.m_yy) as f64;
                    prop_assert!(sxx >= -1e-6 * mag && syy >= -1e-6 * mag, "{format:?}: {sxx} {syy}");
                    prop_assert!(sxx * syy - sxy * sxy >= -1e-6 * mag * mag, "{format:?}: det");
                }
            }
        }
    }

    #[test]
    fn damaged_files_give_errors_not_panics(cut in 0usize..4000, flips in proptest::collection::vec((0usize..40000, any::<u8>()), 0..8)) {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/normal_maps");
        for name in ["r_normal_map.png", "Ground054_1K-JPG_NormalGL.jpg"] {
            let mut bytes = std::fs::read(dir.join(name)).expect("shared test data");
            for (at, v) in &flips {
                if !bytes.is_empty() {
                    let i = at % bytes.len();
                    bytes[i] ^= v;
                }
            }
            bytes.truncate(bytes.len().saturating_sub(cut));
            if let Ok(raw) = input::decode(&bytes, std::path::Path::new(name)) {
                // Whatever decodes must also decode as normals without panicking.
                let _ = decode_normals(&raw, &DecodeOptions::default());
            }
        }
    }
}
