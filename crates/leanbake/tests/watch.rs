//! Watch mode driven by real file saves in a temporary folder: the three ways editors save,
//! a broken save, a burst of writes, a folder with a pattern, and a clean Ctrl-C.

mod common;

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::{Receiver, channel};
use std::time::{Duration, Instant};

use common::*;

const TIMEOUT: Duration = Duration::from_secs(60);

struct Watcher {
    child: Child,
    lines: Receiver<String>,
}

impl Watcher {
    fn start(args: &[&std::ffi::OsStr]) -> Self {
        let mut child = Command::new(env!("CARGO_BIN_EXE_leanbake"))
            .arg("--watch")
            .args(args)
            .stderr(Stdio::piped())
            .stdout(Stdio::null())
            .spawn()
            .expect("start leanbake --watch");
        let stderr = child.stderr.take().unwrap();
        let (tx, lines) = channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        Self { child, lines }
    }

    /// Wait for a line starting with `prefix`; returns it.
    fn expect(&self, prefix: &str) -> String {
        let deadline = Instant::now() + TIMEOUT;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.lines.recv_timeout(left) {
                Ok(l) if l.starts_with(prefix) => return l,
                Ok(_) => {}
                Err(_) => panic!("no line starting with '{prefix}' within {TIMEOUT:?}"),
            }
        }
    }

    /// Every line up to and including the first starting with `prefix`.
    fn until(&self, prefix: &str) -> Vec<String> {
        let deadline = Instant::now() + TIMEOUT;
        let mut out = Vec::new();
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.lines.recv_timeout(left) {
                Ok(l) => {
                    let done = l.starts_with(prefix);
                    out.push(l);
                    if done {
                        return out;
                    }
                }
                Err(_) => panic!("no line starting with '{prefix}' within {TIMEOUT:?}: {out:?}"),
            }
        }
    }

    /// Lines that arrive within `d` (for checking that nothing more happens).
    fn drain(&self, d: Duration) -> Vec<String> {
        let deadline = Instant::now() + d;
        let mut out = Vec::new();
        while let Ok(l) = self
            .lines
            .recv_timeout(deadline.saturating_duration_since(Instant::now()))
        {
            out.push(l);
        }
        out
    }

    /// Ctrl-C, then the exit status.
    fn interrupt(mut self) -> i32 {
        let pid = self.child.id().to_string();
        assert!(
            Command::new("kill")
                .args(["-INT", &pid])
                .status()
                .unwrap()
                .success()
        );
        let deadline = Instant::now() + TIMEOUT;
        loop {
            if let Some(s) = self.child.try_wait().unwrap() {
                return s.code().unwrap_or(-1);
            }
            assert!(Instant::now() < deadline, "watcher did not stop on SIGINT");
            std::thread::sleep(Duration::from_millis(50));
        }
    }
}

fn input_hash(sidecar: &Path) -> String {
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(sidecar).unwrap()).unwrap();
    v["input"]["sha256"].as_str().unwrap().to_string()
}

