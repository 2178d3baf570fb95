//! End-to-end tests of the `leanbake` binary on real files from `../shared/data`.

mod common;

use std::ffi::OsStr;
use std::path::Path;

use common::*;
use lean_core::storage::StorageFormat;
use lean_format::read_texture;
use lean_format::sidecar::Sidecar;

#[test]
fn bakes_a_real_map_to_a_dds_pair_with_full_chains_and_sidecar() {
    let dir = tempfile::tempdir().unwrap();
    let input = shared("normal_maps/water_normals.png");
    let (l1, l2) = (dir.path().join("lean1.dds"), dir.path().join("lean2.dds"));
    let out = leanbake(&[
        input.as_os_str(),
        "-o".as_ref(),
        l1.as_os_str(),
        l2.as_os_str(),
    ]);
    assert_eq!(out.code, 0, "{}", out.stderr);
    let t1 = read_texture(&l1).unwrap();
    let t2 = read_texture(&l2).unwrap();
    assert_eq!(t1.format, StorageFormat::Rgba16F);
    assert_eq!(t1.levels.len(), 10, "512 -> 1 is 10 levels");
    for (k, (w, h, bytes)) in t1.levels.iter().enumerate() {
        assert_eq!((*w, *h), (512 >> k, 512 >> k));
        assert_eq!(bytes.len(), (*w * *h * 8) as usize);
    }
    let side = Sidecar::read(&l1.with_file_name("lean1.dds.json")).unwrap();
    assert_eq!((side.width, side.height, side.levels), (512, 512, 10));
    assert_eq!(side.storage_format(), Some(StorageFormat::Rgba16F));
    // The names as written (FORMATS.md's spelling, read without the project's types).
    let raw: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(l1.with_file_name("lean1.dds.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(
        (&raw["format"], &raw["wrap"], &raw["input_y_convention"]),
        (&"rgba16f".into(), &"wrap".into(), &"y-up".into())
    );
    let files: Vec<(&str, &str)> = side
        .textures
        .iter()
        .map(|t| (t.role.as_str(), t.file.as_str()))
        .collect();
    assert_eq!(files, [("lean1", "lean1.dds"), ("lean2", "lean2.dds")]);
    assert_eq!(
        (&raw["sidecar_version"], &raw["layout"]),
        (&2.into(), &"lean".into())
    );
    assert_eq!(side.input.sha256.len(), 64);
    assert!(side.base_variance_baked.is_none());
    // Level 0 against an independent decode of the PNG (image crate + the definitions).
    let png = image::open(&input).unwrap().to_rgb8();
    let level0 = StorageFormat::Rgba16F.decode_level(1.0, &t1.levels[0].2, &t2.levels[0].2);
    for (i, px) in png.pixels().enumerate().step_by(997) {
        let n = [0, 1, 2].map(|c| px[c] as f64 / 255.0 * 2.0 - 1.0);
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        let (bx, by) = (n[0] / n[2], n[1] / n[2]);
        let got = level0[i];
        let tol = |v: f64| 2e-3 * v.abs().max(1.0);
        assert!(
            (got.n[2] as f64 - n[2] / len).abs() < tol(1.0),
            "n.z at {i}"
        );
        assert!(
            (got.b[0] as f64 - bx).abs() < tol(bx) && (got.b[1] as f64 - by).abs() < tol(by),
            "B at {i}"
        );
        assert!(
            (got.m_xx as f64 - bx * bx).abs() < tol(bx * bx),
            "M.xx at {i}"
        );
    }
}

#[test]
fn exr_output_holds_the_same_levels_as_dds() {
    let dir = tempfile::tempdir().unwrap();
    let input = shared("pairs/stone_godot_rock/texture_rock_normal.png"); // palette, 1024x666 NPOT
    let p = |n: &str| dir.path().join(n);
    for (a, b) in [("a.dds", "b.dds"), ("a.exr", "b.exr")] {
        let out = leanbake(&[
            input.as_os_str(),
            "-o".as_ref(),
            p(a).as_os_str(),
            p(b).as_os_str(),
        ]);
        assert_eq!(out.code, 0, "{}", out.stderr);
    }
    for (d, e) in [("a.dds", "a.exr"), ("b.dds", "b.exr")] {
        let (dds, exr) = (read_texture(&p(d)).unwrap(), read_texture(&p(e)).unwrap());
        assert_eq!(dds.levels.len(), 11);
        assert_eq!(dds.levels[1].0, 512);
        assert_eq!(dds.levels[1].1, 333);
        assert_eq!(dds.levels.last().unwrap().0, 1);
        assert_eq!(dds, exr, "{d} vs {e}");
    }
}

#[test]
fn sixteen_bit_input_keeps_its_precision() {
    let dir = tempfile::tempdir().unwrap();
    let input = shared("normal_maps/ninja_normal_16bit.png");
    let (l1, l2) = (dir.path().join("n1.dds"), dir.path().join("n2.dds"));
    let out = leanbake(&[
        input.as_os_str(),
        "--format".as_ref(),
        "rgba32f".as_ref(),
        "-o".as_ref(),
        l1.as_os_str(),
        l2.as_os_str(),
    ]);
    assert_eq!(out.code, 0, "{}", out.stderr);
    let t1 = read_texture(&l1).unwrap();
    let t2 = read_texture(&l2).unwrap();
    let png = image::open(&input).unwrap().to_rgb16();
    let level0 = StorageFormat::Rgba32F.decode_level(1.0, &t1.levels[0].2, &t2.levels[0].2);
    // Compare slopes where the map is a real normal (not padding) to a 16-bit exact decode.
    let mut checked = 0;
    for (i, px) in png.pixels().enumerate().step_by(101) {
        let n = [0, 1, 2].map(|c| px[c] as f64 / 65535.0 * 2.0 - 1.0);
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        if (len - 1.0).abs() > 0.01 || n[2] < 0.2 {
            continue;
        }
        let bx = n[0] / n[2];
        assert!(
            (level0[i].b[0] as f64 - bx).abs() < 1e-5 * bx.abs().max(1.0),
            "texel {i}"
        );
        checked += 1;
    }
    assert!(checked > 500);
}

#[test]
fn batch_writes_named_pairs_and_reports_a_bad_file_without_stopping() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("broken.png");
    let good = std::fs::read(shared("normal_maps/r_normal_map.png")).unwrap();
    std::fs::write(&bad, &good[..good.len() / 3]).unwrap(); // truncated
    let out_dir = dir.path().join("baked");
    let inputs = [
        shared("normal_maps/water_normals.png"),
        shared("normal_maps/scifi_1_normal.png"),
        bad.clone(),
    ];
    let mut args: Vec<&std::ffi::OsStr> = inputs.iter().map(|p| p.as_os_str()).collect();
    args.extend([
        "--out-dir".as_ref(),
        out_dir.as_os_str(),
        "--assume-linear".as_ref(),
    ]);
    let out = leanbake(&args);
    assert_eq!(out.code, 1, "one file failed: {}", out.stderr);
    for stem in ["water_normals", "scifi_1_normal"] {
        for t in ["lean1", "lean2"] {
            assert!(
                out_dir.join(format!("{stem}.{t}.dds")).is_file(),
                "{stem}.{t}"
            );
        }
        assert!(out_dir.join(format!("{stem}.lean1.dds.json")).is_file());
    }
    assert!(!out_dir.join("broken.lean1.dds").exists());
    assert!(out.stderr.contains("broken.png"), "{}", out.stderr);
    assert_no_temporaries(&out_dir);
}

