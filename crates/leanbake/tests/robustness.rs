//! The baker used as a hostile user and a busy build farm would use it: outputs over inputs,
//! torn and mixed pairs, killed and concurrent bakes, leaked temporaries, damaged PNGs,
//! non-regular inputs, usage errors. Each test drives the built binary.

mod common;

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::*;

/// The memory test runs alone (write lock) while the other tests share (read lock), so that
/// no other test's bakes compete with the bake it measures.
static MEASURING: std::sync::RwLock<()> = std::sync::RwLock::new(());
use lean_format::Container;

fn os(s: &str) -> &OsStr {
    s.as_ref()
}

/// Bake `input` to `l1`, `l2` with extra flags (read as linear whatever its colour tag:
/// half the real maps carry one).
fn bake(input: &Path, l1: &Path, l2: &Path, extra: &[&str]) -> Output {
    let mut args: Vec<&OsStr> = vec![
        input.as_os_str(),
        os("-o"),
        l1.as_os_str(),
        l2.as_os_str(),
        os("--assume-linear"),
    ];
    args.extend(extra.iter().map(|s| os(s)));
    leanbake(&args)
}

/// Every entry of a folder, sorted.
fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// The entries that are neither lock files nor outputs a test made.
fn non_lock_entries(dir: &Path) -> Vec<String> {
    entries(dir)
        .into_iter()
        .filter(|n| !n.starts_with(leanbake::lock::LOCK_PREFIX))
        .collect()
}

