//! Outputs: never over an input or each other, never half replaced, verified as one bake's, temporaries cleaned.

use std::path::Path;

use crate::MEASURING;
use crate::common::*;
use crate::helpers::*;

#[test]
fn an_output_that_is_an_input_or_another_output_is_refused_before_anything_is_made() {
    let _shared = MEASURING.read().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let input = d.join("n.png");
    std::fs::copy(shared("normal_maps/water_normals.png"), &input).unwrap();
    let original = std::fs::read(&input).unwrap();
    std::fs::create_dir(d.join("sub")).unwrap();
    #[cfg(unix)]
    std::fs::hard_link(&input, d.join("hard.dds")).unwrap();
    let spelled = |s: &str| d.join(s);
    let mut cases = vec![
        (spelled("n.png"), spelled("n2.dds"), "its own input"),
        (spelled("a.dds"), spelled("./a.dds"), "are one file"),
        (spelled("a.dds"), spelled("sub/../a.dds"), "are one file"),
        // lean2 where lean1's sidecar goes.
        (spelled("a.dds"), spelled("a.dds.json"), "are one file"),
    ];
    #[cfg(unix)]
    cases.push((spelled("hard.dds"), spelled("b.dds"), "its own input"));
    for (l1, l2, expect) in cases {
        let before = entries(d);
        let out = bake(&input, &l1, &l2, &[]);
        assert_eq!(
            out.code,
            2,
            "{} {}: {}",
            l1.display(),
            l2.display(),
            out.stderr
        );
        assert!(out.stderr.contains(expect), "{}", out.stderr);
        assert_eq!(entries(d), before, "nothing is created");
        assert_eq!(
            std::fs::read(&input).unwrap(),
            original,
            "the input is intact"
        );
    }
    // The same refusal in watch mode, at once.
    let out = leanbake(&[
        os("--watch"),
        input.as_os_str(),
        os("-o"),
        input.as_os_str(),
        d.join("x.dds").as_os_str(),
    ]);
    assert_eq!(out.code, 2, "{}", out.stderr);
    // Batch: two spellings of one input bake to one output set.
    let out = leanbake(&[
        input.as_os_str(),
        d.join("sub/../n.png").as_os_str(),
        os("--out-dir"),
        d.join("baked").as_os_str(),
    ]);
    assert_eq!(out.code, 2, "{}", out.stderr);
}

#[test]
fn a_destination_that_cannot_be_replaced_fails_before_any_rename() {
    let _shared = MEASURING.read().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (l1, l2) = (d.join("a.dds"), d.join("b.dds"));
    let water = shared("normal_maps/water_normals.png");
    assert_eq!(bake(&water, &l1, &l2, &[]).code, 0);
    let before = std::fs::read(&l1).unwrap();
    // lean2's name is now a folder, then the sidecar's.
    for blocker in [d.join("c.dds"), d.join("a.dds.json")] {
        let l2 = if blocker.ends_with("c.dds") {
            blocker.clone()
        } else {
            l2.clone()
        };
        std::fs::remove_file(&blocker).ok();
        std::fs::create_dir(&blocker).unwrap();
        let out = bake(&shared("normal_maps/scifi_1_normal.png"), &l1, &l2, &[]);
        assert_eq!(out.code, 1, "{}", out.stderr);
        assert!(out.stderr.contains("folder"), "{}", out.stderr);
        assert_eq!(std::fs::read(&l1).unwrap(), before, "lean1 untouched");
        std::fs::remove_dir(&blocker).unwrap();
        assert_no_temporaries(d);
    }
    // lean2 in a folder that does not exist: that folder is named, and nothing is created
    // (no lock file either).
    let missing = d.join("no-such-folder");
    let listed = entries(d);
    let out = bake(&water, &l1, &missing.join("b.dds"), &[]);
    assert_eq!(out.code, 1, "{}", out.stderr);
    assert!(
        out.stderr.contains(&format!(
            "{}: the output folder does not exist",
            missing.display()
        )),
        "{}",
        out.stderr
    );
    assert_eq!(std::fs::read(&l1).unwrap(), before, "lean1 untouched");
    assert_eq!(entries(d), listed);
}

