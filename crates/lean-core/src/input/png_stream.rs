//! A PNG read to its end by our own chunk walk: every chunk's CRC and the zlib stream of the
//! image data with its Adler-32. Decoders stop once they have every row, so a damaged last
//! IDAT chunk (or a wrong checksum after the last row) would otherwise bake silently to
//! different output; Pillow and libpng call such a file a broken data stream.
//!
//! For the common normal map (8-bit RGB or RGBA, not interlaced, no `tRNS`) the same walk
//! also unfilters the rows ([`decode_rows`]), so one inflate both decodes and checks the
//! file; other PNGs are decoded by the `png` crate and only [`check`]ed here.

use crate::error::{Error, Result};

mod unfilter;

const SIGNATURE: [u8; 8] = [0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a, 0x0a];

/// True for bytes that start like a PNG.
pub fn is_png(bytes: &[u8]) -> bool {
    bytes.starts_with(&SIGNATURE)
}

fn corrupt(message: impl Into<String>) -> Error {
    Error::input("corrupt", message.into())
}

/// Walk every chunk up to `IEND`, checking its CRC, and inflate the concatenated `IDAT` data
/// to the end of its zlib stream (which checks the Adler-32). `corrupt` errors say what is
/// wrong and where.
pub fn check(bytes: &[u8]) -> Result<()> {
    let mut inflater = Inflater::new(0);
    // As in `decode_rows`: what follows the image data's end by more than MAX_PAST_END is a
    // bomb (the bound is known for non-interlaced images with a readable header).
    let limit = filtered_len(bytes).map(|n| n.saturating_add(MAX_PAST_END as u64));
    let mut inflated = 0u64;
    let mut discard = |out: &[u8]| {
        inflated += out.len() as u64;
        match limit {
            Some(limit) if inflated > limit => Err(too_far_past_end()),
            _ => Ok(out.len()),
        }
    };
    walk(bytes, |data| inflater.run(data, false, &mut discard))?;
    inflater.finish(&mut discard)
}

/// The length of the filtered image data a non-interlaced PNG's `IHDR` (its first chunk)
/// promises: a filter byte and the packed samples per row. `None` for an interlaced image or
/// a header that cannot be read (the decoder then says what is wrong).
fn filtered_len(bytes: &[u8]) -> Option<u64> {
    let ihdr = bytes.get(8..8 + 8 + 13).filter(|h| &h[4..8] == b"IHDR")?;
    let be = |i: usize| u32::from_be_bytes(ihdr[i..i + 4].try_into().expect("4 bytes")) as u64;
    let (width, height) = (be(8), be(12));
    let (depth, color, interlace) = (ihdr[16] as u64, ihdr[17], ihdr[20]);
    let channels = match color {
        0 | 3 => 1,
        4 => 2,
        2 => 3,
        6 => 4,
        _ => return None,
    };
    if interlace != 0 {
        return None;
    }
    Some(height * (1 + (width * channels * depth).div_ceil(8)))
}

/// The images [`decode_rows`] decodes: 8 bits per sample, RGB or RGBA, not interlaced.
#[derive(Debug, Clone, Copy)]
pub struct Layout {
    pub width: usize,
    pub height: usize,
    /// 3 (RGB) or 4 (RGBA).
    pub channels: usize,
}

/// [`check`] `bytes` and hand every unfiltered row, top to bottom, to `row` as soon as the
/// inflated data completes it. The caller has read the header (`layout`) with the `png`
/// crate and must not ask for another layout (no palette, `tRNS`, 16 bits or interlace).
pub fn decode_rows(
    bytes: &[u8],
    layout: Layout,
    mut row: impl FnMut(&[u8]) -> Result<()>,
) -> Result<()> {
    assert!(matches!(layout.channels, 3 | 4), "decode_rows takes RGB(A)");
    let row_len = layout.width * layout.channels;
    let mut rows = unfilter::Rows::new(row_len, layout.channels);
    let mut done = 0;
    let mut past_end = 0;
    let mut take = |out: &[u8]| -> Result<usize> {
        let mut used = 0;
        // Each filtered row is its filter type and then its bytes.
        while done < layout.height && out.len() - used > row_len {
            let unfiltered = rows.next(&out[used..used + 1 + row_len]).map_err(|kind| {
                corrupt(format!("row {done} has an unknown filter type ({kind})"))
            })?;
            row(unfiltered)?;
            done += 1;
            used += 1 + row_len;
        }
        if done < layout.height {
            return Ok(used);
        }
        // Data past the last row is inflated (to reach the Adler-32) and dropped, as libpng
        // does, up to a bound: a few bytes of padding are harmless, gigabytes of zeros after
        // the image (a decompression bomb) would keep the check busy for minutes.
        past_end += out.len() - used;
        if past_end > MAX_PAST_END {
            return Err(too_far_past_end());
        }
        Ok(out.len())
    };
    let mut inflater = Inflater::new(row_len + 1);
    walk(bytes, |data| inflater.run(data, false, &mut take))?;
    inflater.finish(&mut take)?;
    if done < layout.height {
        return Err(corrupt(format!(
            "the image data ends after {done} of its {} rows",
            layout.height
        )));
    }
    Ok(())
}