/// A 8-bit RGB normal-map PNG of `n` x `n` texels, different for each `seed`.
fn noise_png(path: &Path, n: u32, seed: u32) {
    let img = image::RgbImage::from_fn(n, n, |x, y| {
        let h = (x.wrapping_mul(73856093) ^ y.wrapping_mul(19349663) ^ seed.wrapping_mul(83492791))
            .wrapping_mul(2654435761);
        let dx = ((h >> 8) & 63) as u8;
        let dy = ((h >> 16) & 63) as u8;
        image::Rgb([96 + dx, 96 + dy, 250])
    });
    img.save(path).unwrap();
}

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
    assert_eq!(side["integrity"]["bake_id"], id_hex.as_str());
    assert_eq!(
        side["integrity"]["lean1"]["bytes"],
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

#[test]
fn a_png_damaged_after_its_last_row_is_refused_as_corrupt() {
    let _shared = MEASURING.read().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let good = std::fs::read(shared("normal_maps/water_normals.png")).unwrap();
    // The last IDAT chunk: flip a bit of its data, leaving the CRC as it was.
    let mut at = 8;
    let mut last_idat = None;
    while at + 12 <= good.len() {
        let len = u32::from_be_bytes(good[at..at + 4].try_into().unwrap()) as usize;
        if &good[at + 4..at + 8] == b"IDAT" {
            last_idat = Some((at, len));
        }
        at += 12 + len;
    }
    let (at, len) = last_idat.unwrap();
    let mut bad = good.clone();
    bad[at + 8 + len - 2] ^= 0x01;
    let input = d.join("flipped.png");
    std::fs::write(&input, &bad).unwrap();
    let out = bake(&input, &d.join("a.dds"), &d.join("b.dds"), &[]);
    assert_eq!(out.code, 1, "{}", out.stderr);
    assert!(
        out.stderr.contains("error[corrupt]") && out.stderr.contains("flipped.png"),
        "{}",
        out.stderr
    );
    assert_eq!(non_lock_entries(d), ["flipped.png"], "nothing written");
}

#[cfg(unix)]
#[test]
fn pipes_and_devices_are_refused_at_once() {
    let _shared = MEASURING.read().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let fifo = d.join("pipe.png");
    let c = std::ffi::CString::new(fifo.as_os_str().as_encoded_bytes()).unwrap();
    // SAFETY: a valid NUL-terminated path.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o644) }, 0);
    for input in [
        fifo.as_path(),
        Path::new("/dev/zero"),
        Path::new("/dev/urandom"),
    ] {
        let t = Instant::now();
        let out = bake(input, &d.join("a.dds"), &d.join("b.dds"), &[]);
        assert_eq!(out.code, 1, "{}", out.stderr);
        assert!(out.stderr.contains("error[unreadable]"), "{}", out.stderr);
        assert!(out.stderr.contains("regular file"), "{}", out.stderr);
        assert!(t.elapsed() < Duration::from_secs(1), "{:?}", t.elapsed());
    }
    assert!(!d.join("a.dds").exists());
}

#[test]
fn usage_errors_exit_2_and_say_so_in_json() {
    let _shared = MEASURING.read().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let water = shared("normal_maps/water_normals.png");
    let (l1, l2) = (d.join("a.dds"), d.join("b.dds"));
    let bake_cases: &[&[&str]] = &[
        &["--format", "rgba8", "--scale", "nan"],
        &["--format", "rgba8", "--scale", "inf"],
        &["--format", "rgba8", "--scale", "0"],
        &["--format", "rgba8", "--scale=-1"],
        &["--format", "rgba8", "--scale", "-1"],
        &["--from-height", "--height-scale", "nan"],
        &["--from-height", "--height-scale=-4"],
        &["--threads", "100000"],
        &["--threads", "0"],
        &["--ext", "exr"],
    ];
    for extra in bake_cases {
        let t = Instant::now();
        let out = bake(&water, &l1, &l2, extra);
        assert_eq!(out.code, 2, "{extra:?}: {}", out.stderr);
        // The message names the flag at fault (the library names its parameter; the CLI
        // says the flag).
        let flag = extra
            .iter()
            .rev()
            .find(|a| a.starts_with("--"))
            .map(|a| a.split('=').next().unwrap())
            .unwrap();
        assert!(out.stderr.contains(flag), "{extra:?}: {}", out.stderr);
        assert!(
            t.elapsed() < Duration::from_secs(2),
            "{extra:?} took {:?}",
            t.elapsed()
        );
    }
    let analyze_cases: &[&[&str]] = &[
        &["--z-min", "2"],
        &["--max-error", "nan"],
        &["--samples", "0"],
        &["--base-power", "-3"],
    ];
    for extra in analyze_cases {
        let mut args = vec![os("analyze"), water.as_os_str()];
        args.extend(extra.iter().map(|s| os(s)));
        let out = leanbake(&args);
        assert_eq!(out.code, 2, "analyze {extra:?}: {}", out.stderr);
        assert!(
            out.stderr.contains(extra[0]),
            "analyze {extra:?}: {}",
            out.stderr
        );
    }
    // --json: a JSON error object on stdout, the exit code unchanged.
    for args in [
        vec![
            water.as_os_str(),
            os("--json"),
            os("--scale"),
            os("nan"),
            os("-o"),
            l1.as_os_str(),
            l2.as_os_str(),
        ],
        vec![water.as_os_str(), os("--json"), os("--no-such-flag")],
    ] {
        let out = leanbake(&args);
        assert_eq!(out.code, 2, "{}", out.stderr);
        let v: serde_json::Value = serde_json::from_str(&out.stdout).expect("JSON on stdout");
        assert_eq!(v["ok"], false);
        assert_eq!(v["error"]["code"], "parameter");
    }
    let missing = d.join("missing.png");
    let out = leanbake(&[os("analyze"), missing.as_os_str(), os("--json")]);
    assert_eq!(out.code, 1);
    let v: serde_json::Value = serde_json::from_str(&out.stdout).expect("JSON on stdout");
    assert_eq!(v["error"]["code"], "unreadable");
}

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
    serde_json::json!([v["integrity"], v["input"]["sha256"]])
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

fn which(tool: &str) -> Option<PathBuf> {
    std::env::var_os("PATH")?
        .to_str()?
        .split(':')
        .map(|p| Path::new(p).join(tool))
        .find(|p| p.is_file())
}

/// Peak resident memory (KiB) of a bake in a child process, from `wait4`'s usage record of
/// that child. The child is not this process's: Linux starts a child's peak at its parent's
/// (the record survives `exec`, and std spawns with `CLONE_VM`, so the parent's high-water
/// mark is the child's first), and this test process has held gigabytes for other tests.
/// So a fresh, small process does the measuring: this test binary again, running only
/// [`peak_helper`].
#[cfg(target_os = "linux")]
fn peak_kib_of_bake(input: &Path, l1: &Path, l2: &Path) -> i64 {
    let [input, l1, l2] = [input, l1, l2].map(|p| p.to_str().expect("UTF-8 temp paths"));
    let (peak, code) = peak_kib_of(&[input, "-o", l1, l2, "-q", "--assume-linear"]);
    assert_eq!(code, 0, "bake failed");
    peak
}

/// Peak resident memory (KiB) and exit code of `leanbake ARGS` (see [`peak_kib_of_bake`]).
#[cfg(target_os = "linux")]
fn peak_kib_of(args: &[&str]) -> (i64, i32) {
    let out = Command::new(std::env::current_exe().unwrap())
        .args(["--exact", "peak_helper", "--ignored", "--nocapture"])
        .args(["--test-threads", "1"])
        .env(PEAK_ARGS, args.join("\n"))
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let field = |name: &str| -> i64 {
        stdout
            .lines()
            .find_map(|l| l.split(name).nth(1))
            .unwrap_or_else(|| {
                panic!(
                    "no {name} from the helper: {stdout}\n{}",
                    String::from_utf8_lossy(&out.stderr)
                )
            })
            .trim()
            .parse()
            .unwrap()
    };
    (field("PEAK_KIB="), field("EXIT=") as i32)
}

/// The arguments of the `leanbake` run [`peak_helper`] measures, one per line.
const PEAK_ARGS: &str = "LEANSSS_PEAK_OF_BAKE";

/// Not a test: the measuring process of [`peak_kib_of_bake`] (it does nothing unless that
/// function started it). Prints the run's peak as `PEAK_KIB=n` and its exit code as `EXIT=c`.
#[cfg(target_os = "linux")]
#[test]
#[ignore = "a helper process of the tests that measure a bake's peak memory"]
#[allow(clippy::zombie_processes)] // reaped by wait4, which reports its usage
fn peak_helper() {
    let Ok(args) = std::env::var(PEAK_ARGS) else {
        return;
    };
    let child = Command::new(env!("CARGO_BIN_EXE_leanbake"))
        .args(args.lines())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut status = 0;
    // SAFETY: an all-zero rusage is a valid value for wait4 to fill.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: the pid is our child's, not yet waited for; both pointers are valid.
    let pid = unsafe { libc::wait4(child.id() as libc::pid_t, &mut status, 0, &mut usage) };
    assert_eq!(pid, child.id() as libc::pid_t);
    let code = if libc::WIFEXITED(status) {
        libc::WEXITSTATUS(status)
    } else {
        -1
    };
    println!("PEAK_KIB={}", usage.ru_maxrss);
    println!("EXIT={code}");
}

/// The other layouts are not streamed (docs/BENCHMARKS.md: 2-8x the pair's peak), so the
/// memory budget must count what they hold: for the roughness layout (its f64 chain with
/// level 1, the export, both encodings) and the clean layout, uncompressed and
/// block-compressed, the estimate is an upper bound of the measured peak of a 4096^2 bake.
#[cfg(target_os = "linux")]
#[test]
fn the_memory_estimate_bounds_every_layouts_peak() {
    use lean_core::layout::Layout;
    use lean_core::mip::Precision;
    use lean_core::storage::TextureFormat;
    use leanbake::bake::{BakeOptions, RoughnessBase};

    let _alone = MEASURING.write().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let input = d.join("big.png");
    noise_png(&input, 4096, 5);
    let dims = lean_core::input::dimensions(&std::fs::read(&input).unwrap(), &input).unwrap();
    let path = |name: &str| d.join(name).to_str().expect("UTF-8 temp paths").to_string();
    let rough = BakeOptions {
        layout: Layout::Roughness,
        roughness: Some(RoughnessBase::Constant(0.4)),
        // As the command line filters this layout.
        precision: Precision::F64,
        ..Default::default()
    };
    let clean = BakeOptions {
        layout: Layout::Clean,
        ..Default::default()
    };
    let bc = |o: &BakeOptions| BakeOptions {
        format: TextureFormat::Bc,
        ..o.clone()
    };
    // What, the options as the estimate takes them, the flags, the outputs, their containers.
    type Case<'a> = (
        &'a str,
        BakeOptions,
        &'a [&'a str],
        Vec<String>,
        Vec<Container>,
    );
    let cases: [Case; 4] = [
        (
            "roughness",
            rough.clone(),
            &["--layout", "roughness", "--base-roughness", "0.4"],
            vec![path("n.dds"), path("r.dds")],
            vec![Container::Dds, Container::Dds],
        ),
        (
            "roughness bc",
            bc(&rough),
            &[
                "--layout",
                "roughness",
                "--base-roughness",
                "0.4",
                "--format",
                "bc",
            ],
            vec![path("n.ktx2"), path("r.ktx2")],
            vec![Container::Ktx2, Container::Ktx2],
        ),
        (
            "clean",
            clean.clone(),
            &["--layout", "clean"],
            vec![path("c.dds")],
            vec![Container::Dds],
        ),
        (
            "clean bc",
            bc(&clean),
            &["--layout", "clean", "--format", "bc"],
            vec![path("c.dds")],
            vec![Container::Dds],
        ),
    ];
    let i = input.to_str().unwrap().to_string();
    for (what, opts, flags, outs, containers) in cases {
        let mut args: Vec<&str> = vec![&i, "-q", "--assume-linear"];
        args.extend(flags.iter().copied());
        args.push("-o");
        args.extend(outs.iter().map(String::as_str));
        let (peak, code) = peak_kib_of(&args);
        assert_eq!(code, 0, "{what}: the bake failed");
        let estimate = leanbake::bake::estimated_peak(dims, &opts, &containers);
        eprintln!(
            "{what}: peak {} MiB, estimate {} MiB",
            peak >> 10,
            estimate >> 20
        );
        assert!(
            (peak as u64) << 10 <= estimate,
            "{what}: peak {peak} KiB over the estimate {} KiB",
            estimate >> 10
        );
    }
}

