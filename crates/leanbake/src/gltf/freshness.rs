//! Whether an asset's output is up to date: the id of an asset bake (of every file read, the
//! options and this version) and the digests of the files written beside it, recorded in the
//! new asset's `asset.extras.leanbake` and checked by `--skip-unchanged`.

use std::path::{Path, PathBuf};

use lean_format::bake_id::BakeId;
use serde_json::json;

use super::GltfOptions;
use super::asset::Asset;
use super::rewrite::Written;
use crate::bake;

/// The id of an asset bake: of every file read (their SHA-256s in order), the options that
/// decide the output, and this version.
pub(super) fn asset_id(read: &[PathBuf], opts: &GltfOptions) -> BakeId {
    let mut all = String::new();
    for path in read {
        // A file that cannot be read fails the bake later, with what it is for.
        match lean_core::input::read_input(path) {
            Ok(bytes) => all.push_str(&crate::bake::input_hash(&bytes)),
            Err(_) => all.push_str("unreadable"),
        }
    }
    let record = json!({"gltf": 1, "format": "uastc", "zstd": opts.zstd}).to_string();
    BakeId::derive(
        &crate::bake::input_hash(all.as_bytes()),
        &record,
        &bake::generator(),
    )
}

/// Record in the new asset's `asset.extras.leanbake` the bake id and the SHA-256 of every file
/// written beside it, which [`up_to_date`] checks.
pub(super) fn stamp(asset: &mut Asset, id: &BakeId, out_dir: &Path, files: &[Written]) {
    let mut digests = serde_json::Map::new();
    for (f, sha) in files {
        let rel = f.strip_prefix(out_dir).unwrap_or(f);
        digests.insert(rel.to_string_lossy().into_owned(), sha.clone().into());
    }
    let extras = &mut asset.json["asset"]["extras"];
    if extras.is_null() {
        *extras = json!({});
    }
    if let Some(extras) = extras.as_object_mut() {
        extras.insert(
            "leanbake".into(),
            json!({"bakeId": id.to_hex(), "generator": bake::generator(), "files": digests}),
        );
    }
}

/// Whether `output` is an asset this bake would write: it carries `id`, and every file it
/// lists beside it holds the bytes it was written with.
pub(super) fn up_to_date(output: &Path, id: &BakeId) -> bool {
    let Ok(done) = Asset::read(output) else {
        return false;
    };
    let stamp = &done.json["asset"]["extras"]["leanbake"];
    if stamp["bakeId"].as_str() != Some(&id.to_hex()) {
        return false;
    }
    let Some(files) = stamp["files"].as_object() else {
        return false;
    };
    files.iter().all(|(rel, sha)| {
        lean_core::input::read_input(&done.dir().join(rel))
            .is_ok_and(|b| Some(crate::bake::input_hash(&b).as_str()) == sha.as_str())
    })
}
