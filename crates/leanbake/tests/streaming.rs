//! The streamed pairs (packed band by band straight into both files, levels 0 and 1 packed
//! during the pass over level 0 where they can be) hold the in-memory path's data:
//! `pack_chain` then one `write` per texture (DDS: the same bytes; EXR: the same levels).

use glam::Vec3;
use lean_core::mip::{EdgeMode, LeanChain, Precision};
use lean_core::names::Named;
use lean_core::normal::{NormalMap, decode_normals};
use lean_core::storage::{PackOptions, StorageFormat};
use lean_format::{Container, Texture, dds};

mod common;

fn map(w: u32, h: u32) -> NormalMap {
    NormalMap::from_fn(w, h, |x, y| {
        let (u, v) = (x as f32 * 0.91, y as f32 * 1.37);
        Vec3::new(
            (u.sin() * 2.0 + v.cos()) * 0.6,
            (v * 0.7).sin() - u.cos() * 0.3,
            1.0,
        )
    })
}

/// Two real maps and generated 8-bit PNGs of the sizes where the pass's hand-over differs:
/// odd, thin, 1x1, a level-1 height of 9 (level 1 kept: 30x18) and an odd level-1 height
/// handed over (20x14).
fn inputs(dir: &std::path::Path) -> Vec<std::path::PathBuf> {
    let mut inputs = vec![
        common::shared("normal_maps/scifi_1_normal.png"),
        common::shared("normal_maps/r_normal_map.png"),
    ];
    for (w, h) in [(37, 5), (1, 1), (3, 200), (130, 17), (30, 18), (20, 14)] {
        let p = dir.join(format!("gen{w}x{h}.png"));
        image::RgbImage::from_fn(w, h, |x, y| {
            let n = map(w, h).get(x, y).normalize();
            image::Rgb(
                n.to_array()
                    .map(|c| ((c * 0.5 + 0.5) * 255.0).round() as u8),
            )
        })
        .save(&p)
        .unwrap();
        inputs.push(p);
    }
    inputs
}

#[test]
fn streamed_pair_equals_the_in_memory_pair_for_any_band_size() {
    let opts = PackOptions {
        scale: None,
        base_variance: 0.01,
    };
    let id = lean_format::bake_id::BakeId([7; 16]);
    for (w, h) in [(64, 64), (37, 5), (3, 200), (1, 1), (130, 17)] {
        let chain = LeanChain::build(&map(w, h), EdgeMode::Wrap, Precision::F32);
        for format in StorageFormat::ALL {
            let packed = format.pack_chain(&chain, &opts).unwrap();
            let want = |t| {
                let mut v = Vec::new();
                Container::Dds
                    .write(&packed, t, &id, &mut std::io::Cursor::new(&mut v))
                    .unwrap();
                v
            };
            let (want1, want2) = (want(Texture::Lean1), want(Texture::Lean2));
            let packer = format.packer(&chain, &opts).unwrap();
            // One row per band, a few rows, and the bake's band size.
            for band in [
                1,
                3 * w as usize * format.bytes_per_texel(),
                dds::BAND_BYTES,
            ] {
                let (mut got1, mut got2) = (Vec::new(), Vec::new());
                let stats = dds::write_pair_streamed(
                    &packer,
                    &id,
                    ("a.dds".as_ref(), &mut got1),
                    ("b.dds".as_ref(), &mut got2),
                    band,
                )
                .unwrap();
                let what = format!("{w}x{h} {} band {band}", format.name());
                assert!(got1 == want1, "lean1 {what}");
                assert!(got2 == want2, "lean2 {what}");
                assert_eq!(stats.psd_fixes, packed.psd_fixes, "{what}");
                assert_eq!(stats.max_cov_error, packed.max_cov_error, "{what}");
            }
        }
    }
}

