//! Property tests: moment invariants on random maps, and decoders that never panic on
//! damaged files.

use glam::Vec3;
use lean_core::input;
use lean_core::mip::{EdgeMode, LeanChain, LevelRow, Precision, level_count, level_size};
use lean_core::names::Named;
use lean_core::normal::{DEFAULT_Z_MIN, DecodeOptions, NormalMap, decode_normals};
use lean_core::pass::{self, Decoded, LevelOneRows, LevelZeroRows, PassSink};
use lean_core::storage::{PackOptions, PackScratch, StorageFormat};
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

    /// Damaged files give input errors with the codes VALIDATION.md lists, never a panic. A
    /// PNG has a CRC over every byte after its signature and must end with IEND: any damage
    /// is refused as `corrupt` (or, where the signature itself changed, as not a PNG). A JPEG
    /// has no checksum: what still decodes must decode to unit normals, and keep the
    /// original's size unless the damage reached the frame header that holds it (a flipped
    /// height byte there is a valid JPEG of another height).
    #[test]
    fn damaged_files_give_errors_not_panics(cut in 0usize..4000, flips in proptest::collection::vec((0usize..40000, any::<u8>()), 0..8)) {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/normal_maps");
        for name in ["r_normal_map.png", "Ground054_1K-JPG_NormalGL.jpg"] {
            let original = std::fs::read(dir.join(name)).expect("shared test data");
            let mut bytes = original.clone();
            for (at, v) in &flips {
                let i = at % bytes.len();
                bytes[i] ^= v;
            }
            bytes.truncate(bytes.len().saturating_sub(cut));
            let path = std::path::Path::new(name);
            let result = input::decode(&bytes, path);
            let png = name.ends_with(".png");
            match result {
                Err(e) => prop_assert!(
                    matches!(e.code(), "corrupt" | "unsupported-format" | "too-large" | "unreadable"),
                    "{name}: an error outside the documented codes: {e}"
                ),
                Ok(_) if png && bytes != original => {
                    prop_assert!(false, "{name}: a damaged PNG was read");
                }
                Ok(raw) => {
                    let whole = input::decode(&original, path).unwrap();
                    // The SOF0-3 frame header: FF C0..C3, length, precision, height, width.
                    let sof = original
                        .windows(2)
                        .position(|w| w[0] == 0xFF && (0xC0..=0xC3).contains(&w[1]))
                        .expect("a JPEG frame header");
                    let header = sof..sof + 9;
                    let size_bytes_changed = header.clone().any(|i| bytes.get(i) != original.get(i));
                    if !size_bytes_changed {
                        prop_assert_eq!((raw.width, raw.height), (whole.width, whole.height));
                    }
                    match decode_normals(&raw, &DecodeOptions::default()) {
                        Ok((normals, _)) => {
                            for n in normals.data().iter() {
                                prop_assert!(
                                    n.is_finite() && (n.length() - 1.0).abs() < 1e-3,
                                    "{name}: {n}"
                                );
                            }
                        }
                        Err(e) => prop_assert!(!e.code().is_empty(), "{name}: {e}"),
                    }
                }
            }
        }
    }
}

/// A sample of an image under test: mostly ordinary values, with the hard ones mixed in.
fn arb_float_sample() -> impl Strategy<Value = f32> {
    prop_oneof![
        8 => -1.2f32..1.2,
        1 => Just(0.0f32),
        1 => prop_oneof![Just(f32::NAN), Just(f32::INFINITY), Just(f32::NEG_INFINITY), Just(1e30f32), Just(-0.999f32)],
    ]
}