/// The most inflated data [`decode_rows`] and [`check`] accept after the last row.
const MAX_PAST_END: usize = 1 << 20;

/// The refusal of more than [`MAX_PAST_END`] bytes after the last row (a decompression bomb).
/// The most bytes of an ICC profile inflated: only its description is looked at (sRGB
/// profiles are about 3 KiB, the largest printer profiles a few hundred), so a profile that
/// inflates past this is a bomb and is not read further.
pub const MAX_ICC_BYTES: usize = 1 << 20;

/// A PNG's `iCCP` profile as far as it is read.
#[derive(Debug, Clone, PartialEq)]
pub enum Icc {
    Profile(Vec<u8>),
    /// It inflates past [`MAX_ICC_BYTES`] (or does not inflate): not read.
    Unread,
}

/// The chunks before `IEND` as (type, data), without CRC checks ([`check`] makes those); a
/// damaged layout ends the list.
fn chunks(bytes: &[u8]) -> impl Iterator<Item = ([u8; 4], &[u8], std::ops::Range<usize>)> {
    let mut at = is_png(bytes).then_some(SIGNATURE.len());
    std::iter::from_fn(move || {
        let start = at?;
        let head = bytes.get(start..start + 8)?;
        let len = u32::from_be_bytes(head[..4].try_into().expect("4 bytes")) as usize;
        let kind: [u8; 4] = head[4..8].try_into().expect("4 bytes");
        let end = start.checked_add(12)?.checked_add(len)?;
        let data = bytes.get(start + 8..end.checked_sub(4)?)?;
        at = (&kind != b"IEND").then_some(end);
        Some((kind, data, start..end))
    })
}

/// The `iCCP` profile of a PNG, inflated to at most [`MAX_ICC_BYTES`]; `None` without one.
/// Decoders are told to skip the chunk (they would inflate it whole).
pub fn icc_profile(bytes: &[u8]) -> Option<Icc> {
    let (_, data, _) = chunks(bytes).find(|(k, _, _)| k == b"iCCP")?;
    // A keyword of 1-79 bytes, its NUL, the compression method (0: zlib), the stream.
    let nul = data.iter().take(80).position(|&b| b == 0)?;
    let stream = data.get(nul + 2..)?;
    Some(
        match fdeflate::decompress_to_vec_bounded(stream, MAX_ICC_BYTES) {
            Ok(profile) => Icc::Profile(profile),
            Err(_) => Icc::Unread,
        },
    )
}

/// Ancillary chunks that decoders inflate whole: colour profiles and compressed text.
const INFLATED_ANCILLARY: [&[u8; 4]; 3] = [b"iCCP", b"zTXt", b"iTXt"];

/// The PNG without its [`INFLATED_ANCILLARY`] chunks, for a decoder that cannot be told to
/// skip them (a 3 MB `iCCP` can inflate to 600 MB); borrowed when it has none.
pub fn without_inflated_ancillary(bytes: &[u8]) -> std::borrow::Cow<'_, [u8]> {
    let drop = |k: &[u8; 4]| INFLATED_ANCILLARY.contains(&k);
    if !chunks(bytes).any(|(k, _, _)| drop(&k)) {
        return std::borrow::Cow::Borrowed(bytes);
    }
    let mut out = Vec::with_capacity(bytes.len());
    out.extend_from_slice(&SIGNATURE);
    let mut end = SIGNATURE.len();
    for (kind, _, range) in chunks(bytes) {
        if !drop(&kind) {
            out.extend_from_slice(&bytes[range.clone()]);
        }
        end = range.end;
    }
    // Whatever follows (damage, trailing bytes) stays for the decoder to judge.
    out.extend_from_slice(bytes.get(end..).unwrap_or_default());
    std::borrow::Cow::Owned(out)
}

