//! `--layout roughness`: the normal and roughness textures a metallic-roughness engine
//! samples, baked through the command line and read back through lean-format's readers,
//! against the float64 reference of SPEC section 8 (lean-core's test support, which calls
//! nothing under test): every storage format in DDS, the float formats in EXR, odd sizes and
//! 1x1, both Y conventions, a constant base and roughness maps (grey and glTF ORM), the
//! sidecar and `verify`, and the refusals.

mod common;
mod maps;

#[path = "../../lean-core/tests/support/roughness_reference.rs"]
mod roughness_reference;

use std::ffi::OsStr;
use std::path::{Path, PathBuf};

use common::leanbake;
use glam::Vec3;
use lean_format::sidecar::Sidecar;
use maps::{normals, write_exr};
use roughness_reference::reference;

fn os(s: &str) -> &OsStr {
    OsStr::new(s)
}

/// Half of one code of the storage format, as a bound on |stored - value| for values in 0..1.
fn half_code(format: &str) -> f64 {
    match format {
        "rgba8" => 0.5 / 255.0,
        "rgba16" => 0.5 / 65535.0,
        "rgba16f" => 2f64.powi(-11), // relative to values at most 1
        _ => 1e-7,
    }
}

/// Bake `input` in the roughness layout into `dir` with `extra` flags, returning the two
/// outputs.
fn bake(dir: &Path, input: &Path, ext: &str, extra: &[&str]) -> (PathBuf, PathBuf, common::Output) {
    let (n, r) = (dir.join(format!("n.{ext}")), dir.join(format!("r.{ext}")));
    let mut args: Vec<&OsStr> = vec![input.as_os_str(), os("--layout"), os("roughness")];
    args.extend(extra.iter().map(|s| os(s)));
    args.extend([os("-o"), n.as_os_str(), r.as_os_str()]);
    let out = leanbake(&args);
    (n, r, out)
}

/// Check the two textures against the reference of `normals` (Y-up) with base `rough`.
fn check_against_reference(
    (n_path, r_path): (&Path, &Path),
    (w, h): (u32, u32),
    normals: &[Vec3],
    rough: &[f64],
    format: &str,
    y_down: bool,
) {
    let want = reference(normals, rough, w as usize, h as usize);
    let nt = lean_format::read_texture(n_path).unwrap();
    let rt = lean_format::read_texture(r_path).unwrap();
    assert_eq!((nt.channels, rt.channels), (4, 1), "{format}");
    assert_eq!(nt.levels.len(), want.len(), "{format}: a full chain");
    assert_eq!(rt.levels.len(), want.len());
    let f = nt.format;
    let cb = f.channel_bytes();
    let code = half_code(format);
    // The f64 chain's rounding through the fourth root, at the largest M of these maps
    // (slopes up to 10): far below a code of any format but rgba32f.
    let chain = roughness_reference::rounding_bound(f64::EPSILON, 200.0);
    let sign = if y_down { -1.0 } else { 1.0 };
    for (k, level) in want.iter().enumerate() {
        let (lw, lh, nb) = &nt.levels[k];
        let (_, _, rb) = &rt.levels[k];
        assert_eq!(
            (*lw, *lh),
            ((w >> k).max(1), (h >> k).max(1)),
            "{format} level {k}"
        );
        assert_eq!(nb.len(), level.len() * 4 * cb);
        assert_eq!(rb.len(), level.len() * cb);
        for (i, (n_ref, r_ref, _)) in level.iter().enumerate() {
            let r = f.channel_value(&rb[i * cb..]) as f64;
            assert!(
                (r - r_ref).abs() <= code + chain + 1e-6,
                "{format} level {k} texel {i}: roughness {r} against {r_ref}"
            );
            let t = |c: usize| f.channel_value(&nb[(i * 4 + c) * cb..]) as f64;
            let got = [2.0 * t(0) - 1.0, 2.0 * t(1) - 1.0, 2.0 * t(2) - 1.0];
            let expect = [n_ref[0], sign * n_ref[1], n_ref[2]];
            for c in 0..3 {
                assert!(
                    (got[c] - expect[c]).abs() <= 2.0 * code + 1e-6,
                    "{format} level {k} texel {i} channel {c}: {} against {}",
                    got[c],
                    expect[c]
                );
            }
            assert_eq!(t(3), 1.0, "alpha is 1");
        }
    }
}

