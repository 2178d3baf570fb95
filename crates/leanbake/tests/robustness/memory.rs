//! Memory: the estimate bounds every layout's peak, and the budget refuses before decoding.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use lean_format::Container;

use crate::MEASURING;
use crate::common::*;
use crate::helpers::*;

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
pub(crate) fn peak_kib_of(args: &[&str]) -> (i64, i32) {
    let out = Command::new(std::env::current_exe().unwrap())
        .args(["--exact", "memory::peak_helper", "--ignored", "--nocapture"])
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

/// The memory budget must count what every path holds: for the roughness layout (its f64
/// chain, the export's band, level 1 encoded; with a constant, an ORM or a map base; in
/// every container, and in a DDS and a KTX2, whose levels go in opposite orders, so both
/// textures are encoded whole), the clean layout, uncompressed, zstd-compressed, in EXR and
/// block-compressed, and a pair of mixed containers (packed whole), the estimate is an upper
/// bound of the measured peak of a 4096^2 bake, and of a default bake at 4094^2, where the
/// pass keeps level 1; the LEAN pair in unorm at the map's own scale too. The streamed paths
/// of a constant base also stay within 1.5x the default bake's peak (docs/BENCHMARKS.md has
/// the ratios).
#[cfg(target_os = "linux")]
#[test]
fn the_memory_estimate_bounds_every_layouts_peak() {
    use lean_core::layout::Layout;
    use lean_core::mip::Precision;
    use lean_core::storage::{StorageFormat, TextureFormat};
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
    let base = input.to_path_buf();
    let orm = BakeOptions {
        roughness: Some(RoughnessBase::Orm(base.clone())),
        ..rough.clone()
    };
    let map = BakeOptions {
        roughness: Some(RoughnessBase::Map(base)),
        ..rough.clone()
    };
    // The map is its own ORM texture and roughness map: any image of its size is one.
    let i = input.to_str().unwrap().to_string();
    let cases: [Case; 15] = [
        (
            "lean (the default)",
            BakeOptions::default(),
            &[],
            vec![path("l1.dds"), path("l2.dds")],
            vec![Container::Dds, Container::Dds],
        ),
        // Unorm at the map's own scale: level 1's codes wait for the scale, its moments in a
        // scratch file.
        (
            "lean rgba8, the map's scale",
            BakeOptions {
                format: TextureFormat::Plain(StorageFormat::Rgba8Unorm),
                ..Default::default()
            },
            &["--format", "rgba8"],
            vec![path("u1.dds"), path("u2.dds")],
            vec![Container::Dds, Container::Dds],
        ),
        (
            "lean rgba16, the map's scale, KTX2 zstd",
            BakeOptions {
                format: TextureFormat::Plain(StorageFormat::Rgba16Unorm),
                zstd: Some(3),
                ..Default::default()
            },
            &["--format", "rgba16", "--zstd", "3"],
            vec![path("u1.ktx2"), path("u2.ktx2")],
            vec![Container::Ktx2, Container::Ktx2],
        ),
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
            "roughness, KTX2 zstd",
            BakeOptions {
                zstd: Some(3),
                ..rough.clone()
            },
            &[
                "--layout",
                "roughness",
                "--base-roughness",
                "0.4",
                "--zstd",
                "3",
            ],
            vec![path("n.ktx2"), path("r.ktx2")],
            vec![Container::Ktx2, Container::Ktx2],
        ),
        (
            "roughness, EXR",
            rough.clone(),
            &["--layout", "roughness", "--base-roughness", "0.4"],
            vec![path("n.exr"), path("r.exr")],
            vec![Container::Exr, Container::Exr],
        ),
        (
            "roughness, DDS and KTX2 (whole)",
            rough.clone(),
            &["--layout", "roughness", "--base-roughness", "0.4"],
            vec![path("n.dds"), path("r.ktx2")],
            vec![Container::Dds, Container::Ktx2],
        ),
        (
            "roughness, ORM base",
            orm,
            &["--layout", "roughness", "--orm", &i],
            vec![path("n.dds"), path("o.dds")],
            vec![Container::Dds, Container::Dds],
        ),
        (
            "roughness, map base",
            map,
            &["--layout", "roughness", "--roughness", &i],
            vec![path("n.dds"), path("r.dds")],
            vec![Container::Dds, Container::Dds],
        ),
        (
            "lean, mixed containers",
            BakeOptions::default(),
            &[],
            vec![path("a.dds"), path("b.exr")],
            vec![Container::Dds, Container::Exr],
        ),
        (
            "clean",
            clean.clone(),
            &["--layout", "clean"],
            vec![path("c.dds")],
            vec![Container::Dds],
        ),
        (
            "clean, KTX2 zstd",
            BakeOptions {
                zstd: Some(3),
                ..clean.clone()
            },
            &["--layout", "clean", "--zstd", "3"],
            vec![path("c.ktx2")],
            vec![Container::Ktx2],
        ),
        (
            "clean, EXR",
            clean.clone(),
            &["--layout", "clean"],
            vec![path("c.exr")],
            vec![Container::Exr],
        ),
        (
            "clean bc",
            bc(&clean),
            &["--layout", "clean", "--format", "bc"],
            vec![path("c.dds")],
            vec![Container::Dds],
        ),
    ];
    let mut default_peak = None;
    let mut measure = |input: &str, dims, (what, opts, flags, outs, containers): Case| {
        let mut args: Vec<&str> = vec![input, "-q", "--assume-linear"];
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
        let default = *default_peak.get_or_insert(peak);
        // Held whole on purpose: two textures, a chain's level 1, a second image's levels.
        let whole = ["whole", "mixed", "4094", "base"]
            .iter()
            .any(|w| what.contains(w));
        assert!(
            whole || 2 * peak <= 3 * default,
            "{what}: peak {peak} KiB, over 1.5x the default bake's {default} KiB"
        );
    };
    for case in cases {
        measure(&i, dims, case);
    }
    // 4094^2: level 1 is 2047 rows high, which the pass cannot hand over band by band, so
    // the chain keeps it (lean_core::pass::hands_level_one); the default pair's estimate
    // counts it there.
    let odd = d.join("odd.png");
    noise_png(&odd, 4094, 5);
    let odd_dims = lean_core::input::dimensions(&std::fs::read(&odd).unwrap(), &odd).unwrap();
    measure(
        odd.to_str().unwrap(),
        odd_dims,
        (
            "lean, 4094^2",
            BakeOptions::default(),
            &[],
            vec![path("odd1.dds"), path("odd2.dds")],
            vec![Container::Dds, Container::Dds],
        ),
    );
}

#[cfg(target_os = "linux")]
#[test]
fn exr_and_ktx2_bakes_peak_within_1_3x_the_dds_bake() {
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
    // Measured 1.11-1.14x for EXR (161 against 145 MiB) and 1.07-1.17x for KTX2 with zstd
    // (release and debug builds), level 1 waiting in a scratch file; 1.42x while it waited packed in memory, 1.87x before it was
    // packed in the pass, 6.4x before the streamed writer. KTX2 with zstd: 5.6x while its
    // pair was packed whole and compressed beside it.
    for (what, peak) in [("EXR", exr), ("KTX2", ktx2)] {
        assert!(
            peak as f64 <= 1.3 * dds as f64,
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