fn too_far_past_end() -> Error {
    corrupt(format!(
        "the image data goes on for more than {} MiB past its last row",
        MAX_PAST_END >> 20
    ))
}

/// Every chunk from the signature to `IEND`, CRC-checked, with each `IDAT` chunk's data
/// handed to `idat` in order.
fn walk(bytes: &[u8], mut idat: impl FnMut(&[u8]) -> Result<()>) -> Result<()> {
    if !is_png(bytes) {
        return Err(corrupt("not a PNG signature"));
    }
    let mut at = SIGNATURE.len();
    let mut seen_idat = false;
    let mut idat_ended = false;
    loop {
        let head = bytes
            .get(at..at + 8)
            .ok_or_else(|| corrupt(format!("the file ends at byte {at}, before its IEND chunk")))?;
        let len = u32::from_be_bytes(head[..4].try_into().expect("4 bytes")) as usize;
        let kind: [u8; 4] = head[4..8].try_into().expect("4 bytes");
        let name = String::from_utf8_lossy(&kind).into_owned();
        let end = at
            .checked_add(12)
            .and_then(|e| e.checked_add(len))
            .filter(|&e| e <= bytes.len())
            .ok_or_else(|| corrupt(format!("the {name} chunk at byte {at} is cut short")))?;
        let body = &bytes[at + 4..end - 4];
        let stored = u32::from_be_bytes(bytes[end - 4..end].try_into().expect("4 bytes"));
        if crc32fast::hash(body) != stored {
            return Err(corrupt(format!(
                "the {name} chunk at byte {at} fails its CRC (a damaged file)"
            )));
        }
        let data = &body[4..];
        match &kind {
            b"IDAT" => {
                if idat_ended {
                    return Err(corrupt("IDAT chunks are not consecutive"));
                }
                seen_idat = true;
                idat(data)?;
            }
            b"IEND" => break,
            _ if seen_idat => idat_ended = true,
            _ => {}
        }
        at = end;
    }
    if !seen_idat {
        return Err(corrupt("the PNG has no image data (IDAT)"));
    }
    Ok(())
}

/// The image data's zlib stream, inflated to its end (fdeflate checks the Adler-32 there).
/// fdeflate keeps no window of its own: the output buffer is its window, so whenever the
/// buffer fills, the last 32 KiB and what the consumer has not taken yet move to its front.
struct Inflater {
    z: fdeflate::Decompressor,
    /// The IDAT data not yet consumed (a chunk may end inside a code).
    pending: Vec<u8>,
    out: Vec<u8>,
    /// The end of the inflated data in `out`.
    at: usize,
    /// The end of what the consumer took.
    taken: usize,
}

/// Deflate's back-reference distance.
const WINDOW: usize = 32 << 10;

/// What the inflater hands its output to: it is given what it has not taken yet and says
/// how much of that it takes now (whole rows; the rest is offered again with more data).
type Take<'a> = dyn FnMut(&[u8]) -> Result<usize> + 'a;

impl Inflater {
    /// For a consumer that takes `unit` bytes at a time (0: any amount).
    fn new(unit: usize) -> Self {
        Self {
            z: fdeflate::Decompressor::new(),
            pending: Vec::new(),
            out: vec![0; (1 << 20).max(2 * unit) + WINDOW],
            at: 0,
            taken: 0,
        }
    }

    fn damaged(e: fdeflate::DecompressionError) -> Error {
        corrupt(format!("the image data's zlib stream is damaged ({e:?})"))
    }

    /// Inflate what `data` completes; with `last`, to the end of the stream.
    fn run(&mut self, data: &[u8], last: bool, take: &mut Take<'_>) -> Result<()> {
        self.pending.extend_from_slice(data);
        let mut used = 0;
        while !self.z.is_done() {
            if self.at == self.out.len() {
                // Keep the window and the untaken bytes (fewer than one unit, so room is left).
                let keep = self.taken.min(self.at - WINDOW);
                self.out.copy_within(keep..self.at, 0);
                self.at -= keep;
                self.taken -= keep;
            }
            let (consumed, produced) = self
                .z
                .read(&self.pending[used..], &mut self.out, self.at, last)
                .map_err(Self::damaged)?;
            used += consumed;
            self.at += produced;
            self.taken += take(&self.out[self.taken..self.at])?;
            if consumed == 0 && produced == 0 {
                break; // needs more input than there is yet
            }
        }
        self.pending.drain(..used);
        Ok(())
    }

