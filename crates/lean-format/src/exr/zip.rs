//! OpenEXR's ZIP compression of one block, done here instead of by the exr crate, whose
//! deflate runs at a fixed level 4 (2.9x the default bake's time for a pair at 4096^2:
//! docs/BENCHMARKS.md). The format is OpenEXR's: the block's little-endian bytes split into
//! the even-indexed then the odd-indexed ones, each byte replaced by its difference from the
//! one before plus 128, then zlib; a block that does not get smaller is stored as it is.
//! Any OpenEXR reader decompresses it; only the deflate level differs.

// The blocks are built in the host's byte order, which EXR's little-endian must be.
const _: () = assert!(
    cfg!(target_endian = "little"),
    "EXR blocks are written little-endian"
);

/// zlib's level 2: on a 4096^2 pair's tiles, a few percent more bytes than level 4 in well
/// under half the time; level 1 is faster still but stores about a fifth more.
const LEVEL: i32 = 2;

/// The bytes of the compressed block (or `block` itself where compression does not pay).
pub(super) fn compress(block: &[u8]) -> Vec<u8> {
    let n = block.len();
    let mut pre = vec![0u8; n];
    let (even, odd) = pre.split_at_mut(n.div_ceil(2));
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
    // From the end, so that each byte takes its predecessor's value before the change.
    for i in (1..n).rev() {
        pre[i] = pre[i].wrapping_sub(pre[i - 1]).wrapping_add(128);
    }
    let mut out = vec![0u8; zlib_rs::compress_bound(n)];
    let (compressed, rc) =
        zlib_rs::compress_slice(&mut out, &pre, zlib_rs::DeflateConfig::new(LEVEL));
    let len = compressed.len();
    if rc != zlib_rs::ReturnCode::Ok || len >= n {
        return block.to_vec();
    }
    out.truncate(len);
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
            for block in [smooth, noise] {
                let c = compress(&block);
                assert!(c.len() <= block.len().max(1), "{n}: never larger");
                assert_eq!(decompress(&c, n), block, "{n} bytes");
            }
        }
    }
}