/// A decoded image of random size, sample type and channel count (2 = R,G from an EXR).
fn arb_raw() -> impl Strategy<Value = input::RawImage> {
    (1u32..40, 1u32..48, 0usize..3, 2u8..5).prop_flat_map(|(w, h, kind, channels)| {
        let n = (w * h * channels as u32) as usize;
        let samples = match kind {
            0 => proptest::collection::vec(any::<u8>(), n)
                .prop_map(input::Samples::U8)
                .boxed(),
            1 => proptest::collection::vec(any::<u16>(), n)
                .prop_map(input::Samples::U16)
                .boxed(),
            _ => proptest::collection::vec(arb_float_sample(), n)
                .prop_map(input::Samples::F32)
                .boxed(),
        };
        samples.prop_map(move |samples| {
            let float = matches!(samples, input::Samples::F32(_));
            // Integer images with two channels are grey + alpha: give them colour.
            let channels = if float { channels } else { channels.max(3) };
            let samples = match samples {
                input::Samples::U8(v) => input::Samples::U8(
                    v.into_iter()
                        .cycle()
                        .take((w * h) as usize * channels as usize)
                        .collect(),
                ),
                input::Samples::U16(v) => input::Samples::U16(
                    v.into_iter()
                        .cycle()
                        .take((w * h) as usize * channels as usize)
                        .collect(),
                ),
                s => s,
            };
            input::RawImage {
                width: w,
                height: h,
                channels,
                channel_names: Vec::new(),
                samples,
                info: input::SourceInfo {
                    container: if float { "exr" } else { "png" },
                    ..Default::default()
                },
            }
        })
    })
}

