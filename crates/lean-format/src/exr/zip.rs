//! OpenEXR's ZIP compression of one block, done here instead of by the exr crate, whose
//! deflate runs at a fixed level 4 (2.9x the default bake's time for a pair at 4096^2:
//! docs/BENCHMARKS.md). The format is OpenEXR's: the block's little-endian bytes split into
//! the even-indexed then the odd-indexed ones, each byte replaced by its difference from the
//! one before plus 128, then zlib; a block that does not get smaller is stored as it is.
//! Where the low bytes are noise (`split`), the zlib stream is two blocks of Huffman-coded
//! literals, the low bytes' and the high bytes', each under its own code; other blocks go to
//! libdeflate's level 1 whole. Any inflate reads either, so any OpenEXR reader does.

use super::literals::{Bits, LiteralCode};

// The blocks are built in the host's byte order, which EXR's little-endian must be.
const _: () = assert!(
    cfg!(target_endian = "little"),
    "EXR blocks are written little-endian"
);

/// libdeflate's level 1: on a 4096^2 pair's tiles as small as zlib's level 2 (198.6 against
/// 197.4 MB) in three quarters of the time (docs/BENCHMARKS.md); its higher levels gain a few
/// percent for a third more time or more.
const LEVEL: libdeflater::CompressionLvl = match libdeflater::CompressionLvl::new(1) {
    Ok(level) => level,
    Err(_) => panic!("libdeflate has level 1"),
};

/// The bytes of the compressed block (or `block` itself where compression does not pay).
pub(super) fn compress(block: &[u8]) -> Vec<u8> {
    let n = block.len();
    let mut halves = vec![0u8; n];
    let (even, odd) = halves.split_at_mut(n.div_ceil(2));
    for ((pair, e), o) in block
        .chunks_exact(2)
        .zip(even.iter_mut())
        .zip(odd.iter_mut())
    {
        *e = pair[0];
        *o = pair[1];
    }
    if n % 2 == 1 {
        even[n / 2] = block[n - 1];
    }
    // Into a second buffer, so that the loop reads what it does not write (it vectorises:
    // 2.7x faster than in place).
    let mut pre = vec![0u8; n];
    if let (Some(first), Some(rest)) = (halves.first(), halves.get(1..)) {
        pre[0] = *first;
        for ((d, &a), &b) in pre[1..].iter_mut().zip(rest).zip(&halves) {
            *d = a.wrapping_sub(b).wrapping_add(128);
        }
    }
    thread_local! {
        // One compressor a thread: its state is allocated once, not once a tile.
        static COMPRESSOR: std::cell::RefCell<libdeflater::Compressor> =
            std::cell::RefCell::new(libdeflater::Compressor::new(LEVEL));
    }
    let low = n.div_ceil(2);
    let noise = (low >= MIN_SPLIT)
        .then(|| LiteralCode::new(&pre[..low]))
        .filter(|code| code.cost() >= NOISE_BITS * low as u64);
    let out = match noise {
        Some(code) => Some(split(&pre, code)),
        None => COMPRESSOR.with_borrow_mut(|compressor| {
            let mut out = vec![0u8; compressor.zlib_compress_bound(n)];
            let len = compressor.zlib_compress(&pre, &mut out).ok()?;
            out.truncate(len);
            Some(out)
        }),
    };
    match out {
        Some(out) if out.len() < n => out,
        _ => block.to_vec(),
    }
}

/// Low bytes that cost at least this many bits each under their own Huffman code are noise,
/// where LZ77 matches gain next to nothing (measured: libdeflate's level 1 took the low
/// bytes of a 4096^2 pair's level 0 to 79%, their byte histogram gives 80%). Below, matches
/// may pay and libdeflate takes the whole block: at 5 bits the clean layout's EXR grew from
/// 77.0 to 79.5 MB; at 6 neither layout's file grows (docs/BENCHMARKS.md).
const NOISE_BITS: u64 = 6;

/// Blocks too small for a second code table's cost to be worth splitting.
const MIN_SPLIT: usize = 1024;

