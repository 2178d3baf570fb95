//! The readers of a bake against hostile files: FIFOs, endless devices and huge files where
//! a texture or sidecar belongs are refused within a second, naming the file; a sidecar
//! edited after its bake is refused whichever field was edited; `leanbake info` describes
//! files from their headers and says whether their bake is whole.

mod common;

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use common::*;

fn os(s: &str) -> &OsStr {
    s.as_ref()
}

/// A fresh pair bake in `d`: (lean1, lean2).
fn pair(d: &Path, extra: &[&str]) -> (PathBuf, PathBuf) {
    let (l1, l2) = (d.join("l1.dds"), d.join("l2.dds"));
    let input = shared("normal_maps/water_normals.png");
    let mut args = vec![
        input.as_os_str(),
        os("-o"),
        l1.as_os_str(),
        l2.as_os_str(),
        os("--assume-linear"),
    ];
    args.extend(extra.iter().map(|a| os(a)));
    let out = leanbake(&args);
    assert_eq!(out.code, 0, "{}", out.stderr);
    (l1, l2)
}

/// `leanbake verify FILE`, which must answer within a second.
fn verify_quickly(first: &Path) -> Output {
    let start = Instant::now();
    let out = leanbake(&[os("verify"), first.as_os_str()]);
    assert!(
        start.elapsed() < Duration::from_secs(1),
        "verify took {:?}: {}",
        start.elapsed(),
        out.stderr
    );
    out
}

/// A sidecar (or any JSON file) as a JSON value, to edit.
fn read_json(path: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

fn write_json(path: &Path, value: &serde_json::Value) {
    std::fs::write(path, serde_json::to_vec_pretty(value).unwrap()).unwrap();
}

#[cfg(unix)]
#[test]
fn a_fifo_or_device_in_place_of_any_file_of_a_bake_is_refused_without_waiting() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (l1, l2) = pair(d, &[]);
    let side = d.join("l1.dds.json");
    for victim in [&side, &l1, &l2] {
        let keep = d.join("keep");
        std::fs::rename(victim, &keep).unwrap();
        for (what, make) in [
            ("fifo", &make_fifo as &dyn Fn(&Path)),
            ("/dev/zero", &|p: &Path| {
                std::os::unix::fs::symlink("/dev/zero", p).unwrap()
            }),
        ] {
            make(victim);
            let out = verify_quickly(&l1);
            assert_eq!(
                out.code,
                1,
                "{what} at {}: {}",
                victim.display(),
                out.stderr
            );
            let name = victim.file_name().unwrap().to_string_lossy();
            assert!(
                out.stderr.contains(&*name) && out.stderr.contains("not a regular file"),
                "{what} at {}: {}",
                victim.display(),
                out.stderr
            );
            std::fs::remove_file(victim).unwrap();
        }
        std::fs::rename(&keep, victim).unwrap();
    }
    assert_eq!(verify_quickly(&l1).code, 0);
}

/// `--skip-unchanged` reads the outputs' sidecar and headers before deciding: a FIFO there
/// neither hangs it nor is taken for a bake. Nor is it replaced: a destination that is not
/// a regular file is refused (`unwritable`), and the textures stay as they were.
#[cfg(unix)]
#[test]
fn skip_unchanged_does_not_wait_on_a_fifo_where_the_sidecar_was() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (l1, l2) = pair(d, &[]);
    let side = d.join("l1.dds.json");
    std::fs::remove_file(&side).unwrap();
    make_fifo(&side);
    let input = shared("normal_maps/water_normals.png");
    let before = (std::fs::read(&l1).unwrap(), std::fs::read(&l2).unwrap());
    let start = Instant::now();
    let out = leanbake(&[
        input.as_os_str(),
        os("-o"),
        l1.as_os_str(),
        l2.as_os_str(),
        os("--assume-linear"),
        os("--skip-unchanged"),
    ]);
    assert!(
        start.elapsed() < Duration::from_secs(5),
        "{:?}",
        start.elapsed()
    );
    assert_eq!(out.code, 1, "{}", out.stderr);
    assert!(
        out.stderr.contains("unwritable") && out.stderr.contains("l1.dds.json"),
        "{}",
        out.stderr
    );
    assert_eq!(
        (std::fs::read(&l1).unwrap(), std::fs::read(&l2).unwrap()),
        before
    );
}

#[cfg(unix)]
fn make_fifo(p: &Path) {
    let c = std::ffi::CString::new(p.as_os_str().as_encoded_bytes()).unwrap();
    // SAFETY: a valid NUL-terminated path.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
}