#[test]
fn verify_accepts_one_bake_and_names_the_file_that_does_not_belong() {
    let _shared = MEASURING.read().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (a1, a2) = (d.join("a1.dds"), d.join("a2.dds"));
    let (b1, b2) = (d.join("b1.dds"), d.join("b2.dds"));
    assert_eq!(
        bake(&shared("normal_maps/water_normals.png"), &a1, &a2, &[]).code,
        0
    );
    assert_eq!(
        bake(&shared("normal_maps/scifi_1_normal.png"), &b1, &b2, &[]).code,
        0
    );
    let verify = |p: &Path| leanbake(&[os("verify"), p.as_os_str()]);
    let out = verify(&a1);
    assert_eq!(out.code, 0, "{}", out.stderr);

    // The bake id is in the DDS header's reserved words, read here without the project's
    // reader: bytes 32..36 "LEAN", 36..40 version 1, 40..56 the id the sidecar records.
    let head = std::fs::read(&a1).unwrap();
    let side: serde_json::Value =
        serde_json::from_slice(&std::fs::read(d.join("a1.dds.json")).unwrap()).unwrap();
    let id_hex: String = head[40..56].iter().map(|b| format!("{b:02x}")).collect();
    assert_eq!(&head[32..36], b"LEAN");
    assert_eq!(side["bake_id"], id_hex.as_str());
    assert_eq!(side["textures"][0]["role"], "lean1");
    assert_eq!(
        side["textures"][0]["digest"]["bytes"],
        head.len() as u64,
        "the sidecar records the file's length"
    );

    // lean2 from another bake, under a's name: torn, lean2 named.
    std::fs::copy(&b2, &a2).unwrap();
    let out = verify(&a1);
    assert_eq!(out.code, 1, "{}", out.stderr);
    assert!(
        out.stderr.contains("error[torn]") && out.stderr.contains("a2.dds"),
        "{}",
        out.stderr
    );
    // The runtime's reader refuses it too, naming the file.
    let e = lean_format::pair::read(&a1).unwrap_err();
    assert_eq!(e.code(), "torn");
    assert!(e.to_string().contains("a2.dds"), "{e}");

    // Re-baking repairs it.
    assert_eq!(
        bake(&shared("normal_maps/water_normals.png"), &a1, &a2, &[]).code,
        0
    );
    assert_eq!(verify(&a1).code, 0);

    // One texel byte changed (the header is intact): corrupt, lean1 named.
    let mut bytes = std::fs::read(&a1).unwrap();
    let at = bytes.len() / 2;
    bytes[at] ^= 0x10;
    std::fs::write(&a1, &bytes).unwrap();
    let out = verify(&a1);
    assert_eq!(out.code, 1);
    assert!(
        out.stderr.contains("error[corrupt]") && out.stderr.contains("a1.dds"),
        "{}",
        out.stderr
    );
    assert_eq!(lean_format::pair::read(&a1).unwrap_err().code(), "corrupt");

    // A sidecar from another bake beside lean1.
    std::fs::copy(d.join("b1.dds.json"), d.join("a1.dds.json")).unwrap();
    let out = verify(&a1);
    assert_eq!(out.code, 1, "{}", out.stderr);

    // No sidecar at all; and --json says which.
    std::fs::remove_file(d.join("a1.dds.json")).unwrap();
    let out = leanbake(&[os("verify"), a1.as_os_str(), os("--json")]);
    assert_eq!(out.code, 1);
    let v: serde_json::Value = serde_json::from_str(&out.stdout).unwrap();
    assert_eq!(v["failed"], 1);
    assert_eq!(v["pairs"][0]["error"]["code"], "bad-sidecar");
}