/// The streamed KTX2 pair holds the in-memory path's file: the same bytes without
/// supercompression, and with zstd the same levels (each level one frame, whatever the band
/// size that fed it), for every format, odd sizes and 1x1.
#[test]
fn streamed_ktx2_pair_equals_the_in_memory_pair_for_any_band_size() {
    use lean_format::ktx2::{self, Ktx2Options};
    use lean_format::{Stamp, TextureLevels};

    let opts = PackOptions {
        scale: None,
        base_variance: 0.01,
    };
    let id = lean_format::bake_id::BakeId([7; 16]);
    for (w, h) in [(64, 64), (37, 5), (3, 200), (1, 1), (130, 17)] {
        let chain = LeanChain::build(&map(w, h), EdgeMode::Wrap, Precision::F32);
        for format in StorageFormat::ALL {
            let packed = format.pack_chain(&chain, &opts).unwrap();
            let packer = format.packer(&chain, &opts).unwrap();
            for zstd in [None, Some(3)] {
                let options = |role: &str| Ktx2Options {
                    zstd,
                    metadata: vec![("leanbake.role".into(), role.into())],
                    writer: "test".into(),
                };
                let (o1, o2) = (options("lean1"), options("lean2"));
                let want = |t, o: &Ktx2Options| {
                    let stamp = Stamp {
                        id,
                        ktx2: o.clone(),
                        ..Stamp::default()
                    };
                    let mut v = Vec::new();
                    Container::Ktx2
                        .write_stamped(&packed, t, &stamp, &mut std::io::Cursor::new(&mut v))
                        .unwrap();
                    v
                };
                let (want1, want2) = (want(Texture::Lean1, &o1), want(Texture::Lean2, &o2));
                for band in [
                    1,
                    3 * w as usize * format.bytes_per_texel(),
                    dds::BAND_BYTES,
                ] {
                    let (mut got1, mut got2) = (
                        std::io::Cursor::new(Vec::new()),
                        std::io::Cursor::new(Vec::new()),
                    );
                    let stats = ktx2::write_pair_streamed(
                        &packer,
                        None,
                        &id,
                        ("a.ktx2".as_ref(), &o1, &mut got1),
                        ("b.ktx2".as_ref(), &o2, &mut got2),
                        band,
                        None,
                    )
                    .unwrap();
                    let (got1, got2) = (got1.into_inner(), got2.into_inner());
                    let what = format!("{w}x{h} {} zstd {zstd:?} band {band}", format.name());
                    if zstd.is_none() {
                        assert!(got1 == want1, "lean1 {what}");
                        assert!(got2 == want2, "lean2 {what}");
                    }
                    for (t, got, want) in [
                        (Texture::Lean1, &got1, &want1),
                        (Texture::Lean2, &got2, &want2),
                    ] {
                        let (got, want) = (ktx2::read(got).unwrap(), ktx2::read(want).unwrap());
                        assert_eq!(got, want, "{t:?} {what}");
                        let levels = TextureLevels::of_chain(&packed, t).levels;
                        assert_eq!(got.levels.len(), levels.len(), "{what}");
                        for (k, (g, l)) in got.levels.iter().zip(&levels).enumerate() {
                            assert!(g.2 == l.2, "{t:?} level {k} of {what}");
                        }
                    }
                    assert_eq!(stats.psd_fixes, packed.psd_fixes, "{what}");
                    assert_eq!(stats.max_cov_error, packed.max_cov_error, "{what}");
                    if zstd.is_some() {
                        continue;
                    }
                    // Levels written during the pass at the offsets `early_offsets` gives
                    // the headers: the index is the in-memory writer's; at any other offset
                    // (a header of another length) the write is refused, naming the file.
                    let at = |o: &Ktx2Options| {
                        ktx2::early_offsets(format, (w, h), &id, o).expect("uncompressed")
                    };
                    for (offsets, ok) in [([at(&o1), at(&o2)], true), ([[8, 8], at(&o2)], false)] {
                        let (mut a, mut b) = (
                            std::io::Cursor::new(Vec::new()),
                            std::io::Cursor::new(Vec::new()),
                        );
                        let r = ktx2::write_pair_streamed(
                            &packer,
                            None,
                            &id,
                            ("a.ktx2".as_ref(), &o1, &mut a),
                            ("b.ktx2".as_ref(), &o2, &mut b),
                            band,
                            Some((1, offsets)),
                        );
                        match (r, ok) {
                            (Ok(_), true) => {
                                // The header and levels 1 and up are the in-memory file's.
                                let (a, at0) = (a.into_inner(), offsets[0][0] as usize);
                                assert!(a[..] == want1[..a.len().min(at0)], "{what}: placed");
                                assert_eq!(a.len(), at0, "{what}: level 0 left to the pass");
                            }
                            (Err(e), false) => {
                                assert!(e.to_string().contains("a.ktx2"), "{what}: {e}")
                            }
                            (r, _) => panic!("{what}: {:?}", r.map(|_| ())),
                        }
                    }
                }
            }
        }
    }
}

