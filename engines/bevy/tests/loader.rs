//! Bevy's own image loader (`bevy_image`, features `dds`, `ktx2`, `zstd_rust`) as a client of
//! every output docs/FORMATS.md offers engines: each layout, texel format and container
//! leanbake writes, loaded with `Image::from_buffer` as Bevy's asset loader loads a file. Each
//! must come out with the wgpu format an engine samples it as, the baked size, every MIP
//! level, and level for level the bytes leanbake wrote (read back by `lean-format`, whose own
//! tests check it against independent parsers).
//!
//! The baker is the workspace's binary: `LEANBAKE`, or `../../target/{debug,release}/leanbake`
//! (`cargo build -p leanbake` first). Without it the test skips loudly, and fails under CI.

use std::path::{Path, PathBuf};
use std::process::Command;

use bevy_image::{CompressedImageFormats, Image, ImageSampler, ImageType};
use wgpu_types::{TextureFormat, TextureViewDimension};

const ROOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");

fn leanbake() -> Option<PathBuf> {
    let found = std::env::var_os("LEANBAKE").map(PathBuf::from).or_else(|| {
        ["debug", "release"]
            .iter()
            .map(|p| Path::new(ROOT).join("target").join(p).join("leanbake"))
            .find(|p| p.is_file())
    });
    if found.is_none() {
        let why = "no leanbake binary (set LEANBAKE or run `cargo build -p leanbake`)";
        if std::env::var_os("CI").is_some() {
            panic!("{why}");
        }
        eprintln!("\n*** SKIPPED: {why} ***\n");
    }
    found
}

/// One bake: its outputs (file names in `dir`) and the flags after `-o`.
struct Case {
    outputs: &'static [&'static str],
    flags: &'static [&'static str],
    /// The wgpu format Bevy must give each output.
    formats: &'static [TextureFormat],
}

const CASES: &[Case] = &[
    // The LEAN pair, for shaders that evaluate the lobe (this project's, docs/SHADERS.md).
    Case {
        outputs: &["p.lean1.dds", "p.lean2.dds"],
        flags: &[],
        formats: &[TextureFormat::Rgba16Float, TextureFormat::Rgba16Float],
    },
    Case {
        outputs: &["p32.lean1.ktx2", "p32.lean2.ktx2"],
        flags: &["--format", "rgba32f", "--zstd", "3"],
        formats: &[TextureFormat::Rgba32Float, TextureFormat::Rgba32Float],
    },
    Case {
        outputs: &["p16.lean1.dds", "p16.lean2.ktx2"],
        flags: &["--format", "rgba16"],
        formats: &[TextureFormat::Rgba16Unorm, TextureFormat::Rgba16Unorm],
    },
    Case {
        outputs: &["p8.lean1.ktx2", "p8.lean2.ktx2"],
        flags: &["--format", "rgba8"],
        formats: &[TextureFormat::Rgba8Unorm, TextureFormat::Rgba8Unorm],
    },
    // The roughness layout: what StandardMaterial takes (normal_map_texture and
    // metallic_roughness_texture), in every format and both containers.
    Case {
        outputs: &["r.normal.dds", "r.roughness.dds"],
        flags: &["--layout", "roughness", "--base-roughness", "0.4"],
        formats: &[TextureFormat::Rgba16Float, TextureFormat::R16Float],
    },
    Case {
        outputs: &["r32.normal.ktx2", "r32.roughness.ktx2"],
        flags: &[
            "--layout",
            "roughness",
            "--base-roughness",
            "0.4",
            "--format",
            "rgba32f",
        ],
        formats: &[TextureFormat::Rgba32Float, TextureFormat::R32Float],
    },
    Case {
        outputs: &["r16.normal.dds", "r16.roughness.ktx2"],
        flags: &[
            "--layout",
            "roughness",
            "--base-roughness",
            "0.4",
            "--format",
            "rgba16",
        ],
        formats: &[TextureFormat::Rgba16Unorm, TextureFormat::R16Unorm],
    },
    Case {
        outputs: &["r8.normal.ktx2", "r8.orm.dds"],
        flags: &["--layout", "roughness", "--orm", "@", "--format", "rgba8"],
        formats: &[TextureFormat::Rgba8Unorm, TextureFormat::Rgba8Unorm],
    },
    Case {
        outputs: &["bc.normal.dds", "bc.roughness.dds"],
        flags: &[
            "--layout",
            "roughness",
            "--base-roughness",
            "0.4",
            "--format",
            "bc",
        ],
        formats: &[TextureFormat::Bc5RgUnorm, TextureFormat::Bc4RUnorm],
    },
    Case {
        outputs: &["bco.normal.ktx2", "bco.orm.ktx2"],
        flags: &[
            "--layout",
            "roughness",
            "--orm",
            "@",
            "--format",
            "bc",
            "--zstd",
            "5",
        ],
        formats: &[TextureFormat::Bc5RgUnorm, TextureFormat::Bc7RgbaUnorm],
    },
    // CLEAN's one texture, for shaders that evaluate its lobe.
    Case {
        outputs: &["c.clean.dds"],
        flags: &["--layout", "clean"],
        formats: &[TextureFormat::Rgba16Float],
    },
    Case {
        outputs: &["cbc.clean.ktx2"],
        flags: &["--layout", "clean", "--format", "bc", "--zstd", "3"],
        formats: &[TextureFormat::Bc6hRgbUfloat],
    },
    Case {
        outputs: &["cbc.clean.dds"],
        flags: &["--layout", "clean", "--format", "bc"],
        formats: &[TextureFormat::Bc6hRgbUfloat],
    },
];