#[test]
fn bad_inputs_fail_with_the_file_named_and_leave_previous_outputs_intact() {
    let dir = tempfile::tempdir().unwrap();
    let (l1, l2) = (dir.path().join("l1.dds"), dir.path().join("l2.dds"));
    // A good bake first.
    let good = shared("normal_maps/water_normals.png");
    assert_eq!(
        leanbake(&[
            good.as_os_str(),
            "-o".as_ref(),
            l1.as_os_str(),
            l2.as_os_str()
        ])
        .code,
        0
    );
    let before = (std::fs::read(&l1).unwrap(), std::fs::read(&l2).unwrap());

    let empty = dir.path().join("empty.png");
    std::fs::write(&empty, b"").unwrap();
    let text = dir.path().join("notes.png");
    std::fs::write(&text, b"this is not an image at all").unwrap();
    let truncated = dir.path().join("cut.png");
    let bytes = std::fs::read(&good).unwrap();
    std::fs::write(&truncated, &bytes[..bytes.len() / 2]).unwrap();
    let bmp = dir.path().join("pic.gif");
    std::fs::write(&bmp, b"GIF89a\x01\x00\x01\x00\x00\x00\x00;").unwrap();
    let missing = dir.path().join("missing.png");
    let grey = shared("height_and_validation/gray.png");
    // A small EXR whose header declares a 24 x 67,108,864 layer (what fuzzing found: the
    // exr crate allocates what the header says). It must be refused before any allocation.
    let hostile = dir.path().join("hostile.exr");
    exr::prelude::write_rgb_file(&hostile, 24, 16, |_, _| (0.0f32, 0.0, 1.0)).unwrap();
    let mut bytes = std::fs::read(&hostile).unwrap();
    let at = bytes
        .windows(17)
        .position(|w| w == b"dataWindow\0box2i\0")
        .expect("a data window");
    // box2i after its size field: xMin, yMin, xMax, yMax; move yMax to 2^26 - 1.
    let y_max = at + 17 + 4 + 12;
    bytes[y_max..y_max + 4].copy_from_slice(&((1i32 << 26) - 1).to_le_bytes());
    std::fs::write(&hostile, &bytes).unwrap();
    let cases: Vec<(&Path, &str)> = vec![
        (&empty, "empty"),
        (&text, "signature"),
        (&truncated, "cut short"),
        // The format as users spell it, not the image crate's `Gif`.
        (&bmp, "GIF is not a normal-map format"),
        (&missing, "no such file"),
        (dir.path(), "directory"),
        (&grey, "constant grey"),
        (&hostile, "too-large"),
    ];
    for (input, expect) in cases {
        let out = leanbake(&[
            input.as_os_str(),
            "-o".as_ref(),
            l1.as_os_str(),
            l2.as_os_str(),
            "--assume-linear".as_ref(),
        ]);
        assert_eq!(out.code, 1, "{}: {}", input.display(), out.stderr);
        let name = input.file_name().unwrap().to_string_lossy();
        assert!(
            out.stderr.contains(&*name),
            "error names {name}: {}",
            out.stderr
        );
        assert!(
            out.stderr.contains(expect),
            "{name}: expected '{expect}' in {}",
            out.stderr
        );
        assert!(out.stderr.starts_with("error["), "{}", out.stderr);
        assert_eq!(
            (std::fs::read(&l1).unwrap(), std::fs::read(&l2).unwrap()),
            before,
            "{name} touched the outputs"
        );
    }
    assert_no_temporaries(dir.path());
}