#[test]
fn huge_files_in_place_of_a_sidecar_or_texture_are_refused_without_reading_them() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (l1, l2) = pair(d, &[]);
    let side = d.join("l1.dds.json");
    // A 3 GB sidecar (sparse: no disk is spent), over the 1 MiB ceiling.
    let original = std::fs::read(&side).unwrap();
    std::fs::OpenOptions::new()
        .append(true)
        .open(&side)
        .unwrap()
        .set_len(3 << 30)
        .unwrap();
    let out = verify_quickly(&l1);
    assert_eq!(out.code, 1, "{}", out.stderr);
    assert!(
        out.stderr.contains("bad-sidecar") && out.stderr.contains("l1.dds.json"),
        "{}",
        out.stderr
    );
    std::fs::write(&side, &original).unwrap();
    // A texture grown to 3 GB: its length is checked before a byte is hashed or read.
    for texture in [&l1, &l2] {
        let bytes = std::fs::read(texture).unwrap();
        let f = std::fs::OpenOptions::new()
            .append(true)
            .open(texture)
            .unwrap();
        f.set_len(3 << 30).unwrap();
        let out = verify_quickly(&l1);
        assert_eq!(out.code, 1, "{}", out.stderr);
        let name = texture.file_name().unwrap().to_string_lossy();
        assert!(
            out.stderr.contains("corrupt") && out.stderr.contains(&*name),
            "{}",
            out.stderr
        );
        let start = Instant::now();
        let e = lean_format::read_texture(texture).unwrap_err();
        assert!(start.elapsed() < Duration::from_secs(1));
        assert_eq!(e.code(), "corrupt", "{e}");
        std::fs::write(texture, &bytes).unwrap();
    }
    assert_eq!(verify_quickly(&l1).code, 0);
}

/// Every field a reader unpacks with is sealed: changing any of them, even to a value the
/// reader would take, makes the sidecar `corrupt` for verify and for every reader.
#[test]
fn a_sidecar_edited_in_any_field_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (l1, _) = pair(d, &["--base-power", "64"]);
    let rough = d.join("r.dds");
    let input = shared("normal_maps/water_normals.png");
    let out = leanbake(&[
        input.as_os_str(),
        os("-o"),
        rough.as_os_str(),
        d.join("r2.dds").as_os_str(),
        os("--layout"),
        os("roughness"),
        os("--base-roughness"),
        os("0.5"),
        os("--assume-linear"),
    ]);
    assert_eq!(out.code, 0, "{}", out.stderr);
    let edits: [(&Path, &str, serde_json::Value); 14] = [
        (&l1, "scale", 2.5.into()),
        (&l1, "width", 256.into()),
        (&l1, "height", 256.into()),
        (&l1, "levels", 3.into()),
        (&l1, "wrap", "clamp".into()),
        (&l1, "format", "rgba32f".into()),
        (&l1, "input_y_convention", "y-down".into()),
        (&l1, "base_variance_baked", 0.5.into()),
        (&l1, "z_min", 0.5.into()),
        (&l1, "base_power_baked", 32.into()),
        (&l1, "textures/1/file", "r2.dds".into()),
        (&rough, "base_roughness", 0.9.into()),
        (&rough, "wrap", "clamp".into()),
        (&rough, "normal_y_convention", "y-down".into()),
    ];
    for (first, field, value) in edits {
        let side_path = lean_format::sidecar::path_for(first);
        let original = std::fs::read(&side_path).unwrap();
        let mut side = read_json(&side_path);
        let slot = side
            .pointer_mut(&format!("/{field}"))
            .unwrap_or_else(|| panic!("{field} is not in the sidecar"));
        assert_ne!(*slot, value, "{field}: not an edit");
        *slot = value.clone();
        write_json(&side_path, &side);
        let out = verify_quickly(first);
        assert_eq!(out.code, 1, "{field} = {value}: {}", out.stderr);
        assert!(
            out.stderr.contains("error[corrupt]") && out.stderr.contains("edited"),
            "{field} = {value}: {}",
            out.stderr
        );
        let e = lean_format::outputs::read(first).unwrap_err();
        assert_eq!(e.code(), "corrupt", "{field} = {value}: {e}");
        std::fs::write(&side_path, &original).unwrap();
        assert_eq!(verify_quickly(first).code, 0);
    }
    // The seal itself removed: an_unsealed_sidecar_of_the_version_before_seals_still_verifies.
}