fn sha_of(bytes: &[u8]) -> String {
    use sha2::Digest;
    sha2::Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

#[test]
fn rebakes_on_every_kind_of_save_and_survives_a_broken_one() {
    let dir = tempfile::tempdir().unwrap();
    let maps: Vec<Vec<u8>> = [
        "normal_maps/water_normals.png",
        "normal_maps/ScratchedGold-Normal.png",
        "normal_maps/NormalTangentTest_Normal.png",
        "pairs/bevy_parallax_cube/cube_normal.png",
    ]
    .iter()
    .map(|f| std::fs::read(shared(f)).unwrap())
    .collect();
    let input = dir.path().join("normal.png");
    std::fs::write(&input, &maps[0]).unwrap();
    let (l1, l2) = (dir.path().join("lean1.dds"), dir.path().join("lean2.dds"));
    let sidecar = dir.path().join("lean1.dds.json");
    let w = Watcher::start(&[
        input.as_os_str(),
        "-o".as_ref(),
        l1.as_os_str(),
        l2.as_os_str(),
        "--assume-linear".as_ref(),
    ]);
    w.expect("baked");
    w.expect("watching");
    assert_eq!(input_hash(&sidecar), sha_of(&maps[0]));

    // 1. Write in place.
    std::fs::write(&input, &maps[1]).unwrap();
    w.expect("baked");
    assert_eq!(input_hash(&sidecar), sha_of(&maps[1]), "in-place save");

    // 2. Write a temporary, rename it over the target.
    let tmp = dir.path().join("normal.png.tmp~");
    std::fs::write(&tmp, &maps[2]).unwrap();
    std::fs::rename(&tmp, &input).unwrap();
    w.expect("baked");
    assert_eq!(input_hash(&sidecar), sha_of(&maps[2]), "temp + rename save");

    // 3. Rename the old file to a backup, write a new one.
    std::fs::rename(&input, dir.path().join("normal.png.bak")).unwrap();
    std::fs::write(&input, &maps[3]).unwrap();
    w.expect("baked");
    assert_eq!(
        input_hash(&sidecar),
        sha_of(&maps[3]),
        "backup + new file save"
    );

    // A broken save: error printed, last good outputs kept, still watching.
    let before = (std::fs::read(&l1).unwrap(), std::fs::read(&l2).unwrap());
    std::fs::write(&input, &maps[0][..maps[0].len() / 2]).unwrap();
    let err = w.expect("error[");
    assert!(err.contains("normal.png"), "{err}");
    assert_eq!(
        (std::fs::read(&l1).unwrap(), std::fs::read(&l2).unwrap()),
        before
    );
    std::fs::write(&input, &maps[0]).unwrap();
    w.expect("baked");
    assert_eq!(
        input_hash(&sidecar),
        sha_of(&maps[0]),
        "good save after a broken one"
    );

    // A burst of writes is one bake.
    for m in [&maps[1], &maps[2], &maps[1]] {
        std::fs::write(&input, m).unwrap();
    }
    w.expect("baked");
    let more: Vec<String> = w
        .drain(Duration::from_millis(1500))
        .into_iter()
        .filter(|l| l.starts_with("baked"))
        .collect();
    assert!(more.is_empty(), "burst baked more than once: {more:?}");
    assert_eq!(input_hash(&sidecar), sha_of(&maps[1]));

    assert_eq!(w.interrupt(), 0, "Ctrl-C exits cleanly");
    assert_no_temporaries(dir.path());
}

#[test]
fn folder_watch_bakes_matching_files_only() {
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path().join("textures");
    let out = dir.path().join("baked");
    std::fs::create_dir(&src).unwrap();
    let map = std::fs::read(shared("normal_maps/water_normals.png")).unwrap();
    std::fs::write(src.join("rock_n.png"), &map).unwrap();
    std::fs::write(src.join("rock_albedo.png"), &map).unwrap();
    let w = Watcher::start(&[
        src.as_os_str(),
        "--out-dir".as_ref(),
        out.as_os_str(),
        "--pattern".as_ref(),
        "*_n.png".as_ref(),
    ]);
    w.expect("baked");
    w.expect("watching");
    let baked = |stem: &str| -> PathBuf { out.join(format!("{stem}.lean1.dds")) };
    assert!(baked("rock_n").is_file());
    assert!(!baked("rock_albedo").exists());
    std::fs::write(src.join("metal_n.png"), &map).unwrap();
    let line = w.expect("baked");
    assert!(line.contains("metal_n.png"), "{line}");
    assert!(baked("metal_n").is_file());
    std::fs::write(src.join("metal_albedo.png"), &map).unwrap();
    let more: Vec<String> = w
        .drain(Duration::from_millis(1500))
        .into_iter()
        .filter(|l| l.starts_with("baked"))
        .collect();
    assert!(more.is_empty(), "non-matching file baked: {more:?}");
    assert_eq!(w.interrupt(), 0);
}

#[test]
fn folder_watch_refuses_stem_collisions_survives_fifos_and_reattaches() {
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path().join("textures");
    let out = dir.path().join("baked");
    std::fs::create_dir_all(src.join("rocks")).unwrap();
    let map = std::fs::read(shared("normal_maps/water_normals.png")).unwrap();
    let tga = image::open(shared("normal_maps/water_normals.png"))
        .unwrap()
        .to_rgb8();
    std::fs::write(src.join("stone.png"), &map).unwrap();
    std::fs::write(src.join("rocks/pebble.png"), &map).unwrap();
    let w = Watcher::start(&[
        src.as_os_str(),
        "--out-dir".as_ref(),
        out.as_os_str(),
        "--recursive".as_ref(),
    ]);
    w.expect("baked");
    w.expect("baked");
    w.expect("watching");
    assert!(out.join("stone.lean1.dds").is_file());
    assert!(out.join("rocks/pebble.lean1.dds").is_file(), "--recursive");

    // x.png and x.tga bake to one pair: neither is baked, both are named.
    std::fs::write(src.join("x.png"), &map).unwrap();
    tga.save(src.join("x.tga")).unwrap();
    let line = w.expect("error[collision]");
    assert!(line.contains("x.png") && line.contains("x.tga"), "{line}");
    let lines = w.drain(Duration::from_millis(1500));
    assert!(
        !lines
            .iter()
            .any(|l| l.starts_with("baked") && l.contains("x.")),
        "a colliding input was baked: {lines:?}"
    );
    assert!(!out.join("x.lean1.dds").exists());
    // Resolved: the other one bakes on its next save.
    std::fs::remove_file(src.join("x.tga")).unwrap();
    std::fs::write(src.join("x.png"), &map).unwrap();
    let line = w.expect("baked");
    assert!(line.contains("x.png"), "{line}");

    // A FIFO named like a map: refused at once, the watch goes on.
    #[cfg(unix)]
    {
        let fifo = src.join("pipe.png");
        let c = std::ffi::CString::new(fifo.as_os_str().as_encoded_bytes()).unwrap();
        // SAFETY: a valid NUL-terminated path.
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o644) }, 0);
        let line = w.expect("error[");
        assert!(
            line.contains("pipe.png") && line.contains("regular file"),
            "{line}"
        );
        std::fs::remove_file(&fifo).unwrap();
    }

    // The folder renamed away and made again: said, and watched again.
    std::fs::rename(&src, dir.path().join("moved")).unwrap();
    w.expect("warning[watch]");
    std::fs::create_dir(&src).unwrap();
    w.expect("note:");
    std::fs::write(src.join("fresh.png"), &map).unwrap();
    let line = w.expect("baked");
    assert!(line.contains("fresh.png"), "{line}");
    assert_eq!(w.interrupt(), 0, "Ctrl-C answered");
}

