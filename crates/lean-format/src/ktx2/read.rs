//! Reading: the header and level index checked against the specification (`corrupt` where
//! a file breaks it, `unsupported-format` where it is valid but not what leanbake writes),
//! then the levels, each inflated from zstd where the file says so.

use lean_core::{Error, Result};

use super::descriptor::{MAX_DFD_BYTES, check_descriptor};
use super::kvd::{entries, id_of};
use super::{
    ID_KEY, IDENTIFIER, LEVEL_INDEX_AT, MAX_KVD_BYTES, MAX_LEVELS, SCHEME_NONE, SCHEME_ZSTD,
    corrupt, texel_type, u32_at, u64_at, unsupported,
};
use crate::bake_id::BakeId;
use crate::texture::LoadedTexture;

/// The parsed header and index of a KTX2 file.
pub(super) struct Header {
    vk_format: u32,
    width: u32,
    height: u32,
    level_count: u32,
    scheme: u32,
    kvd: std::ops::Range<usize>,
    /// Per level: `(byteOffset, byteLength, uncompressedByteLength)`.
    levels: Vec<(u64, u64, u64)>,
}

/// The header and level index from a file's first bytes (at least the level index and the
/// data format descriptor). What the file is comes before whether it is sound: a valid file
/// this reader does not take (1D, 3D, an array, a cube, `levelCount` 0, a format or
/// descriptor leanbake does not write) is `unsupported-format`, never `corrupt`.
pub(super) fn header(b: &[u8]) -> Result<Header> {
    if !b.starts_with(&IDENTIFIER) {
        return Err(corrupt("not a KTX2 file (no KTX 20 identifier)"));
    }
    let word = |i: usize| u32_at(b, 12 + 4 * i);
    let (vk_format, type_size, width, height) = (word(0)?, word(1)?, word(2)?, word(3)?);
    let (depth, layers, faces, level_count, scheme) =
        (word(4)?, word(5)?, word(6)?, word(7)?, word(8)?);
    let kind = match (height, depth, layers, faces) {
        (0, ..) => Some("a 1D texture".to_string()),
        (_, d, ..) if d > 0 => Some(format!("a 3D texture ({width}x{height}x{d})")),
        (_, _, l, _) if l > 0 => Some(format!("an array of {l} layers")),
        (.., 6) => Some("a cube map".to_string()),
        (.., 1) => None,
        (.., f) => return Err(corrupt(format!("KTX2 faceCount {f} (1 or 6)"))),
    };
    if let Some(kind) = kind {
        return Err(unsupported(format!(
            "KTX2 file holds {kind}: leanbake reads one 2D texture"
        )));
    }
    if level_count == 0 {
        return Err(unsupported(
            "KTX2 levelCount 0 asks the loader to make the MIP levels: leanbake reads stored levels",
        ));
    }
    if scheme != SCHEME_NONE && scheme != SCHEME_ZSTD {
        return Err(unsupported(format!(
            "KTX2 supercompression scheme {scheme} (this reader takes none and zstd)"
        )));
    }
    let texel = texel_type(vk_format).ok_or_else(|| {
        unsupported(format!(
            "KTX2 vkFormat {vk_format} is not a texel type leanbake writes"
        ))
    })?;
    let side = 1..=lean_core::storage::MAX_TEXTURE_SIDE;
    if !side.contains(&width) || !side.contains(&height) || level_count > MAX_LEVELS {
        return Err(corrupt(format!(
            "KTX2 header says {width}x{height} with {level_count} levels"
        )));
    }
    let full = lean_core::mip::level_count(width, height);
    if level_count > full {
        return Err(corrupt(format!(
            "KTX2 texture has {level_count} MIP levels; a {width}x{height} chain has at most {full}"
        )));
    }
    let want_type_size = match texel.2 {
        Some(_) => 1,
        None => texel.0.channel_bytes() as u32,
    };
    if type_size != want_type_size {
        return Err(corrupt(format!(
            "KTX2 typeSize {type_size}; vkFormat {vk_format} has {want_type_size}"
        )));
    }
    let (dfd_at, dfd_len) = (word(9)? as usize, word(10)?);
    if dfd_at != LEVEL_INDEX_AT + 24 * level_count as usize {
        return Err(corrupt(format!(
            "KTX2 data format descriptor at byte {dfd_at}, not right after the level index"
        )));
    }
    if dfd_len > MAX_DFD_BYTES {
        return Err(unsupported(format!(
            "KTX2 data format descriptor of {dfd_len} bytes"
        )));
    }
    let dfd = b
        .get(dfd_at..dfd_at + dfd_len as usize)
        .ok_or_else(|| corrupt("KTX2 data format descriptor is truncated"))?;
    check_descriptor(dfd, texel, scheme != SCHEME_NONE)?;
    let (kvd_at, kvd_len) = (word(11)? as usize, word(12)?);
    if kvd_len > MAX_KVD_BYTES {
        return Err(corrupt(format!("KTX2 key-value data of {kvd_len} bytes")));
    }
    // The key-value data follows the descriptor, or is absent with offset 0; supercompression
    // global data is BasisLZ's only.
    let kvd_where = if kvd_len == 0 {
        0
    } else {
        dfd_at + dfd_len as usize
    };
    if kvd_at != kvd_where {
        return Err(corrupt(format!(
            "KTX2 key-value data at byte {kvd_at}, where it must be at {kvd_where}"
        )));
    }
    let (sgd_at, sgd_len) = (u64_at(b, 64)?, u64_at(b, 72)?);
    if sgd_at != 0 || sgd_len != 0 {
        return Err(corrupt(format!(
            "KTX2 supercompression global data ({sgd_len} bytes at {sgd_at}) without BasisLZ"
        )));
    }
    let levels = (0..level_count as usize)
        .map(|k| {
            let at = LEVEL_INDEX_AT + 24 * k;
            Ok((u64_at(b, at)?, u64_at(b, at + 8)?, u64_at(b, at + 16)?))
        })
        .collect::<Result<_>>()?;
    Ok(Header {
        vk_format,
        width,
        height,
        level_count,
        scheme,
        kvd: kvd_at..kvd_at + kvd_len as usize,
        levels,
    })
}