/// Bake the shipped 512x512 water normal map (an odd-free size would hide nothing: the
/// 2x2 and 1x1 levels of BC textures are partial blocks) for `case` into `dir`.
fn bake(bin: &Path, dir: &Path, case: &Case) -> Vec<PathBuf> {
    let input = Path::new(ROOT).join("examples/assets/water_normals.png");
    let outputs: Vec<PathBuf> = case.outputs.iter().map(|o| dir.join(o)).collect();
    // The map is its own ORM texture where a case asks for one: any image of its size is.
    let flags: Vec<&std::ffi::OsStr> = case
        .flags
        .iter()
        .map(|f| match *f {
            "@" => input.as_os_str(),
            f => f.as_ref(),
        })
        .collect();
    let out = Command::new(bin)
        .arg(&input)
        .arg("-o")
        .args(&outputs)
        .args(&flags)
        .args(["-q", "--assume-linear"])
        .output()
        .expect("leanbake runs");
    assert!(
        out.status.success(),
        "leanbake {:?}: {}",
        case.flags,
        String::from_utf8_lossy(&out.stderr)
    );
    outputs
}

/// The file as Bevy's asset loader reads it (by extension, BC supported, linear).
fn bevy_load(path: &Path) -> Image {
    let bytes = std::fs::read(path).unwrap();
    let ext = path.extension().unwrap().to_str().unwrap();
    Image::from_buffer(
        &bytes,
        ImageType::Extension(ext),
        CompressedImageFormats::BC,
        false,
        ImageSampler::Default,
        Default::default(),
    )
    .unwrap_or_else(|e| panic!("Bevy refuses {}: {e}", path.display()))
}

#[test]
fn bevy_loads_every_output_with_its_format_size_levels_and_bytes() {
    let Some(bin) = leanbake() else { return };
    let dir = tempfile::tempdir().unwrap();
    let mut checked = 0;
    for case in CASES {
        for (path, &format) in bake(&bin, dir.path(), case).iter().zip(case.formats) {
            let image = bevy_load(path);
            let ours = lean_format::read_texture(path).unwrap();
            let d = &image.texture_descriptor;
            let what = path.file_name().unwrap().to_string_lossy();
            assert_eq!(d.format, format, "{what}: the format Bevy assigns");
            let (w, h, _) = &ours.levels[0];
            assert_eq!((d.size.width, d.size.height), (*w, *h), "{what}: size");
            assert_eq!(d.size.depth_or_array_layers, 1, "{what}: one layer");
            assert_eq!(
                d.mip_level_count as usize,
                ours.levels.len(),
                "{what}: every MIP level"
            );
            if let Some(view) = &image.texture_view_descriptor {
                assert_eq!(view.dimension, Some(TextureViewDimension::D2), "{what}");
            }
            // One layer: Bevy's data is the levels in order, largest first, whichever
            // order its loader names.
            let want: Vec<u8> = ours.levels.iter().flat_map(|l| l.2.clone()).collect();
            let got = image.data.as_ref().expect("the texels are loaded");
            assert_eq!(got.len(), want.len(), "{what}: bytes of all levels");
            assert!(*got == want, "{what}: the bytes leanbake wrote");
            checked += 1;
        }
    }
    assert_eq!(
        checked,
        CASES.iter().map(|c| c.outputs.len()).sum::<usize>()
    );
}

