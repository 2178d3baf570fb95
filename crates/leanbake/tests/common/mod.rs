//! Helpers shared by the leanbake integration tests.
#![allow(dead_code)]

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::Command;

/// A file from the shared test data beside the repository (`../shared/data`).
pub fn shared(rel: &str) -> PathBuf {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data")
        .join(rel);
    assert!(
        p.exists(),
        "test data {} is missing: these tests need ../shared/data beside the repository",
        p.display()
    );
    p
}

pub struct Output {
    pub code: i32,
    pub stdout: String,
    pub stderr: String,
}

/// Run the built `leanbake` binary.
pub fn leanbake(args: &[&OsStr]) -> Output {
    let out = Command::new(env!("CARGO_BIN_EXE_leanbake"))
        .args(args)
        .output()
        .expect("run leanbake");
    Output {
        code: out.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

/// Bake `input` quietly into `outs` with the flags `extra`, which must succeed.
pub fn bake_ok(input: &Path, outs: &[PathBuf], extra: &[&str]) {
    let mut args: Vec<&OsStr> = vec![input.as_os_str(), OsStr::new("-q")];
    args.extend(extra.iter().map(OsStr::new));
    args.push(OsStr::new("-o"));
    args.extend(outs.iter().map(|p| p.as_os_str()));
    let out = leanbake(&args);
    assert_eq!(out.code, 0, "{extra:?}: {}", out.stderr);
}

/// No staged temporary survives a bake, failed or not.
pub fn assert_no_temporaries(dir: &Path) {
    for e in std::fs::read_dir(dir).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().into_owned();
        assert!(
            !name.contains(leanbake::atomic::TEMP_MARKER),
            "temporary left behind: {name}"
        );
    }
}

/// Where `.ci/run` installs the Python readers the tests drive (or `LEANSSS_PYTHONPATH`),
/// if python can run `import IMPORTS` there. Where it cannot, the test is skipped loudly on
/// a developer machine (`install` says how to get `what`) and fails under CI.
pub fn python_with(imports: &str, what: &str, install: &str) -> Option<PathBuf> {
    let p = std::env::var_os("LEANSSS_PYTHONPATH")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target/python"));
    let ok = Command::new("python3")
        .args(["-c", &format!("import {imports}")])
        .env("PYTHONPATH", &p)
        .status()
        .is_ok_and(|s| s.success());
    if ok {
        return Some(p);
    }
    if std::env::var_os("CI").is_some() {
        panic!("python3 or {what} is missing (.ci/run installs it into target/python)");
    }
    eprintln!("SKIPPED: {what} is missing ({install})");
    None
}

/// Run `tests/support/SCRIPT` on `files` with the readers of `python`: its JSON list, one
/// entry per file.
pub fn python_json(script: &str, python: &Path, files: &[PathBuf]) -> Vec<serde_json::Value> {
    let script = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/support")
        .join(script);
    let out = Command::new("python3")
        .arg(script)
        .args(files)
        .env("PYTHONPATH", python)
        .output()
        .expect("run python3");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

/// ktx-parse's entry point, where `.ci/run` installs it (or `LEANSSS_KTX_PARSE`).
pub fn ktx_parse() -> Option<PathBuf> {
    let p = std::env::var_os("LEANSSS_KTX_PARSE")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../../target/node/node_modules/ktx-parse/dist/index.mjs")
        });
    let node = Command::new("node").arg("--version").output().is_ok();
    (node && p.exists()).then_some(p)
}

/// What ktx-parse read from `files`.
pub fn parsed(parser: &Path, files: &[PathBuf]) -> Vec<serde_json::Value> {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/support/ktx_dump.mjs");
    let out = Command::new("node")
        .arg(script)
        .arg(parser)
        .args(files)
        .output()
        .expect("run node");
    assert!(
        out.status.success(),
        "ktx-parse refused the files: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice::<Vec<serde_json::Value>>(&out.stdout).unwrap()
}

/// Bytes from the hex text ktx_dump.mjs prints them as.
pub fn unhex(s: &str) -> Vec<u8> {
    (0..s.len() / 2)
        .map(|i| u8::from_str_radix(&s[2 * i..2 * i + 2], 16).unwrap())
        .collect()
}