/// The bake id of a KTX2 file, reading its header, level index and key-value data only.
pub fn bake_id(file: &mut (impl std::io::Read + std::io::Seek)) -> Result<Option<BakeId>> {
    use std::io::SeekFrom;
    let mut head = vec![0u8; LEVEL_INDEX_AT + 24 * MAX_LEVELS as usize + MAX_DFD_BYTES as usize];
    let n = read_up_to(file, &mut head)?;
    head.truncate(n);
    let h = header(&head)?;
    let mut kvd = vec![0u8; h.kvd.len()];
    file.seek(SeekFrom::Start(h.kvd.start as u64))?;
    file.read_exact(&mut kvd)
        .map_err(|_| corrupt("KTX2 key-value data is truncated"))?;
    id_of(&kvd)
}

/// The length a KTX2 file needs, from its header and level index: the end of its last level
/// or of its key-value data, whichever is later ([`crate::Container::length_bound`]).
pub fn length_bound(head: &[u8]) -> Result<u64> {
    let h = header(head)?;
    let levels = h
        .levels
        .iter()
        .map(|&(offset, length, _)| offset.checked_add(length))
        .try_fold(h.kvd.end as u64, |end, e| e.map(|e| end.max(e)))
        .ok_or_else(|| corrupt("KTX2 level index points past any file"))?;
    Ok(levels)
}