/// The DDS pair a bake writes, and the uncompressed KTX2 pair, hold the in-memory path's
/// bytes (decode, `pack_chain`, one `write` per texture) whichever way they were written: levels 0 and 1 packed and written from
/// the pass over level 0 (float formats, unorm at a given scale), level 1 kept and written
/// with the coarser levels where the pass cannot filter level 2 band by band (30x18: a
/// level-1 height of 9), or after the pass from level 1's moments kept in a scratch file
/// (unorm at the map's own scale, f32 and f64).
/// Streamed 8-bit PNGs, a 16-bit PNG (decoded whole), odd sizes (20x14: an odd level-1
/// height handed over) and 1x1, f32 and f64 chains, the findings included.
#[test]
fn baked_pairs_equal_the_in_memory_pair_however_the_levels_were_written() {
    use leanbake::bake::{BakeOptions, Outputs, bake_file};

    let dir = tempfile::tempdir().unwrap();
    let inputs = inputs(dir.path());
    let sixteen = common::shared("normal_maps/ninja_normal_16bit.png");
    let runs = [
        (StorageFormat::Rgba16F, None, Precision::F32),
        (StorageFormat::Rgba16F, None, Precision::F64),
        (StorageFormat::Rgba32F, None, Precision::F32),
        (StorageFormat::Rgba16Unorm, Some(16.0), Precision::F32),
        (StorageFormat::Rgba8Unorm, None, Precision::F32),
        (StorageFormat::Rgba16Unorm, None, Precision::F64),
    ];
    let out = Outputs::pair(
        dir.path().join("a.lean1.dds"),
        dir.path().join("a.lean2.dds"),
    );
    let check = |input: &std::path::Path, opts: &BakeOptions| {
        let report = bake_file(input, &out, opts).map_err(|f| f.error).unwrap();
        let (_, raw) = lean_core::input::load(input).unwrap();
        // The reference: the normals decoded whole, the chain filtered from them, and the
        // checks reading every level (no sums from a pass).
        let (normals, stats) = decode_normals(&raw, &opts.decode).unwrap();
        let chain = LeanChain::from_normals(normals, opts.edge, opts.precision);
        let check = lean_core::validate::CheckOptions {
            y: opts.decode.y,
            assume_linear: opts.assume_linear,
        };
        let mut findings = lean_core::validate::check_raw(&raw, &check);
        findings.extend(lean_core::validate::check_normals(
            &raw,
            &chain,
            &Default::default(),
            &stats,
            &check,
        ));
        let pack = PackOptions {
            scale: opts.scale,
            base_variance: opts.base_power.map_or(0.0, |s| 1.0 / s),
        };
        let packed = opts.storage_format().pack_chain(&chain, &pack).unwrap();
        let what = format!("{} {:?}", input.display(), opts.format);
        let id = opts.bake_id(
            &leanbake::bake::input_hash(&std::fs::read(input).unwrap()),
            None,
        );
        assert_eq!(report.bake_id, id.to_hex(), "{what}");
        for (t, path) in [
            (Texture::Lean1, out.first()),
            (Texture::Lean2, out.textures()[1].as_path()),
        ] {
            let mut want = Vec::new();
            Container::Dds
                .write(&packed, t, &id, &mut std::io::Cursor::new(&mut want))
                .unwrap();
            assert!(std::fs::read(path).unwrap() == want, "{t:?} of {what}");
        }
        // The same bake to an uncompressed KTX2 pair (levels 0 and 1 written during the pass
        // where the codes allow, at offsets fixed before it): the in-memory writer's bytes.
        let ktx = Outputs::pair(
            dir.path().join("a.lean1.ktx2"),
            dir.path().join("a.lean2.ktx2"),
        );
        bake_file(input, &ktx, opts).map_err(|f| f.error).unwrap();
        let stamps = opts.stamps(&id, &[("scale", packed.scale.to_string())]);
        for ((t, path), stamp) in [Texture::Lean1, Texture::Lean2]
            .into_iter()
            .zip(ktx.textures())
            .zip(&stamps)
        {
            let mut want = Vec::new();
            Container::Ktx2
                .write_stamped(&packed, t, stamp, &mut std::io::Cursor::new(&mut want))
                .unwrap();
            assert!(
                std::fs::read(path).unwrap() == want,
                "{t:?} of {what} in KTX2"
            );
        }
        assert_eq!(report.findings, findings, "{what}");
        assert_eq!(report.counts.psd_fixes, packed.psd_fixes, "{what}");
        assert_eq!(
            report.max_covariance_error,
            Some(packed.max_cov_error),
            "{what}"
        );
    };
    for input in &inputs {
        for (format, scale, precision) in runs {
            let opts = BakeOptions {
                format: format.into(),
                scale,
                precision,
                base_power: Some(64.0),
                assume_linear: true,
                ..BakeOptions::default()
            };
            check(input, &opts);
        }
    }
    check(&sixteen, &BakeOptions::default());
    common::assert_no_temporaries(dir.path());
}