#[test]
fn usage_errors_exit_2() {
    let input = shared("normal_maps/water_normals.png");
    for args in [
        vec![input.as_os_str()],
        vec![
            input.as_os_str(),
            "--format".as_ref(),
            "bc7".as_ref(),
            "-o".as_ref(),
            "a.dds".as_ref(),
            "b.dds".as_ref(),
        ],
        vec![
            input.as_os_str(),
            "-o".as_ref(),
            "a.png".as_ref(),
            "b.png".as_ref(),
        ],
        vec![
            input.as_os_str(),
            "--format".as_ref(),
            "rgba8".as_ref(),
            "-o".as_ref(),
            "a.exr".as_ref(),
            "b.exr".as_ref(),
        ],
        vec![
            input.as_os_str(),
            "--scale".as_ref(),
            "2".as_ref(),
            "-o".as_ref(),
            "a.dds".as_ref(),
            "b.dds".as_ref(),
        ],
    ] {
        let out = leanbake(&args);
        assert_eq!(out.code, 2, "{args:?}: {}", out.stderr);
    }
}

/// Every path a bake can take gives the same bytes on 1, 2 or 3 threads: the pair's
/// early writer (rgba8 DDS), its zstd KTX2 and EXR writers (chunks compressed on the pool),
/// zstd's own workers on the levels of 4 MiB and more (the roughness layout's rgba8 and
/// BC7 levels here), and the BC6H encoder's bands.
#[test]
fn output_bytes_do_not_depend_on_the_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let input = shared("normal_maps/NormalTangentTest_Normal.png");
    let rough = ["--layout", "roughness", "--base-roughness", "0.4"];
    let configs: [(&[&str], &[&str]); 7] = [
        (&["--format", "rgba8"], &["dds", "dds"]),
        (&["--zstd", "3"], &["ktx2", "ktx2"]),
        (&[], &["exr", "exr"]),
        (
            &[&rough[..], &["--format", "rgba8", "--zstd", "3"]].concat(),
            &["ktx2", "ktx2"],
        ),
        (
            &[&rough[..], &["--format", "bc", "--zstd", "3"]].concat(),
            &["ktx2", "ktx2"],
        ),
        (&["--layout", "clean", "--format", "bc"], &["dds"]),
        (&["--layout", "clean"], &["exr"]),
    ];
    for (args, exts) in configs {
        let mut results = Vec::new();
        for threads in ["1", "2", "3"] {
            let outs: Vec<_> = (0..exts.len())
                .map(|i| dir.path().join(format!("t{threads}-{i}.{}", exts[i])))
                .collect();
            let mut cmd: Vec<&OsStr> = vec![input.as_os_str(), "--threads".as_ref()];
            cmd.push(threads.as_ref());
            cmd.extend(args.iter().map(OsStr::new));
            cmd.push("-o".as_ref());
            cmd.extend(outs.iter().map(|p| p.as_os_str()));
            let out = leanbake(&cmd);
            assert_eq!(out.code, 0, "{args:?}: {}", out.stderr);
            let bytes: Vec<Vec<u8>> = outs.iter().map(|p| std::fs::read(p).unwrap()).collect();
            results.push(bytes);
        }
        assert!(
            results.windows(2).all(|w| w[0] == w[1]),
            "{args:?}: the bytes depend on the thread count"
        );
    }
}