/// The decode of SPEC section 1 in f64, written out here: components, Y flip, z rebuilt for
/// R,G, x and y scaled (glTF's `normalTexture.scale`), non-finite or zero vectors flat,
/// normalised, tilted back to `z_min`.
fn reference_normal(
    raw: &input::RawImage,
    i: usize,
    opts: &DecodeOptions,
    signed: bool,
) -> [f64; 3] {
    let c = |k: usize| {
        let j = i * raw.channels as usize + k;
        let (v, int) = match &raw.samples {
            input::Samples::U8(v) => (v[j] as f64 / 255.0, true),
            input::Samples::U16(v) => (v[j] as f64 / 65535.0, true),
            input::Samples::F32(v) => (v[j] as f64, false),
        };
        if int || !signed { 2.0 * v - 1.0 } else { v }
    };
    let (x, mut y) = (c(0), c(1));
    if opts.y == lean_core::normal::YConvention::YDown {
        y = -y;
    }
    let z = if raw.channels == 2 {
        (1.0 - x * x - y * y).max(0.0).sqrt()
    } else {
        c(2)
    };
    let s = opts.xy_scale as f64;
    let (x, y) = (x * s, y * s);
    let len = (x * x + y * y + z * z).sqrt();
    if !len.is_finite() || len < 1e-6 {
        return [0.0, 0.0, 1.0];
    }
    let n = [x / len, y / len, z / len];
    if n[2] >= opts.z_min as f64 {
        return n;
    }
    let l = n[0].hypot(n[1]);
    if l < 1e-12 {
        return [0.0, 0.0, 1.0];
    }
    let xy = (1.0 - (opts.z_min as f64).powi(2)).sqrt() / l;
    [n[0] * xy, n[1] * xy, opts.z_min as f64]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, failure_persistence: None, ..ProptestConfig::default() })]

    /// The bake decodes the image in one pass that also filters level 1 and keeps the image
    /// as level 0 ([`pass::decode`]). It must hold the same normals, bit for bit, the
    /// same counts and the same levels as the map decoded up front and filtered
    /// ([`LeanChain::from_normals`]), and the normals must match an f64 decode written here,
    /// on hard samples (NaN, Inf, zero vectors, grazing and huge values, R,G maps, odd sizes
    /// that leave partial groups of texels and 3-row footprints).
    #[test]
    fn one_pass_decoding_matches_the_decoded_map_and_the_f64_reference(raw in arb_raw(), y_down in any::<bool>(), z_min in 0.05f32..0.5, f64_chain in any::<bool>(), xy_scale in prop_oneof![Just(1.0f32), 0.1f32..4.0]) {
        let opts = DecodeOptions {
            y: if y_down { lean_core::normal::YConvention::YDown } else { lean_core::normal::YConvention::YUp },
            z_min,
            xy_scale,
            float_encoding: lean_core::normal::FloatEncoding::Signed,
            ..DecodeOptions::default()
        };
        let precision = if f64_chain { Precision::F64 } else { Precision::F32 };
        let (eager, eager_stats) = decode_normals(&raw, &opts).unwrap();
        let built = LeanChain::build(&eager, EdgeMode::Wrap, precision);
        let Decoded { chain, stats, sums } = pass::decode(raw.clone(), &opts, EdgeMode::Wrap, precision, None).unwrap();
        prop_assert_eq!(eager_stats, stats);
        let lazy = chain.normals();
        let bits = |v: &[Vec3]| v.iter().flat_map(|n| n.to_array().map(f32::to_bits)).collect::<Vec<_>>();
        prop_assert_eq!(bits(&eager.data()), bits(&lazy.data()));
        let mut buf = Vec::new();
        for y in 0..raw.height {
            prop_assert_eq!(bits(lazy.row(y, &mut buf)), bits(&eager.data()[(y * raw.width) as usize..((y + 1) * raw.width) as usize]));
        }
        prop_assert_eq!(chain.level_count(), built.level_count());
        for k in 1..chain.level_count() {
            let (w, h) = chain.level_dims(k);
            for y in 0..h {
                for x in 0..w {
                    prop_assert_eq!(chain.texel_f64(k, x, y).map(f64::to_bits), built.texel_f64(k, x, y).map(f64::to_bits), "level {} texel {},{}", k, x, y);
                }
            }
        }
        prop_assert_eq!(lazy.max_abs_slope().to_bits(), eager.max_abs_slope().to_bits());
        // The curl sums gathered on the way give the correlation the level-0 test computes.
        let (w, h) = chain.level_dims(0);
        if w >= 3 && h >= 3 {
            let from_pass = lean_core::validate::y_correlation_at(&chain, &sums, 0);
            let direct = lean_core::validate::y_correlation_at(&built, &Default::default(), 0);
            prop_assert_eq!(from_pass.is_some(), direct.is_some());
            if let (Some(a), Some(b)) = (from_pass, direct) {
                prop_assert!((a - b).abs() < 1e-9, "{} vs {}", a, b);
            }
        }
        let w = raw.width as usize;
        let mut max_slope = 0.0f64;
        for (i, n) in eager.data().iter().enumerate() {
            prop_assert_eq!(lazy.get((i % w) as u32, (i / w) as u32).to_array().map(f32::to_bits), n.to_array().map(f32::to_bits));
            let r = reference_normal(&raw, i, &opts, true);
            for c in 0..3 {
                prop_assert!((n[c] as f64 - r[c]).abs() < 2e-6, "texel {i}: {n:?} vs {r:?}, samples {:?}, z_min {z_min}", (0..raw.channels as usize).map(|k| raw.sample(i, k)).collect::<Vec<_>>());
            }
            max_slope = max_slope.max((r[0] / r[2]).abs()).max((r[1] / r[2]).abs());
        }
        for m in [&eager, lazy] {
            prop_assert!((m.max_abs_slope() as f64 - max_slope).abs() <= 1e-5 * (1.0 + max_slope));
        }
        let measured = eager_stats.texels - eager_stats.invalid();
        prop_assert_eq!(eager_stats.texels, raw.texels() as u64);
        prop_assert!(measured == 0 || eager_stats.mean_length > 0.0);
    }
}

/// One band the pass over level 0 handed out: width, first row, normals, largest slope.
type Band = (u32, u32, Vec<Vec3>, f32);

/// Every band the pass handed out.
#[derive(Default)]
struct Collect(std::sync::Mutex<Vec<Band>>);

impl PassSink for Collect {
    fn rows(&self, r: LevelZeroRows<'_>) {
        let band = (r.width, r.first_row, r.normals.to_vec(), r.max_abs_slope);
        self.0.lock().unwrap().push(band);
    }
}