/// The EXR and KTX2 pairs a bake writes hold the in-memory path's levels (decode,
/// `pack_chain`), as the exr crate and the KTX2 reader read them back, whether level 1 was
/// packed in the pass over level 0, kept by the chain and packed with the coarser levels
/// (30x18), or its moments kept in a scratch file (unorm at the map's own scale); both float
/// formats and a unorm one, f32 and f64 chains, KTX2 with and without zstd.
#[test]
fn baked_exr_and_ktx2_pairs_hold_the_in_memory_levels_however_level_one_was_packed() {
    use leanbake::bake::{BakeOptions, Outputs, bake_file};

    let dir = tempfile::tempdir().unwrap();
    let pair = |ext: &str| {
        Outputs::pair(
            dir.path().join(format!("a.lean1.{ext}")),
            dir.path().join(format!("a.lean2.{ext}")),
        )
    };
    let runs = [
        ("exr", None, StorageFormat::Rgba16F, None, Precision::F32),
        ("exr", None, StorageFormat::Rgba16F, None, Precision::F64),
        ("exr", None, StorageFormat::Rgba32F, None, Precision::F32),
        ("ktx2", None, StorageFormat::Rgba16F, None, Precision::F32),
        (
            "ktx2",
            Some(3),
            StorageFormat::Rgba16F,
            None,
            Precision::F64,
        ),
        (
            "ktx2",
            Some(3),
            StorageFormat::Rgba32F,
            None,
            Precision::F32,
        ),
        (
            "ktx2",
            Some(1),
            StorageFormat::Rgba8Unorm,
            Some(4.0),
            Precision::F32,
        ),
        (
            "ktx2",
            Some(3),
            StorageFormat::Rgba8Unorm,
            None,
            Precision::F32,
        ),
    ];
    for input in &inputs(dir.path()) {
        for (ext, zstd, format, scale, precision) in runs {
            let out = pair(ext);
            let opts = BakeOptions {
                format: format.into(),
                precision,
                scale,
                zstd,
                base_power: Some(64.0),
                assume_linear: true,
                ..BakeOptions::default()
            };
            let report = bake_file(input, &out, &opts).map_err(|f| f.error).unwrap();
            let (_, raw) = lean_core::input::load(input).unwrap();
            let (normals, _) = decode_normals(&raw, &opts.decode).unwrap();
            let chain = LeanChain::from_normals(normals, opts.edge, opts.precision);
            let pack = PackOptions {
                scale,
                base_variance: 1.0 / 64.0,
            };
            let packed = format.pack_chain(&chain, &pack).unwrap();
            let what = format!(
                "{} {ext} zstd {zstd:?} {format:?} {precision:?}",
                input.display()
            );
            for (t, path) in [
                (Texture::Lean1, out.first()),
                (Texture::Lean2, out.textures()[1].as_path()),
            ] {
                let got = lean_format::read_texture(path).unwrap();
                assert_eq!(got.levels.len(), packed.levels.len(), "{what}");
                for (k, (w, h, bytes)) in got.levels.iter().enumerate() {
                    assert_eq!((*w, *h), chain.level_dims(k), "{what} level {k}");
                    assert!(bytes == t.bytes(&packed, k), "{t:?} level {k} of {what}");
                }
            }
            assert_eq!(report.counts.psd_fixes, packed.psd_fixes, "{what}");
            assert_eq!(
                report.max_covariance_error,
                Some(packed.max_cov_error),
                "{what}"
            );
        }
    }
    common::assert_no_temporaries(dir.path());
}

