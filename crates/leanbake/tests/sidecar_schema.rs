//! The sidecar's schema across versions: bakes written by the leanbake of schema 1
//! (`tests/fixtures/schema1`, made by that release from `bumps.png` with the commands in
//! its README) still verify, read and count as up to date; a bake today writes the very
//! same textures with the sidecar in schema 2; sidecars that do not make one bake of their
//! layout are refused, naming the file.

mod common;

use std::ffi::OsStr;
use std::path::{Path, PathBuf};

use common::*;
use lean_core::layout::Layout;
use lean_format::sidecar::{SIDECAR_VERSION, Sidecar, path_for, seal};

const FIXTURES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/schema1");

/// The fixture's bakes: the options and the outputs each was made with.
const BAKES: [(&[&str], &[&str]); 3] = [
    (&[], &["pair1.dds", "pair2.dds"]),
    (
        &["--layout", "roughness", "--base-roughness", "0.4"],
        &["rough_n.dds", "rough_r.dds"],
    ),
    (&["--layout", "clean"], &["clean.dds"]),
];

/// The fixtures copied into a fresh folder (tests must not touch the repository's files).
fn fixtures() -> tempfile::TempDir {
    let d = tempfile::tempdir().unwrap();
    for e in std::fs::read_dir(FIXTURES).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), d.path().join(e.file_name())).unwrap();
    }
    d
}

fn paths(d: &Path, names: &[&str]) -> Vec<PathBuf> {
    names.iter().map(|n| d.join(n)).collect()
}

#[test]
fn schema_1_bakes_verify_and_read_as_their_layout() {
    let d = fixtures();
    let firsts: Vec<PathBuf> = BAKES.iter().map(|(_, o)| d.path().join(o[0])).collect();
    let mut args = vec![OsStr::new("verify")];
    args.extend(firsts.iter().map(|p| p.as_os_str()));
    let out = leanbake(&args);
    assert_eq!(out.code, 0, "{}{}", out.stdout, out.stderr);

    for ((_, names), layout) in BAKES.iter().zip(Layout::ALL) {
        let bake = lean_format::outputs::read(&d.path().join(names[0])).unwrap();
        assert_eq!(bake.sidecar.sidecar_version, 1);
        assert_eq!(bake.sidecar.layout, layout);
        let files: Vec<&str> = bake
            .sidecar
            .textures
            .iter()
            .map(|t| t.file.as_str())
            .collect();
        assert_eq!(files, *names);
        assert_eq!(bake.sidecar.textures.len(), bake.textures.len());
        assert!(bake.textures.iter().all(|t| t.levels.len() == 5));
    }
    let pair = lean_format::pair::read(&d.path().join("pair1.dds")).unwrap();
    assert_eq!(pair.sidecar.scale, Some(1.0));
    assert_eq!(
        pair.sidecar.texture("lean2").map(|t| t.texel.as_str()),
        Some("rgba16f")
    );
}

#[test]
fn a_bake_today_writes_schema_1_s_textures_with_a_schema_2_sidecar() {
    let old = fixtures();
    let new = tempfile::tempdir().unwrap();
    let input = new.path().join("bumps.png");
    std::fs::copy(old.path().join("bumps.png"), &input).unwrap();
    for (flags, names) in BAKES {
        bake_ok(&input, &paths(new.path(), names), flags);
        for name in names {
            assert_eq!(
                std::fs::read(new.path().join(name)).unwrap(),
                std::fs::read(old.path().join(name)).unwrap(),
                "{name}: the texture bytes (and bake id) are the schema-1 release's"
            );
        }
        let now = Sidecar::read(&path_for(&new.path().join(names[0]))).unwrap();
        let then = Sidecar::read(&path_for(&old.path().join(names[0]))).unwrap();
        assert_eq!(now.sidecar_version, SIDECAR_VERSION);
        // The same bake in both schemas: only the version and the seal over it differ.
        let same = Sidecar {
            sidecar_version: now.sidecar_version,
            seal: now.seal.clone(),
            ..then
        };
        assert_eq!(now, same, "{names:?}");
    }
}

