//! A PNG checked to its end, independently of the decoder: every chunk's CRC and the zlib
//! stream of the image data with its Adler-32. Decoders stop once they have every row, so a
//! damaged last IDAT chunk (or a wrong checksum after the last row) would otherwise bake
//! silently to different output; Pillow and libpng call such a file a broken data stream.

use crate::error::{Error, Result};

const SIGNATURE: [u8; 8] = [0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a, 0x0a];

/// True for bytes that start like a PNG.
pub fn is_png(bytes: &[u8]) -> bool {
    bytes.starts_with(&SIGNATURE)
}

/// Walk every chunk up to `IEND`, checking its CRC, and inflate the concatenated `IDAT` data
/// to the end of its zlib stream (which checks the Adler-32). `corrupt` errors say what is
/// wrong and where.
pub fn check(bytes: &[u8]) -> Result<()> {
    let corrupt = |m: String| Error::input("corrupt", m);
    if !is_png(bytes) {
        return Err(corrupt("not a PNG signature".into()));
    }
    let mut at = SIGNATURE.len();
    let mut inflater = Inflater::new();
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
                    return Err(corrupt("IDAT chunks are not consecutive".into()));
                }
                seen_idat = true;
                inflater.feed(data)?;
            }
            b"IEND" => break,
            _ if seen_idat => idat_ended = true,
            _ => {}
        }
        at = end;
    }
    if !seen_idat {
        return Err(corrupt("the PNG has no image data (IDAT)".into()));
    }
    inflater.finish()
}

/// The image data's zlib stream, inflated only to reach its end (fdeflate checks the
/// Adler-32 there). fdeflate keeps no window of its own: the output buffer is its window, so
/// the last 32 KiB move to its front whenever it fills.
struct Inflater {
    z: fdeflate::Decompressor,
    /// The IDAT data not yet consumed (a chunk may end inside a code).
    pending: Vec<u8>,
    out: Vec<u8>,
    at: usize,
}

/// Deflate's back-reference distance.
const WINDOW: usize = 32 << 10;

impl Inflater {
    fn new() -> Self {
        Self {
            z: fdeflate::Decompressor::new(),
            pending: Vec::new(),
            out: vec![0; (1 << 20) + WINDOW],
            at: 0,
        }
    }

    fn damaged(e: fdeflate::DecompressionError) -> Error {
        Error::input(
            "corrupt",
            format!("the image data's zlib stream is damaged ({e:?})"),
        )
    }

    /// Inflate what `data` completes; with `last`, to the end of the stream.
    fn run(&mut self, data: &[u8], last: bool) -> Result<()> {
        self.pending.extend_from_slice(data);
        let mut used = 0;
        while !self.z.is_done() {
            if self.at == self.out.len() {
                self.out.copy_within(self.at - WINDOW.., 0);
                self.at = WINDOW;
            }
            let (consumed, produced) = self
                .z
                .read(&self.pending[used..], &mut self.out, self.at, last)
                .map_err(Self::damaged)?;
            used += consumed;
            self.at += produced;
            if consumed == 0 && produced == 0 {
                break; // needs more input than there is yet
            }
        }
        self.pending.drain(..used);
        Ok(())
    }

    fn feed(&mut self, data: &[u8]) -> Result<()> {
        self.run(data, false)
    }

    fn finish(mut self) -> Result<()> {
        self.run(&[], true)?;
        if !self.z.is_done() {
            return Err(Error::input(
                "corrupt",
                "the image data ends before its zlib stream does (truncated, or no Adler-32)",
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A PNG written by the `png` crate (an independent encoder) with small IDAT chunks, so
    /// that the Adler-32 sits in a chunk of its own after the last row's data.
    fn png(width: u32, height: u32) -> Vec<u8> {
        let mut buf = Vec::new();
        {
            let mut e = png::Encoder::new(&mut buf, width, height);
            e.set_color(png::ColorType::Rgb);
            e.set_depth(png::BitDepth::Eight);
            let mut w = e.write_header().unwrap();
            let data: Vec<u8> = (0..width * height * 3)
                .map(|i| (i * 7919 % 251) as u8)
                .collect();
            let mut s = w.stream_writer_with_size(100).unwrap();
            std::io::Write::write_all(&mut s, &data).unwrap();
            s.finish().unwrap();
        }
        buf
    }

    /// (offset, length, type) of every chunk.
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
    fn a_whole_png_passes_and_each_kind_of_damage_is_found() {
        let good = png(64, 64);
        check(&good).unwrap();
        let cs = chunks(&good);
        let (at, len, _) = *cs.iter().rev().find(|c| &c.2 == b"IDAT").unwrap();
        assert!(len <= 8, "the last IDAT holds only the stream's tail");

        // A flipped bit in the last IDAT: its CRC fails.
        let mut bad = good.clone();
        bad[at + 8 + len - 1] ^= 1;
        let e = check(&bad).unwrap_err().to_string();
        assert!(e.contains("CRC"), "{e}");

        // The same with the CRC made to match: the Adler-32 fails.
        recrc(&mut bad, at, len);
        let e = check(&bad).unwrap_err().to_string();
        assert!(e.contains("zlib"), "{e}");

        // Cut before IEND.
        let e = check(&good[..good.len() - 12]).unwrap_err().to_string();
        assert!(e.contains("IEND"), "{e}");
        // Cut inside a chunk.
        let e = check(&good[..at + 10]).unwrap_err().to_string();
        assert!(e.contains("cut short"), "{e}");

        // The last IDAT dropped (CRCs all fine): the stream ends early.
        let mut short = good[..at].to_vec();
        short.extend_from_slice(&good[at + 12 + len..]);
        let e = check(&short).unwrap_err().to_string();
        assert!(e.contains("zlib"), "{e}");
    }
}