/// EXR is not an engine output for Bevy: its `exr` feature decodes through the `image`
/// crate, which reads level 0 alone. This is the gap docs/FORMATS.md states; if a Bevy
/// release reads the chain, this test says so.
#[test]
fn bevy_reads_only_level_0_of_an_exr() {
    let Some(bin) = leanbake() else { return };
    let dir = tempfile::tempdir().unwrap();
    let case = Case {
        outputs: &["e.normal.exr", "e.roughness.exr"],
        flags: &["--layout", "roughness", "--base-roughness", "0.4"],
        formats: &[],
    };
    let paths = bake(&bin, dir.path(), &case);
    let ours = lean_format::read_texture(&paths[0]).unwrap();
    assert!(ours.levels.len() > 1, "leanbake wrote the chain");
    let image = bevy_load(&paths[0]);
    let d = &image.texture_descriptor;
    let (w, h, _) = &ours.levels[0];
    assert_eq!((d.size.width, d.size.height), (*w, *h));
    assert_eq!(
        d.mip_level_count, 1,
        "Bevy now reads EXR MIP levels: update FORMATS.md"
    );
}

/// `leanbake gltf`'s textures (UASTC in KTX2 through `KHR_texture_basisu`) as Bevy loads
/// them: transcoded (feature `basis-universal`) to BC7 where BC is supported, every MIP level
/// the bake wrote kept, and level 0, decoded by bcdec, within UASTC's error of the PNG
/// fallback the asset carries beside it (which Bevy's `png` feature reads).
#[test]
fn bevy_transcodes_a_gltf_bake_s_uastc_textures_with_every_level() {
    let Some(bin) = leanbake() else { return };
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(
        Path::new(ROOT).join("examples/assets/water_normals.png"),
        dir.path().join("water.png"),
    )
    .unwrap();
    let asset = serde_json::json!({
        "asset": {"version": "2.0"},
        "images": [{"uri": "water.png"}],
        "textures": [{"source": 0}],
        "materials": [{"name": "water", "normalTexture": {"index": 0},
                       "pbrMetallicRoughness": {"roughnessFactor": 0.3}}]
    });
    let gltf = dir.path().join("water.gltf");
    std::fs::write(&gltf, asset.to_string()).unwrap();
    let out = dir.path().join("baked");
    let run = Command::new(&bin)
        .args(["gltf", "-q", "--zstd", "3", "--out-dir"])
        .arg(&out)
        .arg(&gltf)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let baked: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("water.gltf")).unwrap()).unwrap();
    let m = &baked["materials"][0];
    for slot in [
        &m["normalTexture"],
        &m["pbrMetallicRoughness"]["metallicRoughnessTexture"],
    ] {
        let t = &baked["textures"][slot["index"].as_u64().unwrap() as usize];
        let uri = |i: &serde_json::Value| {
            let image = &baked["images"][i.as_u64().unwrap() as usize];
            out.join(image["uri"].as_str().unwrap())
        };
        let ktx2 = uri(&t["extensions"]["KHR_texture_basisu"]["source"]);
        let image = bevy_load(&ktx2);
        let what = ktx2.file_name().unwrap().to_string_lossy().into_owned();
        let fallback = bevy_load(&uri(&t["source"]));
        let size = fallback.texture_descriptor.size;
        let (w, h) = (size.width as usize, size.height as usize);
        let levels = w.max(h).ilog2() + 1;
        let d = &image.texture_descriptor;
        assert_eq!(d.format, TextureFormat::Bc7RgbaUnorm, "{what}");
        assert_eq!(
            (d.size.width, d.size.height),
            (size.width, size.height),
            "{what}"
        );
        assert_eq!(
            d.mip_level_count, levels,
            "{what}: every level of the chain"
        );
        let data = image.data.as_ref().unwrap();
        let blocks = |k: u32| ((w >> k).max(1).div_ceil(4)) * ((h >> k).max(1).div_ceil(4));
        let total: usize = (0..levels).map(blocks).sum();
        assert_eq!(data.len(), total * 16, "{what}: BC7 blocks of every level");
        let png = fallback.data.as_ref().unwrap();
        let texel = png.len() / (w * h);
        let mut texels = [0u8; 64];
        let (mut sum, mut max) = (0u64, 0u8);
        let across = w.div_ceil(4);
        for (b, block) in data[..blocks(0) * 16].chunks(16).enumerate() {
            bcdec_rs::bc7(block, &mut texels, 16);
            let (x0, y0) = ((b % across) * 4, (b / across) * 4);
            for (i, t) in texels.chunks(4).enumerate() {
                let at = ((y0 + i / 4) * w + x0 + i % 4) * texel;
                for c in 0..3 {
                    let d = t[c].abs_diff(png[at + c]);
                    sum += d as u64;
                    max = max.max(d);
                }
            }
        }
        let mean = sum as f64 / (w * h * 3) as f64;
        // The water map is busy at its finest level: 24 and 1.53 on the normal texture when
        // measured, UASTC and its transcode to BC7 together.
        assert!(
            max <= 32 && mean <= 2.0,
            "{what}: level 0 off the PNG by {max} (mean {mean:.2})"
        );
    }
}