#[cfg(target_os = "linux")]
#[test]
fn exr_and_ktx2_bakes_peak_within_twice_the_dds_bake() {
    let _alone = MEASURING.write().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let input = d.join("big.png");
    noise_png(&input, 4096, 3);
    let dds = peak_kib_of_bake(&input, &d.join("a.dds"), &d.join("b.dds"));
    let exr = peak_kib_of_bake(&input, &d.join("a.exr"), &d.join("b.exr"));
    let [i, k1, k2] = [&input, &d.join("a.ktx2"), &d.join("b.ktx2")]
        .map(|p| p.to_str().expect("UTF-8 temp paths").to_string());
    let (ktx2, code) = peak_kib_of(&[&i, "-o", &k1, &k2, "-q", "--assume-linear", "--zstd", "3"]);
    assert_eq!(code, 0, "the KTX2 bake failed");
    eprintln!(
        "peak resident memory, 4096^2: DDS {} MiB, EXR {} MiB ({:.2}x), KTX2 zstd {} MiB ({:.2}x)",
        dds >> 10,
        exr >> 10,
        exr as f64 / dds as f64,
        ktx2 >> 10,
        ktx2 as f64 / dds as f64
    );
    // Measured 1.42x for EXR (202 against 142 MiB); 1.87x before level 1 was kept packed
    // from the pass, 6.4x before the streamed writer. KTX2 with zstd: 5.6x while its pair
    // was packed whole and compressed beside it.
    for (what, peak) in [("EXR", exr), ("KTX2", ktx2)] {
        assert!(
            peak as f64 <= 2.0 * dds as f64,
            "{what} {peak} KiB against DDS {dds} KiB"
        );
    }
    // The memory budget's estimate is an upper bound of each.
    let dims = lean_core::input::dimensions(&std::fs::read(&input).unwrap(), &input).unwrap();
    let opts = leanbake::bake::BakeOptions::default();
    let zstd = leanbake::bake::BakeOptions {
        zstd: Some(3),
        ..Default::default()
    };
    for (peak, pair, opts) in [
        (dds, [Container::Dds, Container::Dds], &opts),
        (exr, [Container::Exr, Container::Exr], &opts),
        (ktx2, [Container::Ktx2, Container::Ktx2], &zstd),
    ] {
        let estimate = leanbake::bake::estimated_peak(dims, opts, &pair);
        assert!(
            (peak as u64) << 10 <= estimate,
            "{pair:?}: peak {peak} KiB over the estimate {} KiB",
            estimate >> 10
        );
    }
    // The KTX2 pair holds the DDS pair's levels.
    assert_eq!(
        lean_format::read_texture(&d.join("a.dds")).unwrap().levels,
        lean_format::read_texture(&d.join("a.ktx2")).unwrap().levels
    );
    // The EXR pair holds the DDS pair's levels (read by the exr crate's own reader).
    let (t1, t2) = (
        lean_format::read_texture(&d.join("a.dds")).unwrap(),
        lean_format::read_texture(&d.join("a.exr")).unwrap(),
    );
    assert_eq!(t1.levels, t2.levels);
    assert_eq!(
        leanbake(&[os("verify"), d.join("a.exr").as_os_str()]).code,
        0
    );
}

