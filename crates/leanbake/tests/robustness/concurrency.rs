//! Kills, races and build systems: a bake killed at any moment, concurrent bakes, --skip-unchanged, ninja.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::MEASURING;
use crate::common::*;
use crate::helpers::*;

/// The two reference pairs of the kill and concurrency tests: what a bake of each input
/// writes, made once in a folder of its own.
fn reference_pairs(d: &Path, inputs: &[PathBuf]) -> Vec<(Vec<u8>, Vec<u8>, Vec<u8>)> {
    inputs
        .iter()
        .enumerate()
        .map(|(i, input)| {
            let r = d.join(format!("ref{i}"));
            std::fs::create_dir(&r).unwrap();
            let (l1, l2) = (r.join("lean1.dds"), r.join("lean2.dds"));
            let out = bake(input, &l1, &l2, &[]);
            assert_eq!(out.code, 0, "{}", out.stderr);
            (
                std::fs::read(&l1).unwrap(),
                std::fs::read(&l2).unwrap(),
                std::fs::read(r.join("lean1.dds.json")).unwrap(),
            )
        })
        .collect()
}

/// The pair under `l1`, `l2`: one of the references whole (texel bytes, headers and
/// sidecar), or refused by `leanbake verify`. Returns which reference, if any.
fn one_bake_or_refused(
    l1: &Path,
    l2: &Path,
    refs: &[(Vec<u8>, Vec<u8>, Vec<u8>)],
) -> Option<usize> {
    let got = (
        std::fs::read(l1).unwrap(),
        std::fs::read(l2).unwrap(),
        std::fs::read(lean_format::sidecar::path_for(l1)).unwrap(),
    );
    let which = refs.iter().position(|r| {
        // The sidecar names its files: compare everything but those names.
        r.0 == got.0 && r.1 == got.1 && sidecar_digests(&r.2) == sidecar_digests(&got.2)
    });
    let verified = leanbake(&[os("verify"), l1.as_os_str()]);
    match which {
        Some(_) => assert_eq!(
            verified.code, 0,
            "one bake's pair verifies: {}",
            verified.stderr
        ),
        None => assert_eq!(
            verified.code, 1,
            "a mixed pair is refused: {}",
            verified.stdout
        ),
    }
    which
}

fn sidecar_digests(json: &[u8]) -> serde_json::Value {
    let v: serde_json::Value = serde_json::from_slice(json).unwrap();
    serde_json::json!([v["bake_id"], v["textures"], v["input"]["sha256"]])
}

#[cfg(unix)]
#[test]
fn a_bake_killed_at_any_moment_leaves_one_bakes_pair_or_a_refused_one() {
    let _shared = MEASURING.read().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (old_input, new_input) = (d.join("old.png"), d.join("new.png"));
    noise_png(&old_input, 4096, 1);
    noise_png(&new_input, 4096, 2);
    let refs = reference_pairs(d, &[old_input.clone(), new_input.clone()]);
    let out_dir = d.join("out");
    std::fs::create_dir(&out_dir).unwrap();
    let (l1, l2) = (out_dir.join("lean1.dds"), out_dir.join("lean2.dds"));
    let t = Instant::now();
    assert_eq!(bake(&new_input, &l1, &l2, &[]).code, 0);
    let full = t.elapsed();
    const KILLS: u32 = 12;
    let mut outcomes = Vec::new();
    for i in 0..KILLS {
        // Start from the old input's pair, then kill a bake of the new one part way.
        assert_eq!(bake(&old_input, &l1, &l2, &[]).code, 0);
        let mut child = Command::new(env!("CARGO_BIN_EXE_leanbake"))
            .args([
                new_input.as_os_str(),
                os("-o"),
                l1.as_os_str(),
                l2.as_os_str(),
            ])
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        // Spread over the bake, past its end at the last tries (the renames come last).
        std::thread::sleep(full.mul_f64(0.15 + 0.9 * i as f64 / KILLS as f64));
        child.kill().unwrap(); // SIGKILL
        child.wait().unwrap();
        outcomes.push(one_bake_or_refused(&l1, &l2, &refs));
    }
    // The next bake leaves a consistent pair and no stale temporaries.
    assert_eq!(bake(&new_input, &l1, &l2, &[]).code, 0);
    assert_eq!(one_bake_or_refused(&l1, &l2, &refs), Some(1));
    assert_no_temporaries(&out_dir);
    eprintln!("outcomes (0 old pair, 1 new pair, None refused): {outcomes:?}");
    assert!(
        outcomes.contains(&Some(0)),
        "some kills came before the commit"
    );
}