/// Every format that packs early, with the scale it is given: none or 1 for the float
/// formats, and for the unorm ones a scale they accept (above the map's largest slope; a flat
/// map gets 0.01, below the auto scale's 1/64 floor, which a scale the user gives may be).
fn early_formats(chain: &LeanChain, bv: f64) -> [(StorageFormat, Option<f32>); 4] {
    let slope = chain.normals().max_abs_slope() as f64;
    let scale = ((slope * slope + bv).sqrt() * 1.01 + 0.01) as f32;
    [
        (StorageFormat::Rgba16F, None),
        (StorageFormat::Rgba32F, Some(1.0)),
        (StorageFormat::Rgba16Unorm, Some(scale)),
        (StorageFormat::Rgba8Unorm, Some(scale)),
    ]
}

fn normal_bits(v: &[Vec3]) -> Vec<u32> {
    v.iter()
        .flat_map(|n| n.to_array().map(f32::to_bits))
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, failure_persistence: None, ..ProptestConfig::default() })]

    /// A bake packs level 0 while the pass over it decodes ([`pass::decode`] with a
    /// [`PassSink`]). Every row must come exactly once, with the normals of
    /// `decode_normals` and its band's largest slope, and [`EarlyPacker`] must give each
    /// band the bytes and counts of the chain's own packer, for every format that packs early
    /// (float formats, unorm ones at a given scale); unorm at the auto scale must refuse.
    #[test]
    fn the_level_zero_sink_gets_every_row_once_and_packs_as_the_chain_does(raw in arb_raw(), f64_chain in any::<bool>(), bv in prop_oneof![Just(0.0f64), 0.0f64..0.05], z_min in prop_oneof![Just(DEFAULT_Z_MIN), 0.0005f32..0.01]) {
        let opts = DecodeOptions {
            z_min,
            float_encoding: lean_core::normal::FloatEncoding::Signed,
            ..DecodeOptions::default()
        };
        let precision = if f64_chain { Precision::F64 } else { Precision::F32 };
        let sink = Collect::default();
        let chain = pass::decode(raw.clone(), &opts, EdgeMode::Wrap, precision, Some(&sink)).unwrap().chain;
        let (eager, _) = decode_normals(&raw, &opts).unwrap();
        let data = eager.data();
        let mut bands = sink.0.into_inner().unwrap();
        bands.sort_by_key(|b| b.1);
        let w = raw.width;
        let mut next = 0u32;
        for (bw, first, normals, slope) in &bands {
            prop_assert_eq!(*bw, w);
            prop_assert_eq!(*first, next, "every row once, in whole bands");
            prop_assert!(!normals.is_empty() && normals.len() % w as usize == 0);
            let rows = (normals.len() / w as usize) as u32;
            let want = &data[(first * w) as usize..((first + rows) * w) as usize];
            prop_assert_eq!(normal_bits(normals), normal_bits(want));
            let max = want.iter().flat_map(|n| [(n.x / n.z).abs(), (n.y / n.z).abs()]).fold(0.0f32, f32::max);
            prop_assert_eq!(slope.to_bits(), max.to_bits());
            next = first + rows;
        }
        prop_assert_eq!(next, raw.height);

        for (format, scale) in early_formats(&chain, bv) {
            let po = PackOptions { scale, base_variance: bv };
            let early = format.early_packer(&po, precision).unwrap().expect("packs early");
            let mut scratch = PackScratch::default();
            let mut refused = 0;
            let packer = format.packer(&chain, &po);
            for (_, first, normals, slope) in &bands {
                let rows = (normals.len() / w as usize) as u32;
                let n = early.row_bytes(w) * rows as usize;
                let (mut a, mut b) = (vec![0u8; n], vec![0u8; n]);
                let band = LevelZeroRows { width: w, first_row: *first, normals, max_abs_slope: *slope };
                let got = early.pack(band, &mut a, &mut b, &mut scratch);
                match (&packer, got) {
                    (Ok(p), Some(st)) => {
                        let (mut wa, mut wb) = (vec![0u8; n], vec![0u8; n]);
                        let want = p.pack_rows(0, *first..first + rows, &mut wa, &mut wb);
                        prop_assert!(a == wa && b == wb, "{} rows {}..", format.name(), first);
                        prop_assert_eq!(st, want);
                    }
                    (Err(_), None) => refused += 1,
                    (Ok(_), None) => prop_assert!(false, "{} refused a band the chain packs", format.name()),
                    (Err(_), Some(_)) => {}
                }
            }
            // A map the chain's packer refuses has a band the early packer refuses (and
            // nothing early is kept).
            prop_assert_eq!(packer.is_err(), refused > 0, "{}", format.name());
        }
        let auto = PackOptions { scale: None, base_variance: bv };
        for format in [StorageFormat::Rgba16Unorm, StorageFormat::Rgba8Unorm] {
            prop_assert!(format.early_packer(&auto, precision).unwrap().is_none());
        }
    }
}