#[test]
fn quiet_watch_prints_no_start_and_stop_lines() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("n.png");
    std::fs::copy(shared("normal_maps/water_normals.png"), &input).unwrap();
    let (l1, l2) = (dir.path().join("a.dds"), dir.path().join("b.dds"));
    let w = Watcher::start(&[
        input.as_os_str(),
        "-o".as_ref(),
        l1.as_os_str(),
        l2.as_os_str(),
        "-q".as_ref(),
    ]);
    let deadline = Instant::now() + TIMEOUT;
    while !dir.path().join("a.dds.json").exists() {
        assert!(Instant::now() < deadline, "the first bake did not happen");
        std::thread::sleep(Duration::from_millis(50));
    }
    let early = w.drain(Duration::from_millis(700));
    let Watcher { mut child, lines } = w;
    let pid = child.id().to_string();
    assert!(
        Command::new("kill")
            .args(["-INT", &pid])
            .status()
            .unwrap()
            .success()
    );
    assert_eq!(child.wait().unwrap().code(), Some(0));
    // The reader thread ends at the end of stderr, which closes the channel.
    let all: Vec<String> = early.into_iter().chain(lines.iter()).collect();
    assert!(
        !all.iter().any(|l| l.starts_with("watching")
            || l.starts_with("stopped")
            || l.starts_with("baked")),
        "-q printed {all:?}"
    );
}

fn grey_png(path: &Path, n: u32, value: u8) {
    image::GrayImage::from_pixel(n, n, image::Luma([value]))
        .save(path)
        .unwrap();
}