/// The clean layout's texture as a bake writes it (level 1 taken from the pass where it can
/// be: packed in half or float, its four moments kept for BC6H) holds the bytes of the texture
/// made from a chain filtered whole, with the same offsets and reported error: half, float and
/// BC6H, f32 and f64 chains, DDS and uncompressed KTX2 (whose levels go the other way).
#[test]
fn baked_clean_textures_equal_the_in_memory_texture_however_level_one_was_taken() {
    use lean_core::layout::Layout;
    use lean_core::storage::TextureFormat;
    use leanbake::bake::{BakeOptions, Outputs, bake_file};

    let dir = tempfile::tempdir().unwrap();
    let runs = [
        (TextureFormat::Bc, Precision::F32),
        (TextureFormat::Bc, Precision::F64),
        (StorageFormat::Rgba16F.into(), Precision::F32),
        (StorageFormat::Rgba32F.into(), Precision::F64),
    ];
    for input in &inputs(dir.path()) {
        for (format, precision) in runs {
            let opts = BakeOptions {
                layout: Layout::Clean,
                format,
                precision,
                base_power: Some(64.0),
                assume_linear: true,
                ..BakeOptions::default()
            };
            let (_, raw) = lean_core::input::load(input).unwrap();
            let (normals, _) = decode_normals(&raw, &opts.decode).unwrap();
            let chain = LeanChain::from_normals(normals, opts.edge, opts.precision);
            let want = lean_core::clean::texture(&chain, format, 1.0 / 64.0).unwrap();
            for ext in ["dds", "ktx2"] {
                let out = Outputs::new(vec![dir.path().join(format!("c.{ext}"))]);
                let what = format!("{} {format:?} {precision:?} {ext}", input.display());
                let report = bake_file(input, &out, &opts).map_err(|f| f.error).unwrap();
                let got = lean_format::read_texture(out.first()).unwrap();
                assert_eq!(got.levels.len(), want.texture.levels.len(), "{what}");
                for (k, ((w, h, bytes), level)) in
                    got.levels.iter().zip(&want.texture.levels).enumerate()
                {
                    assert_eq!((*w, *h), (level.width, level.height), "{what} level {k}");
                    assert!(*bytes == level.bytes, "level {k} of {what}");
                }
                let side = lean_format::sidecar::Sidecar::read(&lean_format::sidecar::path_for(
                    out.first(),
                ))
                .unwrap();
                let offsets = (side.slope_offset, side.moment_offset);
                let expected = match format {
                    TextureFormat::Bc => (Some(want.slope_offset), Some(want.moment_offset)),
                    _ => (None, None),
                };
                assert_eq!(offsets, expected, "{what}");
                assert_eq!(
                    report.max_covariance_error,
                    Some(want.stats.max_cov_error),
                    "{what}"
                );
                assert_eq!(report.counts.psd_fixes, want.stats.psd_fixes, "{what}");
            }
        }
    }
    common::assert_no_temporaries(dir.path());
}