/// One band of level 1 the pass handed out: first row, rows' moments as f64 bits.
type CoarseBand = (u32, Vec<[u64; 8]>);

/// A sink that takes level 1 as well, keeping both levels' bands.
#[derive(Default)]
struct CollectBoth {
    level0: Collect,
    moments: std::sync::Mutex<Vec<CoarseBand>>,
}

impl PassSink for CollectBoth {
    fn rows(&self, r: LevelZeroRows<'_>) {
        self.level0.rows(r);
    }
    fn takes_level_one(&self) -> bool {
        true
    }
    fn level_one(&self, r: LevelOneRows<'_>) {
        let bits: Vec<[u64; 8]> = match r.moments {
            LevelRow::F32(v) => v.iter().map(|t| t.map(|c| (c as f64).to_bits())).collect(),
            LevelRow::F64(v) => v.iter().map(|t| t.map(f64::to_bits)).collect(),
            LevelRow::Normals(_) => panic!("level 1 holds moments"),
        };
        assert_eq!(bits.len() % r.width as usize, 0, "whole rows");
        self.moments.lock().unwrap().push((r.first_row, bits));
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, failure_persistence: None, ..ProptestConfig::default() })]

    /// A sink that takes level 1 ([`PassSink::takes_level_one`], as a DDS bake's does) gets
    /// every row of level 1 exactly once, with the bits of the chain that keeps it; the chain
    /// then drops level 1 (always for an even level-1 height) and keeps the same coarser
    /// levels, the same validation results (curl test and softness, which read level 1) and,
    /// through [`EarlyPacker::pack_level_one`], the same packed level 1 in every format. Where
    /// the pass cannot filter level 2 band by band the chain keeps level 1 and the sink gets
    /// none of it.
    #[test]
    fn a_sink_that_takes_level_one_gets_the_kept_level_and_validation_is_unchanged(raw in arb_raw(), f64_chain in any::<bool>(), bv in prop_oneof![Just(0.0f64), 0.0f64..0.05]) {
        let opts = DecodeOptions {
            float_encoding: lean_core::normal::FloatEncoding::Signed,
            ..DecodeOptions::default()
        };
        let precision = if f64_chain { Precision::F64 } else { Precision::F32 };
        let sink = CollectBoth::default();
        let Decoded { chain: handed, stats: hs, sums: handed_sums } = pass::decode(raw.clone(), &opts, EdgeMode::Wrap, precision, Some(&sink)).unwrap();
        let Decoded { chain: kept, stats: ks, sums: kept_sums } = pass::decode(raw.clone(), &opts, EdgeMode::Wrap, precision, None).unwrap();
        prop_assert_eq!(hs, ks);
        let (w, h) = (raw.width, raw.height);
        prop_assert_eq!(handed.level_count(), kept.level_count());
        prop_assert_eq!(kept.first_stored(), 1);
        let mut bands = sink.moments.into_inner().unwrap();
        bands.sort_by_key(|b| b.0);
        let dropped = handed.first_stored() == 2;
        let (w1, h1) = (level_size(w, 1), level_size(h, 1));
        if level_count(w, h) > 2 && h1 % 2 == 0 {
            prop_assert!(dropped, "an even level-1 height is always handed over ({w}x{h})");
        }
        if !dropped {
            prop_assert!(bands.is_empty(), "no level-1 rows where the chain keeps level 1");
        } else {
            let mut next = 0u32;
            for (first, bits) in &bands {
                prop_assert_eq!(*first, next, "every level-1 row once, in whole bands");
                let rows = (bits.len() / w1 as usize) as u32;
                for (i, t) in bits.iter().enumerate() {
                    let (x, y) = (i as u32 % w1, first + i as u32 / w1);
                    prop_assert_eq!(*t, kept.texel_f64(1, x, y).map(f64::to_bits), "level 1 texel {},{}", x, y);
                }
                next = first + rows;
            }
            prop_assert_eq!(next, h1);
        }
        for k in 2..kept.level_count() {
            let (lw, lh) = kept.level_dims(k);
            for y in 0..lh {
                for x in 0..lw {
                    prop_assert_eq!(handed.texel_f64(k, x, y).map(f64::to_bits), kept.texel_f64(k, x, y).map(f64::to_bits), "level {} texel {},{}", k, x, y);
                }
            }
        }
        // What the chain keeps of a dropped level 1: each row's spread of the normals,
        // `sum(1 - |N|^2)`, here summed in f64 from the kept level.
        match handed_sums.spread_rows(1) {
            Some(rows) => {
                prop_assert!(dropped);
                prop_assert_eq!(rows.len(), h1 as usize);
                for (y, &got) in rows.iter().enumerate() {
                    let want: f64 = (0..w1).map(|x| {
                        let t = kept.texel_f64(1, x, y as u32);
                        1.0 - (t[0] * t[0] + t[1] * t[1] + t[2] * t[2])
                    }).sum();
                    prop_assert!((got - want).abs() <= 1e-12 * (1.0 + want.abs()), "row {}: {} vs {}", y, got, want);
                }
            }
            None => prop_assert!(!dropped),
        }
        // Validation reads levels 0 to 4; it must not see the difference.
        use lean_core::validate;
        for k in 0..kept.level_count().min(3) {
            let a = validate::y_correlation_at(&handed, &handed_sums, k).map(f64::to_bits);
            prop_assert_eq!(a, validate::y_correlation_at(&kept, &kept_sums, k).map(f64::to_bits), "curl test at level {}", k);
        }
        let depth = raw.info.bit_depth;
        prop_assert_eq!(format!("{:?}", validate::softness(&handed, &handed_sums, depth)), format!("{:?}", validate::softness(&kept, &kept_sums, depth)));
        let check = validate::CheckOptions::default();
        prop_assert_eq!(validate::check_normals(&raw, &handed, &handed_sums, &hs, &check), validate::check_normals(&raw, &kept, &kept_sums, &ks, &check));

        // The level-1 bands packed early are the kept chain's packed level 1.
        if dropped {
            for (format, scale) in early_formats(&kept, bv) {
                let po = PackOptions { scale, base_variance: bv };
                let Ok(packer) = format.packer(&kept, &po) else { continue };
                let early = format.early_packer(&po, precision).unwrap().expect("packs early");
                let mut scratch = PackScratch::default();
                let n = early.row_bytes(w1) * h1 as usize;
                let (mut a, mut b) = (vec![0u8; n], vec![0u8; n]);
                let (mut wa, mut wb) = (vec![0u8; n], vec![0u8; n]);
                let want = packer.pack_rows(1, 0..h1, &mut wa, &mut wb);
                // The whole level as one band (a row's bytes do not depend on its band).
                let level1: Vec<[f64; 8]> = (0..h1).flat_map(|y| (0..w1).map(move |x| (x, y))).map(|(x, y)| kept.texel_f64(1, x, y)).collect();
                let level1_f32: Vec<[f32; 8]> = level1.iter().map(|t| t.map(|c| c as f32)).collect();
                let moments = if f64_chain { LevelRow::F64(&level1) } else { LevelRow::F32(&level1_f32) };
                let rows = LevelOneRows { level0: (w, h), width: w1, first_row: 0, moments };
                let got = early.pack_level_one(rows, &mut a, &mut b, &mut scratch);
                prop_assert!(a == wa && b == wb, "{}: level 1 packed early", format.name());
                prop_assert_eq!(got, want);
            }
        }
    }
}