#[test]
fn every_format_and_container_matches_the_float64_reference() {
    let dir = tempfile::tempdir().unwrap();
    for (w, h) in [(13, 6), (1, 1), (4, 9)] {
        let n = normals(w, h, (w * 31 + h) as u64);
        let input = dir.path().join(format!("in_{w}x{h}.exr"));
        write_exr(&input, w, h, &n, false);
        let base = vec![0.35; n.len()];
        for (format, ext) in [
            ("rgba8", "dds"),
            ("rgba16", "dds"),
            ("rgba16f", "dds"),
            ("rgba32f", "dds"),
            ("rgba16f", "exr"),
            ("rgba32f", "exr"),
        ] {
            let (np, rp, out) = bake(
                dir.path(),
                &input,
                ext,
                &["--base-roughness", "0.35", "--format", format],
            );
            assert_eq!(out.code, 0, "{format} {ext}: {}", out.stderr);
            check_against_reference((&np, &rp), (w, h), &n, &base, format, false);
            let v = leanbake(&[os("verify"), np.as_os_str()]);
            assert_eq!(v.code, 0, "{}", v.stderr);
            assert!(v.stderr.contains("roughness layout"), "{}", v.stderr);
            let side = Sidecar::read(&lean_format::sidecar::path_for(&np)).unwrap();
            let texels: Vec<&str> = side.textures.iter().map(|t| t.texel.as_str()).collect();
            let one = match format {
                "rgba8" => "r8",
                "rgba16" => "r16",
                "rgba16f" => "r16f",
                _ => "r32f",
            };
            assert_eq!(texels, [format, one]);
            assert_eq!(side.base_roughness, Some(0.35));
            assert!(side.max_roughness_error.unwrap() <= half_code(format) + 1e-7);
        }
    }
}

#[test]
fn a_directx_map_keeps_its_y_convention_in_the_normal_texture() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (8, 5);
    let n = normals(w, h, 7);
    let input = dir.path().join("dx.exr");
    write_exr(&input, w, h, &n, true);
    let (np, rp, out) = bake(
        dir.path(),
        &input,
        "dds",
        &["--base-roughness", "0.5", "--y-down", "--format", "rgba32f"],
    );
    assert_eq!(out.code, 0, "{}", out.stderr);
    // The reference is Y-up; the texture stores the input's -Y, as the input map did.
    check_against_reference((&np, &rp), (w, h), &n, &vec![0.5; n.len()], "rgba32f", true);
    let side = Sidecar::read(&lean_format::sidecar::path_for(&np)).unwrap();
    assert_eq!(
        lean_core::names::Named::name(side.normal_y_convention),
        "y-down"
    );
}

/// Write a 16-bit PNG: grey (one channel) or RGB with the roughness in G and other data in
/// R and B (glTF's ORM).
fn write_roughness_png(path: &Path, w: u32, h: u32, r: &[f64], orm: bool) {
    let code = |v: f64| (v * 65535.0).round() as u16;
    if orm {
        let img = image::ImageBuffer::<image::Rgb<u16>, _>::from_fn(w, h, |x, y| {
            let i = (y * w + x) as usize;
            image::Rgb([40000, code(r[i]), 9000])
        });
        img.save(path).unwrap();
    } else {
        let img = image::ImageBuffer::<image::Luma<u16>, _>::from_fn(w, h, |x, y| {
            image::Luma([code(r[(y * w + x) as usize])])
        });
        img.save(path).unwrap();
    }
}