/// The predicted block as one zlib stream of two blocks of Huffman-coded literals: the low
/// bytes, then the high bytes under a code of their own. The high bytes (exponents, signs
/// and the top mantissa bits, differences of neighbours after the predictor) are few values
/// often repeated, which their own code takes to about what libdeflate's level 1 matches do
/// (the bench's 4096^2 pair: 195.8 MB against 195.2) in less than half its time: the bake
/// took 13% less (docs/BENCHMARKS.md).
fn split(pre: &[u8], low_code: LiteralCode) -> Vec<u8> {
    let (low, high) = pre.split_at(pre.len().div_ceil(2));
    let mut bits = Bits::with_capacity(pre.len());
    // zlib's header: deflate with a 32 KiB window, the fastest level's flag, check bits.
    bits.bytes(&[0x78, 0x01]);
    low_code.write(low, &mut bits, false);
    LiteralCode::new(high).write(high, &mut bits, true);
    let mut out = bits.finish();
    out.extend_from_slice(&libdeflater::adler32(pre).to_be_bytes());
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The inverse as OpenEXR's reader applies it (ImfZip.cpp): inflate, add the
    /// differences back, interleave the halves.
    fn decompress(data: &[u8], n: usize) -> Vec<u8> {
        if data.len() == n {
            return data.to_vec();
        }
        let mut pre = vec![0u8; n];
        let (out, rc) = zlib_rs::decompress_slice(&mut pre, data, Default::default());
        assert_eq!((rc, out.len()), (zlib_rs::ReturnCode::Ok, n));
        for i in 1..n {
            pre[i] = pre[i].wrapping_add(pre[i - 1]).wrapping_sub(128);
        }
        let half = n.div_ceil(2);
        (0..n)
            .map(|i| {
                if i % 2 == 0 {
                    pre[i / 2]
                } else {
                    pre[half + i / 2]
                }
            })
            .collect()
    }

    /// A tile of half floats as a bake's moments are: smooth values (exponents and high
    /// mantissa bits that repeat) whose low mantissa bits are noise.
    fn half_tile(seed: &mut u32) -> Vec<u8> {
        (0..64 * 64 * 4)
            .flat_map(|i| {
                *seed ^= *seed << 13;
                *seed ^= *seed >> 17;
                *seed ^= *seed << 5;
                let v = 0.3 + 0.2 * ((i / 64) as f32 * 0.05).sin() + (*seed % 1000) as f32 * 1e-5;
                half::f16::from_f32(v).to_bits().to_le_bytes()
            })
            .collect()
    }

    #[test]
    fn half_float_blocks_split_into_two_literal_blocks() {
        let mut seed = 0x1234_5678;
        for _ in 0..4 {
            let block = half_tile(&mut seed);
            let n = block.len();
            let c = compress(&block);
            assert_eq!(decompress(&c, n), block);
            // The low bytes are noise: the split path codes them.
            let mut pre: Vec<u8> = block.iter().step_by(2).copied().collect();
            for i in (1..pre.len()).rev() {
                pre[i] = pre[i].wrapping_sub(pre[i - 1]).wrapping_add(128);
            }
            let code = LiteralCode::new(&pre);
            assert!(code.cost() >= NOISE_BITS * pre.len() as u64);
            // Within 5% of libdeflate's level 1 on the whole block: its matches find this
            // tile's rows of repeated high bytes (4% smaller here; on the bench map's baked
            // pair the whole files differ by 0.3%, docs/BENCHMARKS.md).
            let whole = {
                let mut p = vec![0u8; n];
                let (e, o) = p.split_at_mut(n / 2);
                for (k, pair) in block.chunks_exact(2).enumerate() {
                    e[k] = pair[0];
                    o[k] = pair[1];
                }
                for i in (1..n).rev() {
                    p[i] = p[i].wrapping_sub(p[i - 1]).wrapping_add(128);
                }
                p
            };
            let mut compressor = libdeflater::Compressor::new(LEVEL);
            let mut out = vec![0u8; compressor.zlib_compress_bound(n)];
            let len = compressor.zlib_compress(&whole, &mut out).unwrap();
            assert!(c.len() * 100 <= len * 105, "{} against {len}", c.len());
            assert!(c.len() * 10 < n * 9, "{} of {n} bytes", c.len());
        }
    }

    #[test]
    fn blocks_round_trip_through_openexrs_inverse() {
        let mut seed = 0x9e37_79b9u32;
        for n in [0usize, 1, 2, 7, 64, 4096, 32768 + 3] {
            // Smooth data (compresses) and noise (stored as it is).
            let smooth: Vec<u8> = (0..n).map(|i| ((i / 7) % 251) as u8).collect();
            let noise: Vec<u8> = (0..n)
                .map(|_| {
                    seed ^= seed << 13;
                    seed ^= seed >> 17;
                    seed ^= seed << 5;
                    seed as u8
                })
                .collect();
            if n >= 4096 {
                // Smooth data shrinks several times over (a stored block would pass the rest).
                let c = compress(&smooth);
                assert!(c.len() * 4 < n, "{n}: {} bytes compressed", c.len());
            }
            for block in [smooth, noise] {
                let c = compress(&block);
                assert!(c.len() <= block.len().max(1), "{n}: never larger");
                assert_eq!(decompress(&c, n), block, "{n} bytes");
            }
        }
    }
}
