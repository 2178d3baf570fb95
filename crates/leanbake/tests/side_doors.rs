//! Side doors into data loss: a depfile over an input or an output, a commit whose last name
//! cannot exist, a usage error that still creates folders. Each test drives the built binary
//! and checks that nothing the user had changed.

mod common;

use std::ffi::OsStr;
use std::path::Path;

use common::*;

fn os(s: &str) -> &OsStr {
    s.as_ref()
}

/// Every entry of a folder with its bytes (folders as `None`), sorted by name.
fn snapshot(dir: &Path) -> Vec<(String, Option<Vec<u8>>)> {
    let mut v: Vec<(String, Option<Vec<u8>>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            let bytes = e
                .file_type()
                .unwrap()
                .is_file()
                .then(|| std::fs::read(e.path()).unwrap());
            (e.file_name().to_string_lossy().into_owned(), bytes)
        })
        .filter(|(n, _)| !n.starts_with(leanbake::lock::LOCK_PREFIX))
        .collect();
    v.sort();
    v
}

fn grey_png(path: &Path, n: u32, value: u8) {
    image::GrayImage::from_pixel(n, n, image::Luma([value]))
        .save(path)
        .unwrap();
}

#[test]
fn a_depfile_over_any_input_or_output_is_refused_before_anything_is_made() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let input = d.join("n.png");
    std::fs::copy(shared("normal_maps/water_normals.png"), &input).unwrap();
    grey_png(&d.join("r.png"), 512, 128);
    // An earlier bake, whose outputs must survive.
    let out = leanbake(&[
        input.as_os_str(),
        os("-o"),
        d.join("a.dds").as_os_str(),
        d.join("b.dds").as_os_str(),
        os("--assume-linear"),
    ]);
    assert_eq!(out.code, 0, "{}", out.stderr);
    #[cfg(unix)]
    {
        std::fs::hard_link(&input, d.join("hard.png")).unwrap();
        std::os::unix::fs::symlink(d.join("a.dds"), d.join("soft.d")).unwrap();
    }
    std::fs::create_dir(d.join("sub")).unwrap();
    let mut cases: Vec<(&str, &[&str], &str)> = vec![
        ("n.png", &[], "its own input"),
        ("sub/../n.png", &[], "its own input"),
        ("a.dds", &[], "are one file"),
        ("b.dds", &[], "are one file"),
        ("a.dds.json", &[], "are one file"),
    ];
    #[cfg(unix)]
    {
        cases.push(("hard.png", &[], "its own input"));
        cases.push(("soft.d", &[], "are one file"));
    }
    let with_map = ["--layout", "roughness", "--roughness"];
    for (depfile, extra, expect) in
        cases
            .into_iter()
            .chain([("r.png", &with_map[..], "its own input")])
    {
        let before = snapshot(d);
        let (a, b) = (d.join("a.dds"), d.join("b.dds"));
        let mut args: Vec<&OsStr> = vec![
            input.as_os_str(),
            os("-o"),
            a.as_os_str(),
            b.as_os_str(),
            os("--assume-linear"),
        ];
        let r = d.join("r.png");
        args.extend(extra.iter().map(|s| os(s)));
        if !extra.is_empty() {
            args.push(r.as_os_str());
        }
        let dep = d.join(depfile);
        args.extend([os("--depfile"), dep.as_os_str()]);
        let out = leanbake(&args);
        assert_eq!(out.code, 2, "--depfile {depfile}: {}", out.stderr);
        assert!(
            out.stderr.contains("depfile") && out.stderr.contains(expect),
            "--depfile {depfile}: {}",
            out.stderr
        );
        assert_eq!(snapshot(d), before, "--depfile {depfile}: nothing changed");
    }
}

#[test]
fn an_output_over_the_roughness_map_is_a_usage_error() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let input = d.join("n.png");
    std::fs::copy(shared("normal_maps/water_normals.png"), &input).unwrap();
    grey_png(&d.join("r.png"), 512, 128);
    let before = snapshot(d);
    let out = leanbake(&[
        input.as_os_str(),
        os("--assume-linear"),
        os("--layout"),
        os("roughness"),
        os("--roughness"),
        d.join("r.png").as_os_str(),
        os("-o"),
        d.join("n.dds").as_os_str(),
        d.join("./r.png").as_os_str(),
    ]);
    assert_eq!(out.code, 2, "{}", out.stderr);
    assert!(out.stderr.contains("its own input"), "{}", out.stderr);
    assert_eq!(snapshot(d), before);
}

#[test]
fn a_name_that_cannot_exist_fails_before_the_first_rename() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let input = d.join("n.png");
    std::fs::copy(shared("normal_maps/water_normals.png"), &input).unwrap();
    std::fs::write(d.join("b.dds"), b"an older lean2").unwrap();
    // 251 + ".dds" = 255 bytes: the texture's name fits, its sidecar's (+ ".json") does not.
    let long = format!("{}.dds", "y".repeat(251));
    let before = snapshot(d);
    let out = leanbake(&[
        input.as_os_str(),
        os("--assume-linear"),
        os("-o"),
        d.join(&long).as_os_str(),
        d.join("b.dds").as_os_str(),
    ]);
    assert_eq!(out.code, 1, "{}", out.stderr);
    assert!(
        out.stderr.contains("error[unwritable]") && out.stderr.contains("file name"),
        "{}",
        out.stderr
    );
    assert_eq!(snapshot(d), before, "nothing replaced, nothing left");
    // The same for the depfile's name.
    let out = leanbake(&[
        input.as_os_str(),
        os("--assume-linear"),
        os("-o"),
        d.join("a.dds").as_os_str(),
        d.join("b.dds").as_os_str(),
        os("--depfile"),
        d.join("d".repeat(300)).as_os_str(),
    ]);
    assert_eq!(out.code, 1, "{}", out.stderr);
    assert_eq!(snapshot(d), before, "nothing replaced, nothing left");
}

#[test]
fn a_usage_error_creates_no_out_dir() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let input = d.join("n.png");
    std::fs::copy(shared("normal_maps/water_normals.png"), &input).unwrap();
    let out_dir = d.join("baked");
    // Two spellings of one input: their outputs collide (a usage error).
    let out = leanbake(&[
        input.as_os_str(),
        d.join("./n.png").as_os_str(),
        os("--out-dir"),
        out_dir.as_os_str(),
    ]);
    assert_eq!(out.code, 2, "{}", out.stderr);
    assert!(!out_dir.exists(), "{}", out.stderr);
    // A refused --depfile, likewise.
    let out = leanbake(&[
        input.as_os_str(),
        os("--out-dir"),
        out_dir.as_os_str(),
        os("--depfile"),
        input.as_os_str(),
    ]);
    assert_eq!(out.code, 2, "{}", out.stderr);
    assert!(!out_dir.exists(), "{}", out.stderr);
}
