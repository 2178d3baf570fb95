//! Every `--json` report the command line prints matches docs/REPORTS.md: each is read into
//! types written here from that schema (not the baker's own types), refusing unknown fields,
//! so a field added, renamed or dropped without the schema fails.

mod common;

use std::collections::BTreeMap;
use std::path::PathBuf;

use common::*;
use serde::Deserialize;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Error {
    code: String,
    file: Option<PathBuf>,
    message: String,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Finding {
    code: String,
    severity: String,
    message: String,
    remedy: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Batch {
    version: String,
    ok: usize,
    failed: usize,
    skipped: usize,
    files: Vec<File>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    input: PathBuf,
    ok: bool,
    report: Option<Report>,
    error: Option<Error>,
    findings: Vec<Finding>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(dead_code)] // read to check the schema; not every field is asserted
struct Report {
    input: PathBuf,
    layout: String,
    textures: Vec<PathBuf>,
    lean1: PathBuf,
    lean2: Option<PathBuf>,
    sidecar: PathBuf,
    bake_id: String,
    skipped: bool,
    width: u32,
    height: u32,
    levels: u32,
    format: String,
    scale: f32,
    max_supported_power: Option<f64>,
    max_covariance_error: Option<f64>,
    max_roughness_error: Option<f64>,
    counts: BTreeMap<String, u64>,
    findings: Vec<Finding>,
    timings: BTreeMap<String, f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Verify {
    version: String,
    ok: usize,
    failed: usize,
    pairs: Vec<Pair>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Pair {
    lean1: PathBuf,
    ok: bool,
    bake_id: Option<String>,
    error: Option<Error>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct AnalyzeFailure {
    version: String,
    ok: bool,
    input: PathBuf,
    error: Error,
    findings: Vec<Finding>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(dead_code)]
struct Analyze {
    input: String,
    base_power: f64,
    max_error: f64,
    levels: Vec<serde_json::Value>,
    timing: BTreeMap<String, serde_json::Value>,
    recommendation: Option<serde_json::Value>,
    decode: BTreeMap<String, f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Stop {
    version: String,
    ok: bool,
    exit_code: u8,
    error: Error,
}

fn parse<T: serde::de::DeserializeOwned>(out: &Output) -> T {
    serde_json::from_str(&out.stdout)
        .unwrap_or_else(|e| panic!("{e}: {}\nstderr: {}", out.stdout, out.stderr))
}

const TIMINGS: [&str; 6] = [
    "read_decode_ms",
    "validate_ms",
    "mip_ms",
    "pack_ms",
    "write_ms",
    "total_ms",
];

#[test]
fn every_json_report_follows_the_documented_schema() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let water = shared("normal_maps/water_normals.png");
    let bad = d.join("bad.png");
    std::fs::write(&bad, b"\x89PNG\r\n\x1a\nnot really").unwrap();
    let os = |p: &std::path::Path| p.as_os_str().to_owned();

    // A batch with one good and one broken input, baked twice (the second skips).
    let out_dir = d.join("out");
    let batch = |extra: &[&str]| {
        let mut args = vec![
            os(&water),
            os(&bad),
            "--out-dir".into(),
            os(&out_dir),
            "--json".into(),
            "--assume-linear".into(),
        ];
        args.extend(extra.iter().map(std::ffi::OsString::from));
        leanbake(&args.iter().map(|a| a.as_os_str()).collect::<Vec<_>>())
    };
    for (round, extra) in [(0, &[][..]), (1, &["--skip-unchanged"][..])] {
        let out = batch(extra);
        assert_eq!(out.code, 1, "one input failed: {}", out.stderr);
        let r: Batch = parse(&out);
        assert_eq!(r.version, env!("CARGO_PKG_VERSION"));
        assert_eq!((r.ok, r.failed, r.skipped), (1, 1, round));
        assert_eq!(r.files.len(), 2);
        let (good, broken) = (&r.files[0], &r.files[1]);
        assert!(good.ok && good.error.is_none() && good.input == water);
        let rep = good.report.as_ref().unwrap();
        assert_eq!(
            (rep.width, rep.height, rep.format.as_str()),
            (512, 512, "rgba16f")
        );
        assert_eq!(rep.skipped, round == 1);
        assert_eq!(rep.bake_id.len(), 32);
        assert_eq!(rep.counts.len(), 7, "{:?}", rep.counts);
        assert!(
            TIMINGS.iter().all(|t| rep.timings.contains_key(*t)),
            "{:?}",
            rep.timings
        );
        assert!(!broken.ok && broken.report.is_none());
        let e = broken.error.as_ref().unwrap();
        assert!(!e.code.is_empty() && !e.message.is_empty() && e.file.is_none());
        for f in good.findings.iter().chain(&broken.findings) {
            assert!(["note", "warning", "error"].contains(&f.severity.as_str()));
            assert!(!f.code.is_empty() && !f.message.is_empty());
            if let Some(r) = &f.remedy {
                assert!(
                    [
                        "assume-linear",
                        "decode-srgb",
                        "from-height",
                        "y-down",
                        "y-up"
                    ]
                    .contains(&r.as_str())
                );
            }
        }
    }

    // The roughness layout's report: its own storage figure, not the pair's, then skipped
    // from its sidecar with the same fields.
    for round in 0..2 {
        let mut extra = vec!["--layout", "roughness", "--base-roughness", "0.4"];
        if round == 1 {
            extra.push("--skip-unchanged");
        }
        let out = batch(&extra);
        let r: Batch = parse(&out);
        let rep = r.files[0].report.as_ref().unwrap();
        assert_eq!(rep.layout, "roughness");
        assert_eq!(rep.skipped, round == 1);
        assert!(
            rep.lean1.ends_with("water_normals.normal.dds"),
            "{:?}",
            rep.lean1
        );
        assert!(
            rep.lean2
                .as_ref()
                .is_some_and(|p| p.ends_with("water_normals.roughness.dds"))
        );
        assert_eq!(
            rep.textures,
            [rep.lean1.clone(), rep.lean2.clone().unwrap()],
            "the textures in role order"
        );
        assert!(rep.max_roughness_error.is_some_and(|e| e < 1e-3), "{rep:?}");
        assert_eq!(
            (rep.max_supported_power, rep.max_covariance_error),
            (None, None)
        );
        assert_eq!(rep.bake_id.len(), 32);
    }

    // verify: one consistent pair, one whose lean2 another bake replaced.
    let lean1 = out_dir.join("water_normals.lean1.dds");
    let out = leanbake(&["verify".as_ref(), lean1.as_os_str(), "--json".as_ref()]);
    assert_eq!(out.code, 0, "{}", out.stderr);
    let v: Verify = parse(&out);
    assert_eq!(v.version, env!("CARGO_PKG_VERSION"));
    assert_eq!((v.ok, v.failed), (1, 0));
    assert!(v.pairs[0].ok && v.pairs[0].bake_id.as_ref().is_some_and(|i| i.len() == 32));
    assert_eq!(v.pairs[0].lean1, lean1);
    let other = d.join("other");
    std::fs::create_dir(&other).unwrap();
    let out = leanbake(&[
        shared("normal_maps/scifi_1_normal.png").as_os_str(),
        "-o".as_ref(),
        other.join("x.dds").as_os_str(),
        out_dir.join("water_normals.lean2.dds").as_os_str(),
        "-q".as_ref(),
        "--assume-linear".as_ref(),
    ]);
    assert_eq!(out.code, 0, "{}", out.stderr);
    let out = leanbake(&["verify".as_ref(), lean1.as_os_str(), "--json".as_ref()]);
    assert_eq!(out.code, 1, "{}", out.stderr);
    let v: Verify = parse(&out);
    assert_eq!((v.ok, v.failed), (0, 1));
    let e = v.pairs[0].error.as_ref().unwrap();
    assert!(!v.pairs[0].ok && v.pairs[0].bake_id.is_none());
    assert!(e.file.is_some() && !e.message.is_empty(), "{e:?}");

    // analyze: a report, and a failure.
    let out = leanbake(&[
        "analyze".as_ref(),
        water.as_os_str(),
        "--json".as_ref(),
        "--samples".as_ref(),
        "64".as_ref(),
    ]);
    assert_eq!(out.code, 0, "{}", out.stderr);
    let a: Analyze = parse(&out);
    assert!(!a.levels.is_empty() && !a.timing.is_empty());
    let out = leanbake(&["analyze".as_ref(), bad.as_os_str(), "--json".as_ref()]);
    assert_eq!(out.code, 1, "{}", out.stderr);
    let a: AnalyzeFailure = parse(&out);
    assert!(!a.ok && a.input == bad && !a.error.code.is_empty() && a.findings.is_empty());
    assert_eq!(a.version, env!("CARGO_PKG_VERSION"));

    // A usage error and a command-line parse error stop before any file.
    for args in [
        vec![os(&water), "--json".into(), "--scale".into(), "0".into()],
        vec![os(&water), "--json".into(), "--no-such-flag".into()],
    ] {
        let out = leanbake(&args.iter().map(|a| a.as_os_str()).collect::<Vec<_>>());
        assert_eq!(out.code, 2, "{}", out.stderr);
        let s: Stop = parse(&out);
        assert!(!s.ok && s.exit_code == 2 && s.error.code == "parameter");
        assert_eq!(s.version, env!("CARGO_PKG_VERSION"));
    }
}
