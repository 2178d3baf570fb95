//! A glTF 2.0 asset as read and written: its JSON kept as a tree (so that everything the
//! baker does not touch, extensions it does not know included, passes through as it was),
//! the GLB container's binary chunk, and the bytes of its images and buffers.

use std::borrow::Cow;
use std::path::{Path, PathBuf};

use lean_core::{Error, Result};
use serde_json::Value;

/// The largest asset file read (JSON or GLB): hostile or damaged headers are refused before
/// anything that large is allocated.
const MAX_ASSET_BYTES: u64 = 2 << 30;

/// `glTF`, `JSON`, `BIN\0` as GLB's little-endian words.
const GLB_MAGIC: u32 = 0x4654_6C67;
const CHUNK_JSON: u32 = 0x4E4F_534A;
const CHUNK_BIN: u32 = 0x004E_4942;

/// An asset read from a `.gltf` or `.glb` file.
pub struct Asset {
    pub path: PathBuf,
    pub json: Value,
    /// A GLB's binary chunk (buffer 0, the one without a `uri`).
    pub bin: Option<Vec<u8>>,
    pub glb: bool,
}

impl Asset {
    pub fn read(path: &Path) -> Result<Asset> {
        let fail = |m: String| Error::input("corrupt", m).with_path(path);
        let (file, len) = lean_format::io::open_regular(path).map_err(|e| e.with_path(path))?;
        if len > MAX_ASSET_BYTES {
            return Err(Error::input(
                "too-large",
                format!("the asset is {len} bytes, over the {MAX_ASSET_BYTES} this reads"),
            )
            .with_path(path));
        }
        let mut bytes = Vec::with_capacity(len as usize);
        std::io::Read::read_to_end(&mut std::io::Read::take(file, len), &mut bytes)
            .map_err(|e| Error::Io(e).with_path(path))?;
        let glb = bytes.len() >= 4 && u32_at(&bytes, 0) == Some(GLB_MAGIC);
        let (json, bin) = if glb {
            let (json, bin) = split_glb(&bytes).map_err(fail)?;
            (json.to_vec(), bin.map(<[u8]>::to_vec))
        } else {
            (bytes, None)
        };
        let json: Value = serde_json::from_slice(&json)
            .map_err(|e| fail(format!("the asset's JSON does not parse: {e}")))?;
        if !json.is_object() {
            return Err(fail("the asset's JSON is not an object".into()));
        }
        let version = json.pointer("/asset/version").and_then(Value::as_str);
        if version.is_none_or(|v| !v.starts_with("2.")) {
            return Err(Error::input(
                "unsupported-format",
                format!(
                    "asset.version is {}, not glTF 2.x",
                    version.unwrap_or("missing")
                ),
            )
            .with_path(path));
        }
        Ok(Asset {
            path: path.to_path_buf(),
            json,
            bin,
            glb,
        })
    }

