//! The baker's outputs as readers nobody here wrote see them (pip packages, which `.ci/run`
//! installs into `target/python`): Pillow opens every uncompressed DDS and must read rgba8
//! texel for texel, and the other texel types (Pillow 13 knows no 16-bit, float or R8 DXGI
//! format) exactly or not at all: never as zeros; OpenEXR's binding reads every EXR
//! compression.

mod common;

use std::ffi::OsStr;
use std::path::{Path, PathBuf};

use common::*;

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

#[test]
fn pillow_reads_rgba8_dds_texel_for_texel_and_never_zeros() {
    let Some(python) = python_with(
        "PIL",
        "Pillow",
        "python3 -m pip install --target target/python Pillow==13.0.0",
    ) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let input = shared("normal_maps/water_normals.png");
    let mut files = Vec::new();
    for format in ["rgba8", "rgba16", "rgba16f", "rgba32f"] {
        let (a, b) = (
            d.join(format!("{format}.1.dds")),
            d.join(format!("{format}.2.dds")),
        );
        let out = leanbake(&[
            input.as_os_str(),
            OsStr::new("--format"),
            OsStr::new(format),
            OsStr::new("-o"),
            a.as_os_str(),
            b.as_os_str(),
        ]);
        assert_eq!(out.code, 0, "{}", out.stderr);
        files.push((format, a));
        files.push((format, b));
    }
    // The roughness layout's one-channel texture too.
    let (n, r) = (d.join("n.dds"), d.join("r.dds"));
    let out = leanbake(&[
        input.as_os_str(),
        OsStr::new("--layout"),
        OsStr::new("roughness"),
        OsStr::new("--base-roughness"),
        OsStr::new("0.3"),
        OsStr::new("--format"),
        OsStr::new("rgba8"),
        OsStr::new("-o"),
        n.as_os_str(),
        r.as_os_str(),
    ]);
    assert_eq!(out.code, 0, "{}", out.stderr);
    files.push(("rgba8", n));
    files.push(("r8", r));
    let paths: Vec<PathBuf> = files.iter().map(|(_, p)| p.clone()).collect();
    let seen = python_json("pillow_read.py", &python, &paths);
    let mut read_exactly = 0;
    for ((format, path), got) in files.iter().zip(&seen) {
        let ours = lean_format::read_texture(path).unwrap();
        let (w, h, level0) = &ours.levels[0];
        if let Some(e) = got.get("error") {
            assert!(
                !format.starts_with("rgba8"),
                "Pillow refuses {}: {e}",
                path.display()
            );
            eprintln!("Pillow refuses {format} ({}): {e}", path.display());
            continue;
        }
        assert_eq!(got["size"], serde_json::json!([w, h]), "{}", path.display());
        let data = got["data"].as_str().unwrap();
        assert!(
            data.chars().any(|c| c != '0'),
            "Pillow read {} as zeros",
            path.display()
        );
        assert_eq!(
            data,
            hex(level0),
            "Pillow reads {} ({format}, mode {}) as other texels",
            path.display(),
            got["mode"]
        );
        read_exactly += 1;
    }
    assert!(read_exactly >= 3, "the rgba8 textures at least");
}

/// A python with OpenEXR's binding (skipped loudly without it, failed under CI).
fn openexr_python() -> Option<PathBuf> {
    python_with(
        "OpenEXR, numpy",
        "the OpenEXR python module",
        "python3 -m pip install --target target/python OpenEXR==3.5.5 numpy==2.4.6",
    )
}

/// The roughness layout's two EXR textures (four channels and one) and the clean layout's,
/// written as they are made, read in OpenEXR with level 0 texel for texel the DDS bake's, and
/// every level equal to the DDS bake's in the exr crate's reader.
#[test]
fn openexr_reads_the_other_layouts_exr_textures() {
    let Some(python) = openexr_python() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let input = shared("normal_maps/water_normals.png");
    let rough = ["--layout", "roughness", "--base-roughness", "0.4"];
    let (dds, exr) = (
        [d.join("n.dds"), d.join("r.dds")],
        [d.join("n.exr"), d.join("r.exr")],
    );
    bake_ok(&input, &dds, &rough);
    bake_ok(&input, &exr, &rough);
    let (cdds, cexr) = ([d.join("c.dds")], [d.join("c.exr")]);
    bake_ok(&input, &cdds, &["--layout", "clean"]);
    bake_ok(&input, &cexr, &["--layout", "clean"]);
    // (DDS, EXR, bytes a texel)
    let cases = [
        (&dds[0], &exr[0], 8),
        (&dds[1], &exr[1], 2),
        (&cdds[0], &cexr[0], 8),
    ];
    let files: Vec<PathBuf> = cases.iter().map(|c| c.1.clone()).collect();
    let read = python_json("openexr_read.py", &python, &files);
    assert_eq!(read.len(), cases.len());
    for (r, (dds, exr, texel)) in read.iter().zip(cases) {
        let what = exr.display().to_string();
        assert_openexr_read(r, "ZIP_COMPRESSION", (dds, exr, texel), &what);
    }
}