#[test]
fn a_saved_roughness_map_rebakes_the_file_that_reads_it() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::create_dir(d.join("maps")).unwrap();
    let input = d.join("n.png");
    std::fs::copy(shared("normal_maps/water_normals.png"), &input).unwrap();
    // The roughness map in another folder than the normal map's.
    let rough = d.join("maps/r.png");
    grey_png(&rough, 512, 100);
    let (n, r) = (d.join("n.dds"), d.join("r.dds"));
    let sidecar = d.join("n.dds.json");
    let w = Watcher::start(&[
        input.as_os_str(),
        "--assume-linear".as_ref(),
        "--layout".as_ref(),
        "roughness".as_ref(),
        "--roughness".as_ref(),
        rough.as_os_str(),
        "-o".as_ref(),
        n.as_os_str(),
        r.as_os_str(),
    ]);
    w.expect("baked");
    w.expect("watching");
    let base_hash = |p: &Path| {
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap();
        v["roughness_input"]["sha256"].as_str().unwrap().to_string()
    };
    assert_eq!(base_hash(&sidecar), sha_of(&std::fs::read(&rough).unwrap()));
    grey_png(&rough, 512, 200);
    w.expect("baked");
    assert_eq!(
        base_hash(&sidecar),
        sha_of(&std::fs::read(&rough).unwrap()),
        "the new roughness map was baked"
    );
    assert_eq!(w.interrupt(), 0);
}

#[test]
fn a_folder_watch_says_what_it_skips_and_an_explicit_pattern_wins() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (src, out) = (d.join("src"), d.join("out"));
    std::fs::create_dir(&src).unwrap();
    let map = std::fs::read(shared("normal_maps/water_normals.png")).unwrap();
    std::fs::write(src.join("rock.normal.png"), &map).unwrap();
    std::fs::write(src.join("sand.png"), &map).unwrap();
    grey_png(&src.join("r.png"), 512, 90);
    // No pattern: the output-like name is skipped, once, with the reason; so is the
    // roughness map every bake reads; editing the map re-bakes the normal map.
    let w = Watcher::start(&[
        src.as_os_str(),
        "--assume-linear".as_ref(),
        "--out-dir".as_ref(),
        out.as_os_str(),
        "--layout".as_ref(),
        "roughness".as_ref(),
        "--roughness".as_ref(),
        src.join("r.png").as_os_str(),
    ]);
    let mut lines = w.until("watching");
    lines.extend(w.drain(Duration::from_millis(500)));
    let notes: Vec<&String> = lines
        .iter()
        .filter(|l| l.starts_with("note: skipping"))
        .collect();
    assert!(
        notes
            .iter()
            .any(|l| l.contains("rock.normal.png") && l.contains("--pattern")),
        "{lines:?}"
    );
    assert!(
        notes
            .iter()
            .any(|l| l.contains("r.png") && l.contains("base roughness")),
        "{lines:?}"
    );
    assert!(out.join("sand.normal.dds").exists());
    assert!(
        !out.join("r.normal.dds").exists(),
        "the roughness map is not a normal map"
    );
    assert!(!out.join("rock.normal.normal.dds").exists());
    grey_png(&src.join("r.png"), 512, 180);
    let baked = w.expect("baked");
    assert!(baked.contains("sand.png"), "{baked}");
    let again = w.drain(Duration::from_millis(800));
    assert!(
        !again
            .iter()
            .any(|l| l.contains("note: skipping") && l.contains("r.png")),
        "said once: {again:?}"
    );
    assert_eq!(w.interrupt(), 0);

    // An explicit pattern bakes the name batch mode bakes.
    let w = Watcher::start(&[
        src.as_os_str(),
        "--assume-linear".as_ref(),
        "--out-dir".as_ref(),
        out.as_os_str(),
        "--pattern".as_ref(),
        "*.normal.png".as_ref(),
    ]);
    let baked = w.expect("baked");
    assert!(baked.contains("rock.normal.png"), "{baked}");
    w.expect("watching");
    assert!(out.join("rock.normal.lean1.dds").exists());
    assert_eq!(w.interrupt(), 0);
}