#[test]
fn a_map_over_the_memory_budget_is_refused_before_it_is_decoded() {
    let _shared = MEASURING.read().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // A PNG header that declares 13000 x 13000 RGB, and no real image data: the budget is
    // checked from the header, before any decoding or allocation.
    let mut png = vec![0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a, 0x0a];
    let mut chunk = |kind: &[u8], data: &[u8]| {
        png.extend_from_slice(&(data.len() as u32).to_be_bytes());
        let mut body = kind.to_vec();
        body.extend_from_slice(data);
        png.extend_from_slice(&body);
        png.extend_from_slice(&crc32(&body).to_be_bytes());
    };
    let mut ihdr = Vec::new();
    ihdr.extend_from_slice(&13000u32.to_be_bytes());
    ihdr.extend_from_slice(&13000u32.to_be_bytes());
    ihdr.extend_from_slice(&[8, 2, 0, 0, 0]);
    chunk(b"IHDR", &ihdr);
    chunk(b"IDAT", &[0x78, 0x9c, 0x03, 0x00]);
    chunk(b"IEND", &[]);
    let input = d.join("huge.png");
    std::fs::write(&input, &png).unwrap();
    let t = Instant::now();
    let out = bake(
        &input,
        &d.join("a.dds"),
        &d.join("b.dds"),
        &["--max-memory", "500"],
    );
    assert_eq!(out.code, 1, "{}", out.stderr);
    assert!(
        out.stderr.contains("error[too-large]") && out.stderr.contains("13000x13000"),
        "{}",
        out.stderr
    );
    assert!(
        out.stderr.contains("MiB"),
        "the numbers are given: {}",
        out.stderr
    );
    assert!(
        out.stderr.contains("--max-memory"),
        "the flag that answers it is named: {}",
        out.stderr
    );
    assert!(t.elapsed() < Duration::from_secs(1));
    assert_eq!(non_lock_entries(d), ["huge.png"]);
    // Under the default budget the same header passes the check and the damage is found.
    let out = bake(&input, &d.join("a.dds"), &d.join("b.dds"), &[]);
    assert!(out.stderr.contains("error[corrupt]"), "{}", out.stderr);
    assert_eq!(
        bake(
            &input,
            &d.join("a.dds"),
            &d.join("b.dds"),
            &["--max-memory", "0"]
        )
        .code,
        2
    );
}

