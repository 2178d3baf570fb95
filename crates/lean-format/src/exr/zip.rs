//! OpenEXR's ZIP compression of one block, done here instead of by the exr crate, whose
//! deflate runs at a fixed level 4 (2.9x the default bake's time for a pair at 4096^2:
//! docs/BENCHMARKS.md), with libdeflate, the fastest deflate here. The format is OpenEXR's: the block's little-endian bytes split into
//! the even-indexed then the odd-indexed ones, each byte replaced by its difference from the
//! one before plus 128, then zlib; a block that does not get smaller is stored as it is.
//! Any OpenEXR reader decompresses it; only the deflate level differs.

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
    thread_local! {
        // One compressor a thread: its state is allocated once, not once a tile.
        static COMPRESSOR: std::cell::RefCell<libdeflater::Compressor> =
            std::cell::RefCell::new(libdeflater::Compressor::new(LEVEL));
    }
    COMPRESSOR.with_borrow_mut(|compressor| {
        let mut out = vec![0u8; compressor.zlib_compress_bound(n)];
        match compressor.zlib_compress(&pre, &mut out) {
            Ok(len) if len < n => {
                out.truncate(len);
                out
            }
            _ => block.to_vec(),
        }
    })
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