    /// The folder the asset's relative URIs are resolved against.
    pub fn dir(&self) -> &Path {
        match self.path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        }
    }

    /// Every file the asset is made of: itself, then the buffers and images its relative
    /// URIs name (data URIs are in the asset; URLs are not read).
    pub fn resources(&self) -> Result<Vec<PathBuf>> {
        let mut files = vec![self.path.clone()];
        for (kind, list) in [("buffer", "buffers"), ("image", "images")] {
            for (i, entry) in self.array(list).iter().enumerate() {
                let Some(uri) = entry.get("uri").and_then(Value::as_str) else {
                    continue;
                };
                if uri.starts_with("data:") || uri.contains("://") {
                    continue;
                }
                let file = self.resolve(uri, &format!("{kind} {i}"))?;
                if !files.contains(&file) {
                    files.push(file);
                }
            }
        }
        Ok(files)
    }

    /// The JSON array `name` (empty if absent).
    pub fn array(&self, name: &str) -> &[Value] {
        self.json
            .get(name)
            .and_then(Value::as_array)
            .map_or(&[], Vec::as_slice)
    }

    /// An image's bytes and the extension its content type has (`png`, `jpg`), from its URI
    /// (a file beside the asset) or its buffer view; `what` names it in errors.
    pub fn image_bytes(&self, index: usize, what: &str) -> Result<(Vec<u8>, &'static str)> {
        let image = self
            .array("images")
            .get(index)
            .ok_or_else(|| self.invalid(format!("{what}: there is no image {index}")))?;
        let mime = image.get("mimeType").and_then(Value::as_str);
        let (bytes, ext) = if let Some(uri) = image.get("uri").and_then(Value::as_str) {
            let file = self.resolve(uri, what)?;
            let bytes = lean_core::input::read_input(&file)
                .map_err(|e| self.about(&format!("{what} ({uri})"), e))?;
            let ext = file
                .extension()
                .and_then(|e| e.to_str())
                .map(|e| e.to_ascii_lowercase());
            (bytes, ext)
        } else if let Some(view) = image.get("bufferView").and_then(Value::as_u64) {
            (self.view_bytes(view as usize, what)?.into_owned(), None)
        } else {
            return Err(self.invalid(format!(
                "{what}: image {index} has neither uri nor bufferView"
            )));
        };
        let ext = match (mime, ext.as_deref()) {
            (Some("image/png"), _) | (None, Some("png")) => "png",
            (Some("image/jpeg"), _) | (None, Some("jpg" | "jpeg")) => "jpg",
            (m, e) => {
                return Err(Error::input(
                    "unsupported-format",
                    format!(
                        "{what}: image {index} is {}, not PNG or JPEG",
                        m.or(e).unwrap_or("of no known type")
                    ),
                )
                .with_path(&self.path));
            }
        };
        Ok((bytes, ext))
    }

    /// The file a relative URI names. Data URIs and URLs are refused: the baker reads
    /// files.
    pub fn resolve(&self, uri: &str, what: &str) -> Result<PathBuf> {
        if uri.starts_with("data:") {
            return Err(Error::input(
                "unsupported-format",
                format!(
                    "{what} is a data URI: save the asset with its images as files or in a .glb"
                ),
            )
            .with_path(&self.path));
        }
        if uri.contains("://") {
            return Err(Error::input(
                "unsupported-format",
                format!("{what} is a URL ({uri}): the baker reads local files"),
            )
            .with_path(&self.path));
        }
        Ok(self.dir().join(percent_decode(uri)))
    }

    /// A buffer view's bytes.
    fn view_bytes(&self, index: usize, what: &str) -> Result<Cow<'_, [u8]>> {
        let view = self
            .array("bufferViews")
            .get(index)
            .ok_or_else(|| self.invalid(format!("{what}: there is no bufferView {index}")))?;
        let field = |k: &str| view.get(k).and_then(Value::as_u64);
        let buffer = field("buffer")
            .ok_or_else(|| self.invalid(format!("{what}: bufferView {index} has no buffer")))?;
        let (offset, length) = (
            field("byteOffset").unwrap_or(0),
            field("byteLength").unwrap_or(0),
        );
        let data = self.buffer_bytes(buffer as usize, what)?;
        let range = offset as usize..(offset + length) as usize;
        if data.get(range.clone()).is_none() {
            return Err(self.invalid(format!(
                "{what}: bufferView {index} reaches byte {} of a {}-byte buffer",
                range.end,
                data.len()
            )));
        }
        Ok(match data {
            Cow::Borrowed(b) => Cow::Borrowed(&b[range]),
            Cow::Owned(b) => Cow::Owned(b[range].to_vec()),
        })
    }

    /// A buffer's bytes: the GLB binary chunk, or the file its URI names.
    fn buffer_bytes(&self, index: usize, what: &str) -> Result<Cow<'_, [u8]>> {
        let buffer = self
            .array("buffers")
            .get(index)
            .ok_or_else(|| self.invalid(format!("{what}: there is no buffer {index}")))?;
        match buffer.get("uri").and_then(Value::as_str) {
            Some(uri) => {
                let file = self.resolve(uri, &format!("{what}: buffer {index}"))?;
                Ok(Cow::Owned(lean_core::input::read_input(&file)?))
            }
            None => match (&self.bin, index) {
                (Some(bin), 0) => Ok(Cow::Borrowed(bin)),
                _ => Err(self.invalid(format!(
                    "{what}: buffer {index} has no uri and no GLB chunk"
                ))),
            },
        }
    }

    /// `e` said of a part of the asset (`what`: a material's texture, a buffer), against the
    /// asset's path: the files the bake reads the part through are never named.
    pub fn about(&self, what: &str, e: Error) -> Error {
        Error::input(e.code(), format!("{what}: {}", e.message())).with_path(&self.path)
    }

    fn invalid(&self, message: String) -> Error {
        Error::input("corrupt", message).with_path(&self.path)
    }

    /// The asset as a GLB file: the JSON chunk (padded with spaces), then the binary chunk
    /// (padded with zeros), as the glTF specification lays them out.
    pub fn glb_bytes(&self) -> Vec<u8> {
        let mut json = serde_json::to_vec(&self.json).expect("JSON serialises");
        json.resize(json.len().next_multiple_of(4), b' ');
        let bin = self.bin.as_deref().map(|b| {
            let mut b = b.to_vec();
            b.resize(b.len().next_multiple_of(4), 0);
            b
        });
        let total = 12 + 8 + json.len() + bin.as_ref().map_or(0, |b| 8 + b.len());
        let mut out = Vec::with_capacity(total);
        for v in [GLB_MAGIC, 2, total as u32, json.len() as u32, CHUNK_JSON] {
            out.extend_from_slice(&v.to_le_bytes());
        }
        out.extend_from_slice(&json);
        if let Some(bin) = bin {
            out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
            out.extend_from_slice(&CHUNK_BIN.to_le_bytes());
            out.extend_from_slice(&bin);
        }
        out
    }
}