/// The library names the parameter (and says which option answers the refusal); only the
/// command line names a flag.
#[test]
fn the_library_refuses_over_budget_without_naming_a_flag() {
    use leanbake::bake::{BakeOptions, Outputs, bake_file};
    let dir = tempfile::tempdir().unwrap();
    let out = Outputs::pair(dir.path().join("a.dds"), dir.path().join("b.dds"));
    let opts = BakeOptions {
        memory_budget: 1 << 20,
        ..BakeOptions::default()
    };
    let input = shared("normal_maps/r_normal_map.png");
    let f = bake_file(&input, &out, &opts).unwrap_err();
    assert_eq!(f.error.code(), "too-large");
    assert_eq!(f.remedy, Some(lean_core::validate::Remedy::MemoryBudget));
    let text = f.error.to_string();
    assert!(text.contains("1 MiB") && !text.contains("--"), "{text}");
}

/// CRC-32 (ISO 3309, as PNG uses), bit by bit: the test's own, independent of crc32fast.
fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &b in bytes {
        crc ^= b as u32;
        for _ in 0..8 {
            crc = if crc & 1 != 0 {
                (crc >> 1) ^ 0xEDB8_8320
            } else {
                crc >> 1
            };
        }
    }
    !crc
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

/// A PNG chunk: length, type, data, CRC.
fn png_chunk(png: &mut Vec<u8>, kind: &[u8], data: &[u8]) {
    png.extend_from_slice(&(data.len() as u32).to_be_bytes());
    let start = png.len();
    png.extend_from_slice(kind);
    png.extend_from_slice(data);
    let crc = crc32fast::hash(&png[start..]);
    png.extend_from_slice(&crc.to_be_bytes());
}