#[test]
fn skip_unchanged_counts_a_schema_1_bake_as_up_to_date() {
    let d = fixtures();
    let input = d.path().join("bumps.png");
    for (flags, names) in BAKES {
        let outs = paths(d.path(), names);
        let before: Vec<Vec<u8>> = outs.iter().map(|p| std::fs::read(p).unwrap()).collect();
        let side_before = std::fs::read(path_for(&outs[0])).unwrap();
        let mut args: Vec<&OsStr> = vec![input.as_os_str(), OsStr::new("--skip-unchanged")];
        args.extend(flags.iter().map(OsStr::new));
        args.push(OsStr::new("-o"));
        args.extend(outs.iter().map(|p| p.as_os_str()));
        let out = leanbake(&args);
        assert_eq!(out.code, 0, "{}", out.stderr);
        assert!(out.stderr.contains("skipped"), "{names:?}: {}", out.stderr);
        let after: Vec<Vec<u8>> = outs.iter().map(|p| std::fs::read(p).unwrap()).collect();
        assert_eq!(before, after);
        assert_eq!(side_before, std::fs::read(path_for(&outs[0])).unwrap());
    }
}

/// `side` rewritten by `edit` and resealed, as a tool that rewrites sidecars would: what is
/// tested is the reader's check of the fields, not the seal.
fn resealed(side: &Path, edit: impl FnOnce(&mut serde_json::Value)) {
    let mut fields: serde_json::Value =
        serde_json::from_slice(&std::fs::read(side).unwrap()).unwrap();
    edit(&mut fields);
    fields.as_object_mut().unwrap().remove("seal");
    fields["seal"] = seal(&fields).into();
    std::fs::write(side, serde_json::to_vec_pretty(&fields).unwrap()).unwrap();
}

#[test]
fn sidecars_that_are_not_one_bake_of_their_layout_are_refused() {
    type Edit = fn(&mut serde_json::Value);
    let cases: [(&str, &str, Edit, &str); 6] = [
        (
            "pair",
            "a newer schema",
            |f| f["sidecar_version"] = 3.into(),
            "schema 3",
        ),
        (
            "pair",
            "no scale",
            |f| {
                f.as_object_mut().unwrap().remove("scale");
            },
            "without scale",
        ),
        (
            "pair",
            "roles swapped",
            |f| {
                f["textures"].as_array_mut().unwrap().swap(0, 1);
                f["textures"][0]["file"] = "p1.dds".into();
            },
            "lean1, lean2",
        ),
        (
            "pair",
            "block-compressed",
            |f| f["format"] = "bc".into(),
            "uncompressed",
        ),
        (
            "rough",
            "a file in another folder",
            |f| f["textures"][1]["file"] = "../r.dds".into(),
            "not a plain file name",
        ),
        (
            "rough",
            "no textures",
            |f| f["textures"] = serde_json::json!([]),
            "lists none",
        ),
    ];
    for (bake, what, edit, says) in cases {
        let d = tempfile::tempdir().unwrap();
        let input = d.path().join("n.png");
        std::fs::copy(Path::new(FIXTURES).join("bumps.png"), &input).unwrap();
        let (flags, outs): (&[&str], _) = match bake {
            "pair" => (&[], paths(d.path(), &["p1.dds", "p2.dds"])),
            _ => (
                &["--layout", "roughness", "--base-roughness", "0.4"],
                paths(d.path(), &["n.dds", "r.dds"]),
            ),
        };
        bake_ok(&input, &outs, flags);
        let side = path_for(&outs[0]);
        resealed(&side, edit);
        let e = Sidecar::read(&side).unwrap_err();
        assert_eq!(e.code(), "bad-sidecar", "{what}: {e}");
        let message = e.to_string();
        assert!(message.contains(says), "{what}: {message}");
        assert!(
            message.contains("p1.dds.json") || message.contains("n.dds.json"),
            "{message}"
        );
        // `verify` says the same, exit 1.
        let out = leanbake(&[OsStr::new("verify"), outs[0].as_os_str()]);
        assert_eq!(out.code, 1, "{what}: {}", out.stderr);
    }
}

#[test]
fn a_schema_1_sidecar_may_not_claim_the_pair_s_layout() {
    let d = fixtures();
    let side = d.path().join("rough_n.dds.json");
    resealed(&side, |f| f["layout"] = "lean".into());
    let e = Sidecar::read(&side).unwrap_err();
    assert_eq!(e.code(), "bad-sidecar", "{e}");
    assert!(e.to_string().contains("schema-1"), "{e}");
}