/// The roughness layout's two textures as a bake writes them (level 1 encoded in the pass:
/// in a DDS pair written at its place in both files during the pass, in KTX2 and EXR to a
/// scratch file until its turn) hold the texels of the textures made from a chain filtered
/// whole, as each container's reader reads them: half, 8-bit and block-compressed, in DDS,
/// KTX2 with and without zstd, and EXR (half), with the same reported error.
#[test]
fn baked_roughness_textures_equal_the_in_memory_textures_however_level_one_was_written() {
    use lean_core::layout::Layout;
    use lean_core::roughness::{BaseRoughness, textures_of_chain};
    use lean_core::storage::TextureFormat;
    use leanbake::bake::{BakeOptions, Outputs, RoughnessBase, bake_file};

    let dir = tempfile::tempdir().unwrap();
    let formats = [
        StorageFormat::Rgba16F.into(),
        StorageFormat::Rgba8Unorm.into(),
        TextureFormat::Bc,
    ];
    for input in &inputs(dir.path()) {
        for format in formats {
            let opts = BakeOptions {
                layout: Layout::Roughness,
                roughness: Some(RoughnessBase::Constant(0.3)),
                format,
                precision: Precision::F64,
                assume_linear: true,
                ..BakeOptions::default()
            };
            let (_, raw) = lean_core::input::load(input).unwrap();
            let (normals, _) = decode_normals(&raw, &opts.decode).unwrap();
            let chain = LeanChain::from_normals(normals, opts.edge, opts.precision);
            let base = BaseRoughness::Constant(0.3);
            let want = textures_of_chain(&chain, &base, format, opts.decode.y, None).unwrap();
            for (ext, zstd) in [
                ("dds", None),
                ("ktx2", None),
                ("ktx2", Some(3)),
                ("exr", None),
            ] {
                if ext == "exr" && format != StorageFormat::Rgba16F.into() {
                    continue;
                }
                let out = Outputs::pair(
                    dir.path().join(format!("n.{ext}")),
                    dir.path().join(format!("r.{ext}")),
                );
                let what = format!("{} {format:?} {ext} zstd {zstd:?}", input.display());
                let opts = BakeOptions {
                    zstd,
                    ..opts.clone()
                };
                let report = bake_file(input, &out, &opts).map_err(|f| f.error).unwrap();
                for (path, texture) in out.textures().iter().zip([&want.normal, &want.roughness]) {
                    let got = lean_format::read_texture(path).unwrap();
                    assert_eq!(got.levels.len(), texture.levels.len(), "{what}");
                    for (k, ((w, h, bytes), level)) in
                        got.levels.iter().zip(&texture.levels).enumerate()
                    {
                        assert_eq!((*w, *h), (level.width, level.height), "{what} level {k}");
                        assert!(
                            *bytes == level.bytes,
                            "{} level {k} of {what}",
                            path.display()
                        );
                    }
                }
                assert_eq!(report.max_roughness_error, Some(want.max_error), "{what}");
            }
        }
    }
    common::assert_no_temporaries(dir.path());
}
