//! The seal: a digest of every field of a sidecar but itself, so that an edit of any field a
//! reader unpacks with makes the bake `corrupt` (docs/FORMATS.md, "Seal").

use std::path::Path;

use lean_core::{Error, Result};

/// The generator of sidecars written before seals: theirs verify without one.
pub const UNSEALED_GENERATOR: &str = "leanbake 0.1.0";

/// The seal of a sidecar's fields (given as JSON without the `seal` field): SHA-256 of their
/// canonical text (keys sorted at every depth, no white space, numbers as serde_json writes
/// them), the first 16 bytes in hex. The textures' digests and the bake id are among the
/// fields, so a sealed sidecar binds everything a reader unpacks with to the textures.
pub fn seal(fields: &serde_json::Value) -> String {
    use sha2::{Digest, Sha256};
    let mut text = String::new();
    canonical(fields, &mut text);
    let digest = Sha256::digest(format!("leanbake sidecar seal 1\n{text}").as_bytes());
    digest[..16].iter().map(|b| format!("{b:02x}")).collect()
}

fn canonical(v: &serde_json::Value, out: &mut String) {
    use serde_json::Value;
    match v {
        Value::Object(map) => {
            let mut keys: Vec<&String> = map.keys().collect();
            keys.sort();
            out.push('{');
            for (i, k) in keys.into_iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                out.push_str(&Value::String(k.clone()).to_string());
                out.push(':');
                canonical(&map[k], out);
            }
            out.push('}');
        }
        Value::Array(items) => {
            out.push('[');
            for (i, item) in items.iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                canonical(item, out);
            }
            out.push(']');
        }
        other => out.push_str(&other.to_string()),
    }
}

/// The seal `text` (a sidecar as serialised, with no `seal` field) calls for. Through the
/// text, as the file holds it: `to_value` would widen an f32 field to the f64 it converts
/// to, which the file's shortest f32 digits do not parse back to.
pub(super) fn of_text(text: &str) -> String {
    seal(&serde_json::from_str(text).expect("serde_json reads what it writes"))
}

/// Check the seal of a sidecar as read (any schema version): `corrupt` where it does not
/// match the other fields (one was edited), or is missing from a sidecar of a generator
/// that seals. Checked on the fields as the file holds them, before any conversion.
pub(super) fn check(fields: &serde_json::Value, path: &Path) -> Result<()> {
    let mut unsealed = fields.clone();
    let found = unsealed
        .as_object_mut()
        .and_then(|o| o.remove("seal"))
        .map(|s| s.as_str().map(str::to_string));
    let generator = fields.get("generator").and_then(|g| g.as_str());
    match found {
        Some(Some(s)) if s == seal(&unsealed) => Ok(()),
        Some(_) => Err(Error::input(
            "corrupt",
            "the sidecar was edited after its bake: its fields do not match its seal",
        )
        .with_path(path)),
        None if generator == Some(UNSEALED_GENERATOR) => Ok(()),
        None => Err(Error::input(
            "corrupt",
            format!(
                "the sidecar has no seal, but its generator ({}) writes one: it was edited",
                generator.unwrap_or("none named")
            ),
        )
        .with_path(path)),
    }
}