#[test]
fn json_report_lists_sizes_format_scale_counts_and_findings() {
    let dir = tempfile::tempdir().unwrap();
    let input = shared("normal_maps/r_normal_map_reversed_y.png");
    let (l1, l2) = (dir.path().join("a.dds"), dir.path().join("b.dds"));
    let out = leanbake(&[
        input.as_os_str(),
        "--json".as_ref(),
        "--format".as_ref(),
        "rgba8".as_ref(),
        "--assume-linear".as_ref(),
        "-o".as_ref(),
        l1.as_os_str(),
        l2.as_os_str(),
    ]);
    assert_eq!(out.code, 0, "{}", out.stderr);
    let v: serde_json::Value = serde_json::from_str(&out.stdout).expect("stdout is JSON");
    assert_eq!(v["ok"], 1);
    let f = &v["files"][0];
    let r = &f["report"];
    assert_eq!(r["width"], 256);
    assert_eq!(r["levels"], 9);
    assert_eq!(r["format"], "rgba8");
    assert!(r["scale"].as_f64().unwrap() > 0.0);
    assert!(r["max_supported_power"].as_f64().unwrap() > 1.0);
    assert!(r["counts"]["clamped"].is_u64());
    assert!(r["timings"]["total_ms"].as_f64().unwrap() > 0.0);
    let codes: Vec<&str> = f["findings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x["code"].as_str().unwrap())
        .collect();
    assert!(codes.contains(&"y-convention"), "{codes:?}");
}

/// A map whose second moments overflow rgba16f is refused only once its largest slope is
/// known, after level 0 was already packed and written to the staged files (the pass over
/// level 0 writes it as it decodes): the error must still name the file and the reason, and the
/// previous outputs must survive with no temporary left.
#[test]
fn moments_beyond_half_are_refused_after_level_zero_was_written_and_nothing_is_lost() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("graze.png");
    // Every other texel points below the horizon (z code 127): clamped to z_min = 0.001, its
    // slope is ~1000 and M ~ 1e6, beyond half's 65504.
    image::RgbImage::from_fn(64, 48, |x, y| {
        image::Rgb(if (x + y) % 2 == 1 {
            [255, 128, 127]
        } else {
            [128, 128, 255]
        })
    })
    .save(&input)
    .unwrap();
    let (l1, l2) = (dir.path().join("l1.dds"), dir.path().join("l2.dds"));
    std::fs::write(&l1, b"previous lean1").unwrap();
    std::fs::write(&l2, b"previous lean2").unwrap();
    let args = |extra: &[&str]| {
        let mut v = vec![
            input.as_os_str(),
            "-o".as_ref(),
            l1.as_os_str(),
            l2.as_os_str(),
            "--z-min".as_ref(),
            "0.001".as_ref(),
        ];
        v.extend(extra.iter().map(std::ffi::OsStr::new));
        leanbake(&v)
    };
    let out = args(&[]);
    assert_eq!(out.code, 1, "{}", out.stderr);
    assert!(out.stderr.contains("graze.png"), "{}", out.stderr);
    assert!(out.stderr.contains("beyond rgba16f"), "{}", out.stderr);
    assert_eq!(std::fs::read(&l1).unwrap(), b"previous lean1");
    assert_eq!(std::fs::read(&l2).unwrap(), b"previous lean2");
    assert_no_temporaries(dir.path());
    // The same map at a scale below its slopes in rgba16 (also packed early) is refused too.
    let out = args(&["--format", "rgba16", "--scale", "2"]);
    assert_eq!(out.code, 1, "{}", out.stderr);
    assert!(
        out.stderr.contains("below the largest slope"),
        "{}",
        out.stderr
    );
    assert_eq!(std::fs::read(&l1).unwrap(), b"previous lean1");
    assert_no_temporaries(dir.path());
    // rgba32f holds it.
    assert_eq!(args(&["--format", "rgba32f"]).code, 0);
    assert_ne!(std::fs::read(&l1).unwrap(), b"previous lean1");
}