/// What a KTX2 header says, for [`crate::describe`]: the texel type, size, levels,
/// supercompression, bake id and `leanbake.role` (where the key-value data is in `head`).
pub(crate) fn describe(head: &[u8]) -> Result<crate::describe::Facts> {
    let h = header(head)?;
    let texel = texel_type(h.vk_format).expect("checked by the header");
    let kvd = head.get(h.kvd.clone());
    let entries = kvd.map(entries).transpose()?.unwrap_or_default();
    let value = |key: &str| {
        entries
            .iter()
            .find(|(k, _)| k == key)
            .and_then(|(_, v)| String::from_utf8(v.clone()).ok())
    };
    Ok(crate::describe::Facts {
        texel,
        width: h.width,
        height: h.height,
        levels: h.level_count,
        compression: (h.scheme == SCHEME_ZSTD).then(|| "zstd".to_string()),
        bake_id: value(ID_KEY).and_then(|v| BakeId::from_hex(&v)),
        role: value("leanbake.role"),
        length: length_bound(head)?,
    })
}

pub(super) fn read_up_to(r: &mut impl std::io::Read, buf: &mut [u8]) -> Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match r.read(&mut buf[n..])? {
            0 => break,
            m => n += m,
        }
    }
    Ok(n)
}

/// Read a KTX2 file written by `write_levels` (any uncompressed texel type it writes,
/// supercompressed or not). Every length is checked against the level's size before anything
/// is allocated for it, so a hostile file costs at most its own size.
pub fn read(bytes: &[u8]) -> Result<LoadedTexture> {
    let h = header(bytes)?;
    let (format, channels, block) = texel_type(h.vk_format).ok_or_else(|| {
        Error::input(
            "unsupported-format",
            format!(
                "KTX2 vkFormat {} is not a texel type leanbake writes",
                h.vk_format
            ),
        )
    })?;
    let mut levels = Vec::with_capacity(h.level_count as usize);
    for (k, &(offset, length, raw)) in h.levels.iter().enumerate() {
        let (lw, lh) = (
            lean_core::mip::level_size(h.width, k as u32),
            lean_core::mip::level_size(h.height, k as u32),
        );
        let want = lean_core::storage::level_bytes(format, channels, block, (lw, lh)) as u64;
        if raw != want {
            return Err(corrupt(format!(
                "KTX2 level {k} holds {raw} bytes, a {lw}x{lh} level {want}"
            )));
        }
        let stored = usize::try_from(offset)
            .ok()
            .zip(usize::try_from(length).ok())
            .and_then(|(o, l)| bytes.get(o..o.checked_add(l)?))
            .ok_or_else(|| corrupt(format!("KTX2 is truncated in MIP level {k}")))?;
        let data = match h.scheme {
            SCHEME_ZSTD => {
                let out = zstd::bulk::decompress(stored, want as usize)
                    .map_err(|e| corrupt(format!("KTX2 level {k} does not decompress: {e}")))?;
                if out.len() as u64 != want {
                    return Err(corrupt(format!(
                        "KTX2 level {k} decompresses to {} bytes, not {want}",
                        out.len()
                    )));
                }
                out
            }
            _ if length != want => {
                return Err(corrupt(format!(
                    "KTX2 level {k} stores {length} bytes, not {want}"
                )));
            }
            _ => stored.to_vec(),
        };
        levels.push((lw, lh, data));
    }
    let kvd = bytes
        .get(h.kvd.clone())
        .ok_or_else(|| corrupt("KTX2 key-value data is truncated"))?;
    Ok(LoadedTexture {
        format,
        channels,
        block,
        levels,
        bake_id: id_of(kvd)?,
    })
}

/// The key-value entries of a KTX2 file (for tools and tests).
pub fn metadata(bytes: &[u8]) -> Result<Vec<(String, Vec<u8>)>> {
    let h = header(bytes)?;
    let kvd = bytes
        .get(h.kvd.clone())
        .ok_or_else(|| corrupt("KTX2 key-value data is truncated"))?;
    entries(kvd)
}
