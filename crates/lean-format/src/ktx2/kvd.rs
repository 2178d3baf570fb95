//! Key-value data: the bake id and the sidecar's essentials as `leanbake.*` entries, written
//! sorted as the specification asks, and parsed back with its reserved keys checked.

use lean_core::Result;

use super::{ID_KEY, Ktx2Options, corrupt, u32_at, unsupported};
use crate::bake_id::BakeId;

/// The key-value data: every entry `length, key NUL value NUL, padding to 4`, sorted by key.
pub(super) fn key_value_data(id: &BakeId, options: &Ktx2Options) -> Vec<u8> {
    let mut entries: Vec<(String, String)> = options.metadata.clone();
    if !options.writer.is_empty() {
        entries.push(("KTXwriter".into(), options.writer.clone()));
    }
    // Rows are stored top to bottom: right, down.
    entries.push(("KTXorientation".into(), "rd".into()));
    entries.push((ID_KEY.into(), id.to_hex()));
    entries.sort_by(|a, b| a.0.as_bytes().cmp(b.0.as_bytes()));
    let mut out = Vec::new();
    for (key, value) in entries {
        let len = key.len() + 1 + value.len() + 1;
        out.extend_from_slice(&(len as u32).to_le_bytes());
        out.extend_from_slice(key.as_bytes());
        out.push(0);
        out.extend_from_slice(value.as_bytes());
        out.push(0);
        out.resize(out.len().next_multiple_of(4), 0);
    }
    out
}

/// The key-value entries of a key-value block, values without their terminating NUL,
/// checked against the specification's rules (section 3.11 and the `KTX` keys of 3.12):
/// keys UTF-8, unique and sorted by their bytes; keys starting with `KTX` or `ktx` only the
/// specification's, with the values it allows. A 2D texture's `KTXorientation` other than
/// `rd` (rows top to bottom) and `KTXcubemapIncomplete` are `unsupported-format`.
pub(super) fn entries(kvd: &[u8]) -> Result<Vec<(String, Vec<u8>)>> {
    let mut out: Vec<(String, Vec<u8>)> = Vec::new();
    let mut at = 0;
    while at + 4 <= kvd.len() {
        let len = u32_at(kvd, at)? as usize;
        let entry = kvd
            .get(at + 4..at + 4 + len)
            .ok_or_else(|| corrupt("KTX2 key-value entry runs past its block"))?;
        let nul = entry
            .iter()
            .position(|&c| c == 0)
            .ok_or_else(|| corrupt("KTX2 key without its NUL"))?;
        let key = std::str::from_utf8(&entry[..nul])
            .map_err(|_| corrupt("KTX2 key is not UTF-8"))?
            .to_string();
        if nul == 0 {
            return Err(corrupt("KTX2 key-value entry with an empty key"));
        }
        if let Some((last, _)) = out.last()
            && last.as_bytes() >= key.as_bytes()
        {
            return Err(corrupt(format!(
                "KTX2 keys out of order or repeated: '{key}' after '{last}'"
            )));
        }
        let raw = &entry[nul + 1..];
        check_reserved(&key, raw)?;
        let mut value = raw.to_vec();
        if value.last() == Some(&0) {
            value.pop();
        }
        out.push((key, value));
        at = (at + 4 + len).next_multiple_of(4);
    }
    check_writer(&out)?;
    Ok(out)
}

/// The specification's rules for the keys it reserves (`KTX...`, and no other `ktx...`).
pub(super) fn check_reserved(key: &str, raw: &[u8]) -> Result<()> {
    let text = || -> Result<&str> {
        let Some((&0, body)) = raw.split_last() else {
            return Err(corrupt(format!("KTX2 {key} value without its NUL")));
        };
        std::str::from_utf8(body).map_err(|_| corrupt(format!("KTX2 {key} value is not UTF-8")))
    };
    match key {
        "KTXorientation" => match text()? {
            "rd" => Ok(()),
            o if o.len() == 2
                && matches!(o.as_bytes()[0], b'r' | b'l')
                && matches!(o.as_bytes()[1], b'd' | b'u') =>
            {
                Err(unsupported(format!(
                    "KTX2 orientation '{o}': leanbake reads rows top to bottom, left to right (rd)"
                )))
            }
            o => Err(corrupt(format!(
                "KTX2 KTXorientation '{o}' is not a 2D orientation"
            ))),
        },
        "KTXswizzle" => match text()? {
            s if s.len() == 4 && s.bytes().all(|c| b"rgba01".contains(&c)) => Ok(()),
            s => Err(corrupt(format!(
                "KTX2 KTXswizzle '{s}' (4 of r, g, b, a, 0, 1)"
            ))),
        },
        "KTXwriter" | "KTXwriterScParams" => text().map(|_| ()),
        "KTXglFormat" | "KTXdxgiFormat__" | "KTXmetalPixelFormat" => Err(corrupt(format!(
            "KTX2 {key} is only for vkFormat 0 (VK_FORMAT_UNDEFINED)"
        ))),
        "KTXcubemapIncomplete" => Err(unsupported(
            "KTX2 incomplete cube map: leanbake reads one 2D texture",
        )),
        "KTXmapRange" => Err(unsupported(
            "KTX2 values remapped by KTXmapRange: leanbake reads the stored values as they are",
        )),
        "KTXanimData" | "KTXastcDecodeMode" => Ok(()),
        k if k.len() >= 3 && k[..3].eq_ignore_ascii_case("ktx") => Err(corrupt(format!(
            "KTX2 key '{k}' is reserved by the specification but not one of its keys"
        ))),
        _ => Ok(()),
    }
}

/// `KTXwriterScParams` needs `KTXwriter` beside it.
pub(super) fn check_writer(entries: &[(String, Vec<u8>)]) -> Result<()> {
    let has = |k: &str| entries.iter().any(|(key, _)| key == k);
    if has("KTXwriterScParams") && !has("KTXwriter") {
        return Err(corrupt("KTX2 KTXwriterScParams without KTXwriter"));
    }
    Ok(())
}

pub(super) fn id_of(kvd: &[u8]) -> Result<Option<BakeId>> {
    Ok(entries(kvd)?
        .into_iter()
        .find(|(k, _)| k == ID_KEY)
        .and_then(|(_, v)| BakeId::from_hex(std::str::from_utf8(&v).ok()?)))
}