/// A GLB's JSON chunk and its binary chunk, if any, each checked against the file's length.
fn split_glb(b: &[u8]) -> std::result::Result<(&[u8], Option<&[u8]>), String> {
    let word = |at: usize| u32_at(b, at).ok_or("the GLB header is truncated".to_string());
    if word(4)? != 2 {
        return Err(format!("GLB version {} (this reads 2)", word(4)?));
    }
    if word(8)? as usize != b.len() {
        return Err(format!(
            "the GLB header says {} bytes, the file has {}",
            word(8)?,
            b.len()
        ));
    }
    let chunk = |at: usize| -> std::result::Result<(u32, &[u8], usize), String> {
        let len = word(at)? as usize;
        let kind = word(at + 4)?;
        let data = b.get(at + 8..at + 8 + len).ok_or(format!(
            "a GLB chunk of {len} bytes runs past the file's end"
        ))?;
        Ok((kind, data, at + 8 + len))
    };
    let (kind, json, next) = chunk(12)?;
    if kind != CHUNK_JSON {
        return Err("the GLB's first chunk is not JSON".into());
    }
    let bin = if next < b.len() {
        let (kind, bin, _) = chunk(next)?;
        (kind == CHUNK_BIN).then_some(bin)
    } else {
        None
    };
    Ok((json, bin))
}

fn u32_at(b: &[u8], at: usize) -> Option<u32> {
    b.get(at..at + 4)
        .map(|s| u32::from_le_bytes(s.try_into().expect("4 bytes")))
}

/// A URI's `%XX` escapes decoded (glTF URIs are RFC 3986 references).
pub(super) fn percent_decode(uri: &str) -> String {
    let b = uri.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        let hex = |c: u8| (c as char).to_digit(16);
        if b[i] == b'%'
            && let (Some(h), Some(l)) = (
                b.get(i + 1).copied().and_then(hex),
                b.get(i + 2).copied().and_then(hex),
            )
        {
            out.push((h * 16 + l) as u8);
            i += 3;
            continue;
        }
        out.push(b[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}
