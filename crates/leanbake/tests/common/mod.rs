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