/// An ICC profile chunk that inflates to 600 MB (a decompression bomb in an ancillary chunk
/// decoders inflate whole) does not cost its inflated size: a 64x64 map bakes under
/// `--max-memory 200` at the peak of a small map.
#[cfg(target_os = "linux")]
#[test]
fn an_icc_bomb_in_a_png_bakes_within_the_memory_budget() {
    let _alone = MEASURING.write().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let plain = d.join("plain.png");
    noise_png(&plain, 64, 5);
    let bytes = std::fs::read(&plain).unwrap();
    // iCCP: name, NUL, method 0, a zlib stream of 600 MB of zeros.
    let mut z = fdeflate::Compressor::new(Vec::new()).unwrap();
    let zeros = vec![0u8; 1 << 20];
    for _ in 0..600 {
        z.write_data(&zeros).unwrap();
    }
    let mut iccp = b"bomb\0\0".to_vec();
    iccp.extend(z.finish().unwrap());
    // After IHDR (8 bytes of signature, 25 of IHDR), before the image data.
    let mut png = bytes[..33].to_vec();
    png_chunk(&mut png, b"iCCP", &iccp);
    png.extend_from_slice(&bytes[33..]);
    let bomb = d.join("bomb.png");
    std::fs::write(&bomb, &png).unwrap();
    let (a, b) = (d.join("a.dds"), d.join("b.dds"));
    let [input, l1, l2] = [&bomb, &a, &b].map(|p| p.to_str().unwrap());
    let args = [
        input,
        "-o",
        l1,
        l2,
        "-q",
        "--assume-linear",
        "--max-memory",
        "200",
    ];
    let (bomb_peak, code) = peak_kib_of(&args);
    assert_eq!(code, 0, "the bomb's map did not bake");
    let (plain_peak, code) = peak_kib_of(&[plain.to_str().unwrap(), "-o", l1, l2, "-q"]);
    assert_eq!(code, 0);
    eprintln!("peak: {bomb_peak} KiB with the bomb, {plain_peak} KiB without");
    assert!(
        bomb_peak < plain_peak + (16 << 10),
        "the ICC bomb cost {bomb_peak} KiB against {plain_peak} KiB"
    );
    // And the bake is the plain map's: the profile is not what the texels depend on.
    let baked = lean_format::read_texture(&d.join("a.dds")).unwrap();
    assert_eq!(baked.levels[0].0, 64);
}