#[test]
fn a_roughness_map_is_filtered_as_its_fourth_power() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (11, 7);
    let n = normals(w, h, 99);
    let input = dir.path().join("n.exr");
    write_exr(&input, w, h, &n, false);
    // Roughness from 0 to 1 across the map, as the PNG stores it (16-bit codes).
    let rough: Vec<f64> = (0..w * h)
        .map(|i| ((i % w) as f64 / (w - 1) as f64 * 65535.0).round() / 65535.0)
        .collect();
    for orm in [false, true] {
        let map = dir.path().join(format!("rough_{orm}.png"));
        write_roughness_png(&map, w, h, &rough, orm);
        let (np, rp, out) = bake(
            dir.path(),
            &input,
            "dds",
            &["--roughness", map.to_str().unwrap(), "--format", "rgba32f"],
        );
        assert_eq!(out.code, 0, "{}", out.stderr);
        check_against_reference((&np, &rp), (w, h), &n, &rough, "rgba32f", false);
        let side = Sidecar::read(&lean_format::sidecar::path_for(&np)).unwrap();
        let rec = side.roughness_input.expect("the map is recorded");
        assert_eq!(rec.file, map.file_name().unwrap().to_str().unwrap());
        assert_eq!(side.base_roughness, None);
    }
}

/// The roughness texture a bake writes to EXR (one channel, R) is itself a roughness map:
/// baked again as `--roughness`, its level 0 comes back bit for bit, and the result matches
/// the float64 reference of that map.
#[test]
fn the_bakers_own_one_channel_roughness_exr_is_a_roughness_map() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (w, h) = (11, 7);
    let n = normals(w, h, 5);
    let input = d.join("normals.exr");
    write_exr(&input, w, h, &n, false);
    let rough: Vec<f64> = (0..w * h)
        .map(|i| ((i % w) as f64 / (w - 1) as f64 * 65535.0).round() / 65535.0)
        .collect();
    let map = d.join("rough.png");
    write_roughness_png(&map, w, h, &rough, false);
    let first = d.join("first");
    std::fs::create_dir(&first).unwrap();
    let (_, r1, out) = bake(
        &first,
        &input,
        "exr",
        &["--roughness", map.to_str().unwrap()],
    );
    assert_eq!(out.code, 0, "{}", out.stderr);
    let (_, r2, out) = bake(d, &input, "exr", &["--roughness", r1.to_str().unwrap()]);
    assert_eq!(
        out.code, 0,
        "the one-channel EXR is refused: {}",
        out.stderr
    );
    let (t1, t2) = (
        lean_format::read_texture(&r1).unwrap(),
        lean_format::read_texture(&r2).unwrap(),
    );
    assert_eq!(t1.channels, 1);
    assert_eq!(t1.levels[0], t2.levels[0], "level 0 is the map's roughness");
    // The second bake's base is what the first stored: rgba16f roughness, exact in f16.
    let stored: Vec<f64> = t1.levels[0]
        .2
        .chunks_exact(2)
        .map(|c| half::f16::from_le_bytes([c[0], c[1]]).to_f64())
        .collect();
    let (n2, r2b, out) = bake(
        d,
        &input,
        "dds",
        &["--roughness", r1.to_str().unwrap(), "--format", "rgba32f"],
    );
    assert_eq!(out.code, 0, "{}", out.stderr);
    check_against_reference((&n2, &r2b), (w, h), &n, &stored, "rgba32f", false);
}