/// What OpenEXR made of `exr` (`r`, from openexr_read.py) is a 512^2 file in `compression`
/// whose level 0 is, texel for texel, the DDS bake's (its bytes after the 148-byte header,
/// `texel` bytes a texel); the exr crate reads every level equal to the DDS's.
fn assert_openexr_read(
    r: &serde_json::Value,
    compression: &str,
    (dds, exr, texel): (&Path, &Path, usize),
    what: &str,
) {
    assert!(r["error"].is_null(), "{what}: {}", r["error"]);
    assert_eq!(
        r["compression"],
        format!("Compression.{compression}"),
        "{what}"
    );
    assert_eq!(r["size"], serde_json::json!([512, 512]), "{what}");
    let bytes = std::fs::read(dds).unwrap();
    let level0 = &bytes[148..148 + 512 * 512 * texel];
    assert_eq!(
        r["sha256"].as_str(),
        Some(leanbake::bake::input_hash(level0).as_str()),
        "{what}: level 0"
    );
    let (want, got) = (
        lean_format::read_texture(dds).unwrap(),
        lean_format::read_texture(exr).unwrap(),
    );
    assert_eq!(want.levels, got.levels, "{what}: every level");
}

/// Every `--exr-compression` reads in OpenEXR itself (its python binding) as the
/// compression asked for, with level 0 texel for texel the DDS pair's (its bytes after the
/// 148-byte header, read without any code of ours); the exr crate reads every level equal
/// to the DDS's. The default is ZIP, and naming it keeps the bake id; another changes it.
#[test]
fn openexr_reads_every_exr_compression_texel_for_texel() {
    let Some(python) = openexr_python() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let input = shared("normal_maps/water_normals.png");
    let bake_id = |path: &Path| {
        lean_format::read_bake_id(path)
            .unwrap()
            .expect("a bake id")
            .to_hex()
    };
    for format in ["rgba16f", "rgba32f"] {
        let dds = [
            d.join(format!("{format}.1.dds")),
            d.join(format!("{format}.2.dds")),
        ];
        bake_ok(&input, &dds, &["--format", format]);
        let default = [
            d.join(format!("{format}.1.exr")),
            d.join(format!("{format}.2.exr")),
        ];
        bake_ok(&input, &default, &["--format", format]);
        let texel = if format == "rgba16f" { 8 } else { 16 };
        let mut files = Vec::new();
        let mut cases = Vec::new();
        for (name, openexr) in [
            ("zip", "ZIP_COMPRESSION"),
            ("piz", "PIZ_COMPRESSION"),
            ("rle", "RLE_COMPRESSION"),
            ("none", "NO_COMPRESSION"),
        ] {
            let exr = [
                d.join(format!("{format}.{name}.1.exr")),
                d.join(format!("{format}.{name}.2.exr")),
            ];
            bake_ok(
                &input,
                &exr,
                &["--format", format, "--exr-compression", name],
            );
            let same_id = bake_id(&exr[0]) == bake_id(&default[0]);
            assert_eq!(same_id, name == "zip", "{format} {name}: the bake id");
            for (e, dds) in exr.iter().zip(&dds) {
                files.push(e.clone());
                cases.push((name, openexr, dds.clone(), e.clone()));
            }
        }
        let read = python_json("openexr_read.py", &python, &files);
        assert_eq!(read.len(), cases.len());
        for (r, (name, openexr, dds, exr)) in read.iter().zip(&cases) {
            let what = format!("{format} --exr-compression {name}: {}", exr.display());
            assert_openexr_read(r, openexr, (dds, exr, texel), &what);
        }
    }
    // Asked of a bake with no EXR output, it is refused as a usage error.
    let (a, b) = (d.join("x.1.dds"), d.join("x.2.dds"));
    let out = leanbake(&[
        input.as_os_str(),
        OsStr::new("--exr-compression"),
        OsStr::new("piz"),
        OsStr::new("-o"),
        a.as_os_str(),
        b.as_os_str(),
    ]);
    assert_eq!(out.code, 2, "{}", out.stderr);
    assert!(out.stderr.contains("--exr-compression"), "{}", out.stderr);
    assert!(!a.exists() && !b.exists());
}