/// Sidecars written before seals (generator `leanbake 0.1.0`) carry none and still verify;
/// the same sidecar claiming a sealing generator without a seal is refused.
#[test]
fn an_unsealed_sidecar_of_the_version_before_seals_still_verifies() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (l1, _) = pair(d, &[]);
    let side_path = lean_format::sidecar::path_for(&l1);
    let mut side = read_json(&side_path);
    side.as_object_mut()
        .unwrap()
        .remove("seal")
        .expect("a seal");
    let generator = side["generator"].clone();
    side["generator"] = lean_format::sidecar::UNSEALED_GENERATOR.into();
    write_json(&side_path, &side);
    let out = verify_quickly(&l1);
    assert_eq!(out.code, 0, "{}", out.stderr);
    // The same sidecar from a generator that seals (this one) is an edited one.
    side["generator"] = generator;
    write_json(&side_path, &side);
    let out = verify_quickly(&l1);
    assert!(
        out.code == 1 && out.stderr.contains("no seal"),
        "{}",
        out.stderr
    );
}

#[test]
fn info_describes_each_file_and_whether_its_bake_is_whole() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (l1, l2) = pair(d, &[]);
    let k1 = d.join("k1.ktx2");
    let input = shared("normal_maps/water_normals.png");
    let out = leanbake(&[
        input.as_os_str(),
        os("-o"),
        k1.as_os_str(),
        d.join("k2.ktx2").as_os_str(),
        os("--layout"),
        os("roughness"),
        os("--base-roughness"),
        os("0.5"),
        os("--format"),
        os("bc"),
        os("--zstd"),
        os("3"),
        os("--assume-linear"),
    ]);
    assert_eq!(out.code, 0, "{}", out.stderr);
    let out = leanbake(&[
        os("info"),
        l1.as_os_str(),
        l2.as_os_str(),
        k1.as_os_str(),
        d.join("k2.ktx2").as_os_str(),
        os("--json"),
    ]);
    assert_eq!(out.code, 0, "{}", out.stderr);
    let report: serde_json::Value = serde_json::from_str(&out.stdout).unwrap();
    let files = report["files"].as_array().unwrap();
    // The facts, against the files' own readers and the sidecar.
    let side = read_json(&d.join("l1.dds.json"));
    let bake_id = side["bake_id"].as_str().unwrap();
    for (entry, role) in files[..2].iter().zip(["lean1", "lean2"]) {
        let i = &entry["info"];
        assert_eq!(i["container"], "dds");
        assert_eq!(i["texel"], "rgba16f");
        assert_eq!(
            (i["width"].as_u64(), i["height"].as_u64()),
            (Some(512), Some(512))
        );
        assert_eq!(i["levels"], 10);
        assert_eq!(i["full_chain"], true);
        assert_eq!(i["bake_id"], bake_id);
        assert_eq!(i["role"], role);
        assert_eq!(i["layout"], "lean");
        assert_eq!(i["bake"], "ok");
    }
    let kvd = lean_format::ktx2::metadata(&std::fs::read(&k1).unwrap()).unwrap();
    let role = kvd.iter().find(|(k, _)| k == "leanbake.role").unwrap();
    let k = &files[2]["info"];
    assert_eq!(k["container"], "ktx2");
    assert_eq!(k["compression"], "zstd");
    assert_eq!(k["layout"], "roughness");
    assert_eq!(k["role"].as_str().unwrap().as_bytes(), &role.1[..]);
    assert_eq!(k["bake"], "ok");
    assert_eq!(files[3]["info"]["texel"], "bc4");
    // Text: one line a file.
    let text = leanbake(&[os("info"), l2.as_os_str()]);
    assert_eq!(text.code, 0);
    assert_eq!(text.stdout.lines().count(), 1, "{}", text.stdout);
    assert!(
        text.stdout.contains("lean2 of a lean bake") && text.stdout.contains(": ok"),
        "{}",
        text.stdout
    );
    // A torn bake: described, but exit 1 and the reason.
    let bytes = std::fs::read(&l2).unwrap();
    let mut other = bytes.clone();
    let last = other.len() - 1;
    other[last] ^= 1;
    std::fs::write(&l2, &other).unwrap();
    let out = leanbake(&[os("info"), l2.as_os_str()]);
    assert_eq!(out.code, 1);
    assert!(
        out.stdout.contains("changed after its bake"),
        "{}",
        out.stdout
    );
    std::fs::write(&l2, &bytes).unwrap();
    // Not a texture, and a truncated one: refused with the reason and the file.
    let junk = d.join("junk.dds");
    std::fs::write(&junk, b"hello").unwrap();
    let cut = d.join("cut.dds");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let out = leanbake(&[os("info"), junk.as_os_str(), cut.as_os_str()]);
    assert_eq!(out.code, 1);
    assert!(
        out.stderr.contains("junk.dds") && out.stderr.contains("unsupported-format"),
        "{}",
        out.stderr
    );
    assert!(
        out.stderr.contains("cut.dds") && out.stderr.contains("error[corrupt]"),
        "{}",
        out.stderr
    );
}