#[test]
fn an_orm_base_gives_an_orm_texture_with_occlusion_and_metallic_filtered() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (10, 3);
    let n = normals(w, h, 42);
    let input = dir.path().join("n.exr");
    write_exr(&input, w, h, &n, false);
    // Occlusion, roughness and metallic that differ per texel, as 16-bit codes.
    let q = |v: f64| (v * 65535.0).round() / 65535.0;
    let texel = |i: u32| {
        let (x, y) = ((i % w) as f64, (i / w) as f64);
        [q(0.2 + 0.07 * x), q(0.9 - 0.2 * y), q((x + y) % 2.0)]
    };
    let orm: Vec<[f64; 3]> = (0..w * h).map(texel).collect();
    let map = dir.path().join("orm.png");
    image::ImageBuffer::<image::Rgb<u16>, _>::from_fn(w, h, |x, y| {
        let t = orm[(y * w + x) as usize];
        image::Rgb(t.map(|v| (v * 65535.0).round() as u16))
    })
    .save(&map)
    .unwrap();
    let (np, rp, out) = bake(
        dir.path(),
        &input,
        "dds",
        &["--orm", map.to_str().unwrap(), "--format", "rgba32f"],
    );
    assert_eq!(out.code, 0, "{}", out.stderr);
    let rough: Vec<f64> = orm.iter().map(|t| t[1]).collect();
    let want = reference(&n, &rough, w as usize, h as usize);
    // Occlusion and metallic through the reference's own filter (slots 0 and 1).
    let mut level: Vec<[f64; 5]> = orm.iter().map(|t| [t[0], t[2], 0.0, 0.0, 0.0]).collect();
    let (mut lw, mut lh) = (w as usize, h as usize);
    let t = lean_format::read_texture(&rp).unwrap();
    assert_eq!(t.channels, 4, "an ORM texture");
    assert_eq!(t.levels.len(), want.len());
    for (k, want_k) in want.iter().enumerate() {
        if k > 0 {
            (level, lw, lh) = roughness_reference::filter(&level, lw, lh);
        }
        let bytes = &t.levels[k].2;
        for (i, (_, r, _)) in want_k.iter().enumerate() {
            let c = |j: usize| t.format.channel_value(&bytes[(i * 4 + j) * 4..]) as f64;
            let got = [c(0), c(1), c(2), c(3)];
            let expect = [level[i][0], *r, level[i][1], 1.0];
            for j in 0..4 {
                assert!(
                    (got[j] - expect[j]).abs() < 1e-6,
                    "level {k} texel {i} channel {j}: {} against {}",
                    got[j],
                    expect[j]
                );
            }
        }
    }
    let side = Sidecar::read(&lean_format::sidecar::path_for(&np)).unwrap();
    let roles: Vec<&str> = side.textures.iter().map(|t| t.role.as_str()).collect();
    assert_eq!(roles, ["normal", "orm"]);
    assert_eq!(side.textures[1].texel, "rgba32f");
    let v = leanbake(&[os("verify"), np.as_os_str()]);
    assert_eq!(v.code, 0, "{}", v.stderr);
    // A two-channel image is no ORM texture.
    let grey = dir.path().join("grey.png");
    write_roughness_png(&grey, w, h, &rough, false);
    let (_, _, out) = bake(
        dir.path(),
        &input,
        "dds",
        &["--orm", grey.to_str().unwrap()],
    );
    assert_eq!(out.code, 1);
    assert!(
        out.stderr.contains("bad-orm") && out.stderr.contains("grey.png"),
        "{}",
        out.stderr
    );
}

#[test]
fn bad_roughness_maps_and_flags_are_refused_naming_the_file_or_flag() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (6, 4);
    let n = normals(w, h, 3);
    let input = dir.path().join("n.exr");
    write_exr(&input, w, h, &n, false);
    let small = dir.path().join("small.png");
    write_roughness_png(&small, 3, 4, &[0.5; 12], false);
    let (np, _, out) = bake(
        dir.path(),
        &input,
        "dds",
        &["--roughness", small.to_str().unwrap()],
    );
    assert_eq!(out.code, 1, "{}", out.stderr);
    assert!(
        out.stderr.contains("error[size-mismatch]")
            && out.stderr.contains("small.png")
            && out.stderr.contains("same size"),
        "{}",
        out.stderr
    );
    assert!(!np.exists(), "nothing written");
    // A float map with NaN and values above 1.
    let nan = dir.path().join("nan.exr");
    exr::prelude::write_rgb_file(&nan, 6, 4, |x, _| {
        let v = if x == 2 { f32::NAN } else { 0.5 };
        (v, v, v)
    })
    .unwrap();
    let (_, _, out) = bake(
        dir.path(),
        &input,
        "dds",
        &["--roughness", nan.to_str().unwrap()],
    );
    assert_eq!(out.code, 1, "{}", out.stderr);
    assert!(
        out.stderr.contains("nan.exr") && out.stderr.contains("bad-roughness"),
        "{}",
        out.stderr
    );
    for (flags, says) in [
        (
            vec!["--layout", "roughness"],
            "--layout roughness needs the base roughness",
        ),
        (
            vec!["--layout", "roughness", "--base-roughness", "1.5"],
            "--base-roughness 1.5 is not",
        ),
        (
            vec!["--layout", "roughness", "--base-roughness", "NaN"],
            "--base-roughness NaN is not",
        ),
        (
            vec!["--base-roughness", "0.5"],
            "--base-roughness applies to the roughness layout only",
        ),
        (
            vec![
                "--layout",
                "roughness",
                "--base-roughness",
                "0.5",
                "--base-power",
                "64",
            ],
            "--base-power applies to the lean layout only",
        ),
        (
            vec![
                "--layout",
                "roughness",
                "--base-roughness",
                "0.5",
                "--scale",
                "2",
                "--format",
                "rgba8",
            ],
            "--scale applies to the lean layout only",
        ),
    ] {
        let mut args: Vec<&OsStr> = vec![input.as_os_str()];
        args.extend(flags.iter().map(|s| os(s)));
        let (a, b) = (dir.path().join("a.dds"), dir.path().join("b.dds"));
        args.extend([os("-o"), a.as_os_str(), b.as_os_str()]);
        let out = leanbake(&args);
        assert_eq!(out.code, 2, "{flags:?}: {}", out.stderr);
        assert!(out.stderr.contains(says), "{flags:?}: {}", out.stderr);
        assert!(!a.exists());
    }
    common::assert_no_temporaries(dir.path());
}