#[test]
fn concurrent_bakes_of_the_same_outputs_take_turns() {
    let _shared = MEASURING.read().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let inputs = [
        shared("normal_maps/water_normals.png"),
        shared("normal_maps/scifi_1_normal.png"),
    ];
    let refs = reference_pairs(d, &inputs);
    let (l1, l2) = (d.join("lean1.dds"), d.join("lean2.dds"));
    for round in 0..8 {
        let children: Vec<_> = inputs
            .iter()
            .map(|input| {
                Command::new(env!("CARGO_BIN_EXE_leanbake"))
                    .args([input.as_os_str(), os("-o"), l1.as_os_str(), l2.as_os_str()])
                    .arg("--assume-linear")
                    .stderr(Stdio::null())
                    .spawn()
                    .unwrap()
            })
            .collect();
        for mut c in children {
            assert!(c.wait().unwrap().success(), "round {round}");
        }
        assert!(
            one_bake_or_refused(&l1, &l2, &refs).is_some(),
            "round {round}: the pair is one bake's"
        );
    }
    assert_no_temporaries(d);
    if cfg!(unix) {
        let locks: Vec<String> = entries(d)
            .into_iter()
            .filter(|n| n.starts_with(leanbake::lock::LOCK_PREFIX))
            .collect();
        assert!(locks.is_empty(), "lock files stay: {locks:?}");
    }
}

#[test]
fn skip_unchanged_leaves_up_to_date_outputs_alone_and_rebakes_anything_else() {
    let _shared = MEASURING.read().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let input = d.join("n.png");
    std::fs::copy(shared("normal_maps/water_normals.png"), &input).unwrap();
    let (l1, l2) = (d.join("a.dds"), d.join("b.dds"));
    let skip = |extra: &[&str]| {
        let mut e = vec!["--skip-unchanged", "--json"];
        e.extend_from_slice(extra);
        let out = bake(&input, &l1, &l2, &e);
        assert_eq!(out.code, 0, "{}", out.stderr);
        let v: serde_json::Value = serde_json::from_str(&out.stdout).unwrap();
        v["skipped"] == 1
    };
    assert!(!skip(&[]), "nothing to skip at first");
    let modified = || std::fs::metadata(&l1).unwrap().modified().unwrap();
    let first = modified();
    std::thread::sleep(Duration::from_millis(20));
    assert!(skip(&[]), "same input, same options");
    assert_eq!(modified(), first, "files untouched");
    assert!(!skip(&["--base-power", "64"]), "other options re-bake");
    assert!(skip(&["--base-power", "64"]));
    // A torn pair is re-baked, and repaired.
    let other = d.join("o.dds");
    assert_eq!(
        bake(
            &shared("normal_maps/scifi_1_normal.png"),
            &other,
            &d.join("o2.dds"),
            &[]
        )
        .code,
        0
    );
    std::fs::copy(d.join("o2.dds"), &l2).unwrap();
    assert!(
        !skip(&["--base-power", "64"]),
        "a torn pair is not up to date"
    );
    assert_eq!(leanbake(&[os("verify"), l1.as_os_str()]).code, 0);
    // New input bytes re-bake.
    std::fs::copy(shared("normal_maps/scifi_1_normal.png"), &input).unwrap();
    assert!(!skip(&["--base-power", "64"]));
}

#[test]
fn a_depfile_names_the_outputs_and_the_input_and_ninja_rebakes_only_what_changed() {
    let _shared = MEASURING.read().unwrap_or_else(|e| e.into_inner());
    let Some(ninja) = which("ninja") else {
        if std::env::var_os("CI").is_some() {
            panic!("ninja is not installed (.ci/run installs ninja-build)");
        }
        eprintln!("SKIPPED: ninja is not installed (apt-get install ninja-build)");
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let maps = [
        "water_normals.png",
        "scifi_1_normal.png",
        "r_normal_map.png",
    ];
    for m in maps {
        std::fs::copy(shared(&format!("normal_maps/{m}")), d.join(m)).unwrap();
    }
    let mut build = format!(
        "rule lean\n  command = {} $in -o $out --depfile $dep --assume-linear -q\n  depfile = $dep\n",
        env!("CARGO_BIN_EXE_leanbake")
    );
    for m in maps {
        // Ninja's depfile target is the first output; the others follow it.
        build.push_str(&format!(
            "build {m}.1.dds {m}.2.dds: lean {m}\n  dep = {m}.d\n"
        ));
    }
    std::fs::write(d.join("build.ninja"), build).unwrap();
    let run = || {
        let out = Command::new(&ninja)
            .arg("-C")
            .arg(d)
            .arg("-v")
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8_lossy(&out.stdout).matches(" -o ").count()
    };
    assert_eq!(run(), 3, "the first build bakes every map");
    let dep = std::fs::read_to_string(d.join(format!("{}.d", maps[0]))).unwrap();
    assert!(
        dep.contains(&format!("{}.1.dds", maps[0])) && dep.contains(maps[0]),
        "{dep}"
    );
    assert_eq!(run(), 0, "nothing changed");
    std::thread::sleep(Duration::from_millis(1100));
    let f = std::fs::File::options()
        .append(true)
        .open(d.join(maps[1]))
        .unwrap();
    f.set_modified(std::time::SystemTime::now()).unwrap();
    assert_eq!(run(), 1, "touching one map re-bakes one");
}