    fn finish(mut self, take: &mut Take<'_>) -> Result<()> {
        self.run(&[], true, take)?;
        if !self.z.is_done() {
            return Err(corrupt(
                "the image data ends before its zlib stream does (truncated, or no Adler-32)",
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Texel bytes that reach every branch of the Paeth predictor (a hashed sequence).
    fn texels(len: usize) -> Vec<u8> {
        (0..len as u64)
            .map(|i| (i.wrapping_mul(0x9e37_79b9_7f4a_7c15) >> 56) as u8)
            .collect()
    }

    /// A PNG written by the `png` crate (an independent encoder) with IDAT chunks of at most
    /// `chunk` bytes, so that the Adler-32 can sit in a chunk of its own.
    fn encode(width: u32, height: u32, channels: u8, filter: png::Filter, chunk: usize) -> Vec<u8> {
        let data = texels((width * height * channels as u32) as usize);
        encode_data(width, height, channels, filter, chunk, &data)
    }

    fn encode_data(
        width: u32,
        height: u32,
        channels: u8,
        filter: png::Filter,
        chunk: usize,
        data: &[u8],
    ) -> Vec<u8> {
        let mut buf = Vec::new();
        {
            let mut e = png::Encoder::new(&mut buf, width, height);
            e.set_color(match channels {
                3 => png::ColorType::Rgb,
                _ => png::ColorType::Rgba,
            });
            e.set_depth(png::BitDepth::Eight);
            e.set_filter(filter);
            let mut w = e.write_header().unwrap();
            let mut s = w.stream_writer_with_size(chunk).unwrap();
            std::io::Write::write_all(&mut s, data).unwrap();
            s.finish().unwrap();
        }
        buf
    }

    fn png(width: u32, height: u32) -> Vec<u8> {
        encode(width, height, 3, png::Filter::Adaptive, 100)
    }

    /// The rows as the `png` crate decodes them (the independent reference).
    fn reference(bytes: &[u8]) -> Vec<u8> {
        let mut r = png::Decoder::new(std::io::Cursor::new(bytes))
            .read_info()
            .unwrap();
        let mut out = vec![0; r.output_buffer_size().unwrap()];
        let n = r.next_frame(&mut out).unwrap().buffer_size();
        out.truncate(n);
        out
    }

    fn ours(bytes: &[u8], width: u32, height: u32, channels: u8) -> Result<Vec<u8>> {
        let layout = Layout {
            width: width as usize,
            height: height as usize,
            channels: channels as usize,
        };
        let mut out = Vec::new();
        decode_rows(bytes, layout, |row| {
            assert_eq!(row.len(), layout.width * layout.channels);
            out.extend_from_slice(row);
            Ok(())
        })?;
        Ok(out)
    }

    /// (offset, length, type) of every chunk.
    #[test]
    fn an_icc_bomb_is_not_inflated_and_is_left_out_for_other_decoders() {
        let base = png(16, 16);
        // An iCCP chunk right after IHDR whose profile inflates to 64 MiB of zeros.
        let profile = vec![0u8; 64 << 20];
        let mut body = b"iCCPbomb\0\0".to_vec();
        body.extend(fdeflate::compress_to_vec(&profile));
        let mut chunk = (body.len() as u32 - 4).to_be_bytes().to_vec();
        chunk.extend(&body);
        chunk.extend(crc32fast::hash(&body).to_be_bytes());
        let ihdr_end = 8 + 12 + 13;
        let mut bomb = base[..ihdr_end].to_vec();
        bomb.extend(&chunk);
        bomb.extend(&base[ihdr_end..]);
        assert!(bomb.len() < (1 << 20), "the bomb is small on disk");
        check(&bomb).unwrap();
        assert_eq!(icc_profile(&bomb), Some(Icc::Unread));
        assert_eq!(icc_profile(&base), None);
        let stripped = without_inflated_ancillary(&bomb);
        assert_eq!(
            &*stripped,
            &base[..],
            "the file without the chunk, byte for byte"
        );
        assert!(matches!(
            without_inflated_ancillary(&base),
            std::borrow::Cow::Borrowed(_)
        ));
        // A small profile is read whole.
        let mut small = b"iCCPsRGB\0\0".to_vec();
        small.extend(fdeflate::compress_to_vec(b"sRGB IEC61966-2.1"));
        let mut chunk = (small.len() as u32 - 4).to_be_bytes().to_vec();
        chunk.extend(&small);
        chunk.extend(crc32fast::hash(&small).to_be_bytes());
        let mut tagged = base[..ihdr_end].to_vec();
        tagged.extend(&chunk);
        tagged.extend(&base[ihdr_end..]);
        assert_eq!(
            icc_profile(&tagged),
            Some(Icc::Profile(b"sRGB IEC61966-2.1".to_vec()))
        );
    }

    fn chunks(b: &[u8]) -> Vec<(usize, usize, [u8; 4])> {
        let mut v = Vec::new();
        let mut i = 8;
        while i + 12 <= b.len() {
            let len = u32::from_be_bytes(b[i..i + 4].try_into().unwrap()) as usize;
            v.push((i, len, b[i + 4..i + 8].try_into().unwrap()));
            i += 12 + len;
        }
        v
    }

    fn recrc(b: &mut [u8], at: usize, len: usize) {
        let c = crc32fast::hash(&b[at + 4..at + 8 + len]);
        b[at + 8 + len..at + 12 + len].copy_from_slice(&c.to_be_bytes());
    }

    #[test]
    fn rows_match_the_png_crate_for_every_filter_size_and_chunking() {
        use png::Filter::*;
        for filter in [NoFilter, Sub, Up, Avg, Paeth, Adaptive] {
            for channels in [3, 4] {
                for (w, h) in [(1, 1), (1, 7), (7, 1), (33, 17), (64, 64)] {
                    for chunk in [1, 100, 1 << 20] {
                        let file = encode(w, h, channels, filter, chunk);
                        let got = ours(&file, w, h, channels).unwrap();
                        let what = format!("{filter:?} {channels}ch {w}x{h} chunks of {chunk}");
                        assert!(got == reference(&file), "{what}: rows differ");
                        assert!(got == texels(got.len()), "{what}: not the encoded texels");
                    }
                }
            }
        }
    }

    #[test]
    fn rows_longer_than_the_inflate_buffer_keep_their_window() {
        // 300,000 RGBA texels a row: 1.2 MB rows, more than the 1 MiB buffer, of bytes that
        // repeat every 30,011 (near deflate's 32 KiB reach), so that the stream is long
        // back-references across every refill of both entry points' buffers.
        let (w, h) = (300_000u32, 3u32);
        let period = texels(30_011);
        let data: Vec<u8> = (0..(w * h * 4) as usize)
            .map(|i| period[i % period.len()])
            .collect();
        let file = encode_data(w, h, 4, png::Filter::NoFilter, 1 << 16, &data);
        assert!(
            file.len() < data.len() / 20,
            "the stream is back-references"
        );
        check(&file).unwrap();
        assert!(ours(&file, w, h, 4).unwrap() == data);
        assert!(reference(&file) == data);
    }

    #[test]
    fn a_whole_png_passes_and_each_kind_of_damage_is_found() {
        let good = png(64, 64);
        check(&good).unwrap();
        ours(&good, 64, 64, 3).unwrap();
        let cs = chunks(&good);
        let (at, len, _) = *cs.iter().rev().find(|c| &c.2 == b"IDAT").unwrap();
        assert!(len <= 8, "the last IDAT holds only the stream's tail");
        // Both entry points find every kind of damage.
        let fails = |bytes: &[u8], says: &str| {
            for e in [check(bytes), ours(bytes, 64, 64, 3).map(drop)] {
                let e = e.unwrap_err().to_string();
                assert!(e.contains(says), "{e} (expected {says})");
            }
        };

        // A flipped bit in the last IDAT: its CRC fails.
        let mut bad = good.clone();
        bad[at + 8 + len - 1] ^= 1;
        fails(&bad, "CRC");

        // The same with the CRC made to match: the Adler-32 fails.
        recrc(&mut bad, at, len);
        fails(&bad, "zlib");

        // Cut before IEND.
        fails(&good[..good.len() - 12], "IEND");
        // Cut inside a chunk.
        fails(&good[..at + 10], "cut short");

        // The last IDAT dropped (CRCs all fine): the stream ends early.
        let mut short = good[..at].to_vec();
        short.extend_from_slice(&good[at + 12 + len..]);
        fails(&short, "zlib");
    }

    #[test]
    fn every_pixel_format_checks_and_a_trailing_bomb_is_refused() {
        use png::{BitDepth::*, ColorType::*};
        // The image data's length as the header promises it, for every colour type and
        // depth the png crate writes (an independent encoder), odd widths included.
        for (color, depth) in [
            (Grayscale, One),
            (Grayscale, Two),
            (Grayscale, Four),
            (Grayscale, Eight),
            (Grayscale, Sixteen),
            (Indexed, One),
            (Indexed, Four),
            (Indexed, Eight),
            (GrayscaleAlpha, Eight),
            (GrayscaleAlpha, Sixteen),
            (Rgb, Sixteen),
            (Rgba, Sixteen),
        ] {
            for w in [1u32, 3, 13, 64] {
                let mut buf = Vec::new();
                let mut e = png::Encoder::new(&mut buf, w, 5);
                e.set_color(color);
                e.set_depth(depth);
                if color == Indexed {
                    e.set_palette(vec![0; 3 * (1 << (depth as u8).min(8))]);
                }
                let mut wr = e.write_header().unwrap();
                let samples = color.samples() * depth as usize;
                let data = texels(5 * (w as usize * samples).div_ceil(8));
                wr.write_image_data(&data).unwrap();
                drop(wr);
                check(&buf).unwrap_or_else(|e| panic!("{color:?} {depth:?} {w}: {e}"));
                let idat: Vec<u8> = chunks(&buf)
                    .into_iter()
                    .filter(|c| &c.2 == b"IDAT")
                    .flat_map(|(at, len, _)| buf[at + 8..at + 8 + len].to_vec())
                    .collect();
                let inflated = fdeflate::decompress_to_vec(&idat).unwrap().len() as u64;
                assert_eq!(
                    filtered_len(&buf),
                    Some(inflated),
                    "{color:?} {depth:?} {w}"
                );
            }
        }
        // 4 MiB of zeros after the rows of a whole, valid stream.
        let raw = [
            &[0u8, 1, 2, 3, 4, 5, 6][..],
            &[0, 1, 2, 3, 4, 5, 6],
            &vec![0; 4 << 20],
        ]
        .concat();
        let e = check(&framed(2, 2, &raw)).unwrap_err().to_string();
        assert!(e.contains("more than 1 MiB past its last row"), "{e}");
        check(&framed(2, 2, &raw[..14 + 1000])).unwrap();
    }

    /// A PNG whose zlib stream is `raw` (filter bytes and rows), framed by hand.
    fn framed(width: u32, height: u32, raw: &[u8]) -> Vec<u8> {
        let chunk = |kind: &[u8; 4], data: &[u8]| {
            let mut c = (data.len() as u32).to_be_bytes().to_vec();
            c.extend_from_slice(kind);
            c.extend_from_slice(data);
            let crc = crc32fast::hash(&c[4..]);
            c.extend_from_slice(&crc.to_be_bytes());
            c
        };
        let mut ihdr = width.to_be_bytes().to_vec();
        ihdr.extend_from_slice(&height.to_be_bytes());
        ihdr.extend_from_slice(&[8, 2, 0, 0, 0]);
        let mut file = SIGNATURE.to_vec();
        file.extend(chunk(b"IHDR", &ihdr));
        file.extend(chunk(b"IDAT", &fdeflate::compress_to_vec(raw)));
        file.extend(chunk(b"IEND", &[]));
        file
    }

    #[test]
    fn an_unknown_filter_type_missing_rows_and_a_trailing_bomb_are_corrupt() {
        // Two RGB rows of two texels; the second row's filter type is 5.
        let mut raw = vec![0, 1, 2, 3, 4, 5, 6, 5, 1, 2, 3, 4, 5, 6];
        let e = ours(&framed(2, 2, &raw), 2, 2, 3).unwrap_err().to_string();
        assert!(e.contains("row 1") && e.contains("filter type (5)"), "{e}");
        raw[7] = 1;
        let two = ours(&framed(2, 2, &raw), 2, 2, 3).unwrap();
        assert_eq!(two, [1, 2, 3, 4, 5, 6, 1, 2, 3, 5, 7, 9]);
        // Padding after the last row is dropped; a bomb of zeros after it is refused.
        let padded = [&raw[..], &[0; 1000]].concat();
        assert_eq!(ours(&framed(2, 2, &padded), 2, 2, 3).unwrap(), two);
        let bomb = [&raw[..], &vec![0; 4 << 20]].concat();
        let e = ours(&framed(2, 2, &bomb), 2, 2, 3).unwrap_err().to_string();
        assert!(e.contains("more than 1 MiB past its last row"), "{e}");
        // A whole, valid stream with one row too few.
        let e = ours(&framed(2, 2, &raw[..7]), 2, 2, 3)
            .unwrap_err()
            .to_string();
        assert!(e.contains("after 1 of its 2 rows"), "{e}");
    }
}