/// An EXR whose header claims 100663297 x 1 texels is refused from the header: no memory is
/// spent on the size it claims.
#[cfg(target_os = "linux")]
#[test]
fn an_exr_header_that_claims_a_huge_size_is_refused_from_the_header() {
    let _alone = MEASURING.write().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let small = d.join("small.exr");
    exr::prelude::write_rgb_file(&small, 4, 1, |_, _| (0.5f32, 0.5, 1.0)).unwrap();
    let mut bytes = std::fs::read(&small).unwrap();
    // Every box2i attribute (dataWindow, displayWindow): xMax becomes 100663296.
    for name in [&b"dataWindow\0box2i\0"[..], &b"displayWindow\0box2i\0"[..]] {
        let at = bytes
            .windows(name.len())
            .position(|w| w == name)
            .expect("the attribute")
            + name.len()
            + 4; // the attribute's size
        bytes[at + 8..at + 12].copy_from_slice(&100_663_296i32.to_le_bytes());
    }
    let huge = d.join("huge.exr");
    std::fs::write(&huge, &bytes).unwrap();
    let start = Instant::now();
    let out = leanbake(&[
        huge.as_os_str(),
        os("-o"),
        d.join("a.dds").as_os_str(),
        d.join("b.dds").as_os_str(),
    ]);
    assert!(
        start.elapsed() < Duration::from_secs(1),
        "{:?}",
        start.elapsed()
    );
    assert_eq!(out.code, 1, "{}", out.stderr);
    assert!(
        out.stderr.contains("huge.exr") && out.stderr.contains("too-large"),
        "{}",
        out.stderr
    );
    let (a, b) = (d.join("a.dds"), d.join("b.dds"));
    let [input, l1, l2] = [&huge, &a, &b].map(|p| p.to_str().unwrap());
    let (peak, code) = peak_kib_of(&[input, "-o", l1, l2]);
    assert_eq!(code, 1);
    assert!(peak < 64 << 10, "peak {peak} KiB before the refusal");
}

/// A valid EXR whose channels are subsampled is a file leanbake does not read, not a damaged
/// one: `unsupported-format`, from the header.
#[test]
fn a_subsampled_exr_is_unsupported_not_corrupt() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let plain = d.join("plain.exr");
    exr::prelude::write_rgb_file(&plain, 4, 2, |_, _| (0.5f32, 0.5, 1.0)).unwrap();
    let mut bytes = std::fs::read(&plain).unwrap();
    // The channel list holds "B\0", then pixel type (4 bytes), pLinear and 3 reserved bytes,
    // then xSampling and ySampling: B becomes sampled every second texel both ways.
    let list = bytes
        .windows(7)
        .position(|w| w == b"chlist\0")
        .expect("a channel list");
    let b = list
        + bytes[list..]
            .windows(2)
            .position(|w| w == b"B\0")
            .expect("channel B");
    let sampling = b + 2 + 4 + 4;
    bytes[sampling..sampling + 4].copy_from_slice(&2i32.to_le_bytes());
    bytes[sampling + 4..sampling + 8].copy_from_slice(&2i32.to_le_bytes());
    let sub = d.join("sub.exr");
    std::fs::write(&sub, &bytes).unwrap();
    let out = leanbake(&[
        sub.as_os_str(),
        os("-o"),
        d.join("a.dds").as_os_str(),
        d.join("b.dds").as_os_str(),
    ]);
    assert_eq!(out.code, 1, "{}", out.stderr);
    assert!(
        out.stderr.contains("sub.exr")
            && out.stderr.contains("unsupported-format")
            && out.stderr.contains("subsampled"),
        "{}",
        out.stderr
    );
}