#[test]
fn verify_finds_a_torn_or_changed_roughness_bake_and_skip_unchanged_skips() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (9, 9);
    let input = dir.path().join("n.exr");
    write_exr(&input, w, h, &normals(w, h, 5), false);
    let (np, rp, out) = bake(dir.path(), &input, "dds", &["--base-roughness", "0.2"]);
    assert_eq!(out.code, 0, "{}", out.stderr);
    // Skipped when nothing changed; baked again when the base changes.
    let (_, _, again) = bake(
        dir.path(),
        &input,
        "dds",
        &["--base-roughness", "0.2", "--skip-unchanged"],
    );
    assert!(again.stderr.contains("skipped"), "{}", again.stderr);
    let other = dir.path().join("other");
    std::fs::create_dir(&other).unwrap();
    let (_, rp2, out) = bake(&other, &input, "dds", &["--base-roughness", "0.6"]);
    assert_eq!(out.code, 0, "{}", out.stderr);
    // The roughness texture of another bake under this bake's name: torn.
    let saved = std::fs::read(&rp).unwrap();
    std::fs::copy(&rp2, &rp).unwrap();
    let v = leanbake(&[os("verify"), np.as_os_str()]);
    assert_eq!(v.code, 1);
    assert!(
        v.stderr.contains("torn") && v.stderr.contains("r.dds"),
        "{}",
        v.stderr
    );
    // One changed byte of its own roughness texture: corrupt.
    let mut bytes = saved;
    let last = bytes.len() - 1;
    bytes[last] ^= 1;
    std::fs::write(&rp, &bytes).unwrap();
    let v = leanbake(&[os("verify"), np.as_os_str()]);
    assert_eq!(v.code, 1);
    assert!(v.stderr.contains("corrupt"), "{}", v.stderr);
    // The runtime's pair reader refuses a roughness bake by name.
    let e = lean_format::pair::read(&np).unwrap_err();
    assert_eq!(e.code(), "not-a-pair", "{e}");
}

#[test]
fn batch_names_the_outputs_by_role_and_the_depfile_names_the_roughness_map() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("rock.exr");
    write_exr(&input, 4, 4, &normals(4, 4, 1), false);
    let map = dir.path().join("rock_r.png");
    write_roughness_png(&map, 4, 4, &[0.5; 16], false);
    let out_dir = dir.path().join("baked");
    let dep = dir.path().join("rock.d");
    let out = leanbake(&[
        input.as_os_str(),
        os("--layout"),
        os("roughness"),
        os("--roughness"),
        map.as_os_str(),
        os("--out-dir"),
        out_dir.as_os_str(),
        os("--depfile"),
        dep.as_os_str(),
    ]);
    assert_eq!(out.code, 0, "{}", out.stderr);
    assert!(out_dir.join("rock.normal.dds").exists());
    assert!(out_dir.join("rock.roughness.dds").exists());
    assert!(out_dir.join("rock.normal.dds.json").exists());
    let text = std::fs::read_to_string(&dep).unwrap();
    assert!(
        text.contains("rock_r.png") && text.contains("rock.exr"),
        "{text}"
    );
}