/// Each option enum has one spelling (`lean_core::names`): the flag takes it (and `repeat`,
/// the old spelling of `--wrap wrap`), the sidecar writes it, and a sidecar with a name
/// outside the table is refused instead of being read as a default.
#[test]
fn option_names_are_one_table_from_flag_to_sidecar() {
    let dir = tempfile::tempdir().unwrap();
    let input = shared("normal_maps/water_normals.png");
    let (l1, l2) = (dir.path().join("a.dds"), dir.path().join("b.dds"));
    let side = l1.with_file_name("a.dds.json");
    let bake = |extra: &[&str]| {
        let mut v: Vec<&std::ffi::OsStr> = vec![
            input.as_os_str(),
            "-o".as_ref(),
            l1.as_os_str(),
            l2.as_os_str(),
            "-q".as_ref(),
            "--assume-linear".as_ref(),
        ];
        v.extend(extra.iter().map(std::ffi::OsStr::new));
        leanbake(&v)
    };
    let field = |name: &str| {
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&side).unwrap()).unwrap();
        v[name].as_str().unwrap().to_string()
    };
    for (flag, want) in [("repeat", "wrap"), ("wrap", "wrap"), ("clamp", "clamp")] {
        let out = bake(&["--wrap", flag]);
        assert_eq!(out.code, 0, "{}", out.stderr);
        assert_eq!(field("wrap"), want, "--wrap {flag}");
    }
    for (format, want) in [
        ("rgba8", "rgba8"),
        ("rgba16", "rgba16"),
        ("rgba32f", "rgba32f"),
    ] {
        assert_eq!(bake(&["--format", format]).code, 0);
        assert_eq!(field("format"), want);
    }
    let out = bake(&["--format", "rgba9"]);
    assert_eq!(out.code, 2);
    assert!(
        out.stderr.contains("rgba16f, rgba32f, rgba16, rgba8"),
        "{}",
        out.stderr
    );
    // An edge mode no table holds: refused as a bad sidecar (it used to read as wrap).
    let text = std::fs::read_to_string(&side)
        .unwrap()
        .replace("\"wrap\": \"clamp\"", "\"wrap\": \"mirror\"")
        .replace("\"wrap\": \"wrap\"", "\"wrap\": \"mirror\"");
    std::fs::write(&side, text).unwrap();
    let out = leanbake(&["verify".as_ref(), l1.as_os_str()]);
    assert_eq!(out.code, 1, "{}", out.stderr);
    assert!(
        out.stderr.contains("bad-sidecar") && out.stderr.contains("unknown edge mode 'mirror'"),
        "{}",
        out.stderr
    );
}
