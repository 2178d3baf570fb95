//! The KTX2 reader against a sample of the Khronos conformance suite (`../shared/data/peers/
//! ktx2-cts`, its README says what a reader must do with each file): every file that breaks
//! a rule is refused, quickly and without a panic; every valid 2D file of a texel type
//! leanbake reads is read, with the levels and size its name and header say; every other
//! valid file is `unsupported-format`, never `corrupt`.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

fn suite(folder: &str) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/peers/ktx2-cts")
        .join(folder);
    assert!(
        dir.is_dir(),
        "{} is missing: these tests need ../shared/data beside the repository",
        dir.display()
    );
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "ktx2"))
        .collect();
    files.sort();
    assert!(files.len() > 20, "{}: too few files", dir.display());
    files
}

/// Read a file through every entry point a user reaches: the whole-texture reader, the
/// header description and the bake-id reader. None may panic or take long.
fn read_all(path: &Path) -> lean_core::Result<lean_format::LoadedTexture> {
    let start = Instant::now();
    let result = std::panic::catch_unwind(|| {
        let described = lean_format::describe::describe(path);
        let _ = lean_format::read_bake_id(path);
        let read = lean_format::read_texture(path);
        if read.is_ok() {
            assert!(
                described.is_ok(),
                "{}: read but not described",
                path.display()
            );
        }
        read
    })
    .unwrap_or_else(|_| panic!("{}: the reader panicked", path.display()));
    assert!(
        start.elapsed() < Duration::from_secs(1),
        "{}: took {:?}",
        path.display(),
        start.elapsed()
    );
    result
}

/// The texel types leanbake writes, as the suite's file names spell their vkFormats.
const SUPPORTED: [&str; 8] = [
    "R16G16B16A16_SFLOAT",
    "R32G32B32A32_SFLOAT",
    "R16G16B16A16_UNORM",
    "R8G8B8A8_UNORM",
    "R16_SFLOAT",
    "R32_SFLOAT",
    "R16_UNORM",
    "R8_UNORM",
];

#[test]
fn every_file_that_breaks_a_rule_is_refused() {
    let (mut refused, mut read) = (0, Vec::new());
    for path in suite("invalid") {
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let result = read_all(&path);
        if name.contains("__warning_") {
            continue; // valid files with a questionable field: either answer is right
        }
        match result {
            Ok(_) => read.push(name),
            Err(e) => {
                let text = e.to_string();
                assert!(
                    text.contains(&name) && !e.code().is_empty(),
                    "{name}: the refusal must name the file: {text}"
                );
                refused += 1;
            }
        }
    }
    assert!(
        read.is_empty(),
        "read, though each breaks the rule its name gives: {read:#?}"
    );
    assert!(refused > 200, "only {refused} files refused");
}

#[test]
fn valid_2d_files_of_supported_types_are_read_and_the_rest_are_unsupported() {
    let (mut read, mut refused) = (0, Vec::new());
    for path in suite("valid") {
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let format = SUPPORTED.iter().find(|f| {
            name.strip_prefix("valid_")
                .is_some_and(|rest| rest.starts_with(&format!("{f}_")))
        });
        let plain_2d = name.ends_with("_2D_MIP.ktx2")
            || name.ends_with("_2D.ktx2")
            || name.ends_with("_2D_ZSTD_9.ktx2");
        match (format, plain_2d, read_all(&path)) {
            (Some(_), true, Ok(t)) => {
                let d = lean_format::describe::describe(&path).unwrap();
                let (w, h) = (d.facts.width, d.facts.height);
                assert_eq!(t.levels.len() as u32, d.facts.levels, "{name}");
                for (k, (lw, lh, bytes)) in t.levels.iter().enumerate() {
                    let want = (
                        lean_core::mip::level_size(w, k as u32),
                        lean_core::mip::level_size(h, k as u32),
                    );
                    assert_eq!((*lw, *lh), want, "{name} level {k}");
                    assert_eq!(
                        bytes.len(),
                        lean_core::storage::level_bytes(t.format, t.channels, t.block, want),
                        "{name} level {k}"
                    );
                }
                if name.contains("_MIP") {
                    assert!(t.levels.len() > 1, "{name}: a MIP file read as one level");
                }
                read += 1;
            }
            (Some(_), true, Err(e)) => refused.push(format!("{name}: {e}")),
            // Named by what it tests, not by its type: read or unsupported, never corrupt.
            (None, _, Ok(_)) if !name.starts_with("valid_") => read += 1,
            (_, _, Ok(_)) => panic!("{name}: read, but leanbake does not handle it"),
            (_, _, Err(e)) => assert_eq!(e.code(), "unsupported-format", "{name}: {e}"),
        }
    }
    assert!(
        refused.is_empty(),
        "supported 2D files refused: {refused:#?}"
    );
    assert!(read >= 8, "only {read} valid files read");
}