#[test]
fn stale_temporaries_go_with_the_next_bake_and_long_names_bake() {
    let _shared = MEASURING.read().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // A process id that no process has: above the largest pid_max Linux allows (2^22).
    let dead = (1u32 << 22) + 17;
    let stale_new = d.join(format!(".leanbake-tmp-{dead}-3"));
    let stale_old = d.join(format!(".a.dds.leanbake-tmp-{dead}-0"));
    let live = d.join(format!(".leanbake-tmp-{}-0", std::process::id()));
    for p in [&stale_new, &stale_old, &live] {
        std::fs::write(p, b"left by a killed bake").unwrap();
    }
    let (l1, l2) = (d.join("a.dds"), d.join("b.dds"));
    let out = bake(&shared("normal_maps/water_normals.png"), &l1, &l2, &[]);
    assert_eq!(out.code, 0, "{}", out.stderr);
    assert!(
        !stale_new.exists() && !stale_old.exists(),
        "stale temporaries removed"
    );
    assert!(live.exists(), "a running process's temporary is left alone");
    std::fs::remove_file(&live).unwrap();

    // Output names of 240 and 250 bytes: the temporaries' names stay short.
    let (l1, l2) = (
        d.join(format!("{}.dds", "x".repeat(236))),
        d.join(format!("{}.dds", "y".repeat(246))),
    );
    let out = bake(&shared("normal_maps/water_normals.png"), &l1, &l2, &[]);
    // The sidecar's name (lean1's + ".json") is 245 bytes: within 255.
    assert_eq!(out.code, 0, "{}", out.stderr);
    assert_eq!(leanbake(&[os("verify"), l1.as_os_str()]).code, 0);
}

/// A sidecar whose digests and ids match its textures but whose description does not (a
/// hand-edited or half-migrated one) is refused by the readers, which check what they decode
/// against it: the pair's format, size and level count, and a layout's size and levels.
#[test]
fn a_sidecar_that_misdescribes_its_textures_is_refused_by_the_readers() {
    let _shared = MEASURING.read().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let input = shared("normal_maps/water_normals.png");
    let (l1, l2) = (d.join("l1.dds"), d.join("l2.dds"));
    assert_eq!(bake(&input, &l1, &l2, &[]).code, 0);
    let clean = d.join("c.dds");
    let out = leanbake(&[
        input.as_os_str(),
        os("-o"),
        clean.as_os_str(),
        os("--layout"),
        os("clean"),
        os("--assume-linear"),
    ]);
    assert_eq!(out.code, 0, "{}", out.stderr);
    for (first, field, value) in [
        (&l1, "format", serde_json::json!("rgba32f")),
        (&l1, "levels", serde_json::json!(3)),
        (&l1, "width", serde_json::json!(256)),
        (&clean, "levels", serde_json::json!(2)),
        (&clean, "height", serde_json::json!(100)),
    ] {
        let side_path = first.with_extension("dds.json");
        let original = std::fs::read(&side_path).unwrap();
        let mut side: serde_json::Value = serde_json::from_slice(&original).unwrap();
        side[field] = value.clone();
        // Resealed (the seal alone would refuse it): the readers' own checks are tested.
        side.as_object_mut().unwrap().remove("seal");
        side["seal"] = lean_format::sidecar::seal(&side).into();
        std::fs::write(&side_path, serde_json::to_vec_pretty(&side).unwrap()).unwrap();
        // Ids and digests still match: only the description is wrong.
        lean_format::outputs::verify(first).unwrap();
        let e = lean_format::outputs::read(first).unwrap_err();
        assert_eq!(e.code(), "torn", "{field} = {value}: {e}");
        let text = e.to_string();
        assert!(
            text.contains("does not match its sidecar") && text.contains(".dds"),
            "{field} = {value}: {text}"
        );
        std::fs::write(&side_path, &original).unwrap();
        assert!(lean_format::outputs::read(first).is_ok());
    }
}
