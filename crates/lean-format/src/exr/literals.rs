//! Deflate blocks of literals only (RFC 1951, a dynamic Huffman block without LZ77 matches):
//! what the half floats' bytes get in a ZIP block whose low bytes are noise. After OpenEXR's
//! predictor the low bytes are mantissa noise (order-0 entropy about 6.3 of 8 bits on a baked
//! map), where LZ77 finds next to nothing: libdeflate's level 1 takes them to the size their
//! byte histogram gives (79% against 80%); the high bytes are few values, which a code of
//! their own takes about as far as its matches do. Huffman coding alone gets those sizes for
//! a small part of its time (docs/BENCHMARKS.md).

/// Deflate's bit stream: fields least significant bit first, Huffman codes reversed to match.
pub(super) struct Bits {
    out: Vec<u8>,
    acc: u64,
    n: u32,
}

impl Bits {
    pub(super) fn with_capacity(bytes: usize) -> Self {
        Bits {
            out: Vec::with_capacity(bytes),
            acc: 0,
            n: 0,
        }
    }

    /// Whole bytes, where the stream is at a byte boundary (the zlib header).
    pub(super) fn bytes(&mut self, b: &[u8]) {
        debug_assert_eq!(self.n, 0);
        self.out.extend_from_slice(b);
    }

    #[inline(always)]
    fn put(&mut self, v: u32, count: u32) {
        self.acc |= (v as u64) << self.n;
        self.n += count;
        if self.n >= 32 {
            self.out.extend_from_slice(&(self.acc as u32).to_le_bytes());
            self.acc >>= 32;
            self.n -= 32;
        }
    }

    /// Pad to the next byte boundary and move every whole byte out.
    fn pad_to_byte(&mut self) {
        self.put(0, (8 - self.n % 8) % 8);
        while self.n > 0 {
            self.out.push(self.acc as u8);
            self.acc >>= 8;
            self.n -= 8;
        }
    }

    /// Each byte of `data` as its entry of `table` (code in the low 16 bits, length above),
    /// branch-free: two codes (at most 30 bits) join the at most 7 bits left over, then 8
    /// bytes are stored and the pointer moves by the whole ones among them.
    fn put_bytes(&mut self, data: &[u8], table: &[u32; 256]) {
        while self.n >= 8 {
            self.out.push(self.acc as u8);
            self.acc >>= 8;
            self.n -= 8;
        }
        let start = self.out.len();
        // At most 15 bits a byte, and 8 bytes of slack for the last store.
        self.out.resize(start + 2 * data.len() + 8, 0);
        let (mut acc, mut n, mut pos) = (self.acc, self.n, start);
        let buf = &mut self.out[..];
        let mut pairs = data.chunks_exact(2);
        for pair in &mut pairs {
            let (a, b) = (table[pair[0] as usize], table[pair[1] as usize]);
            acc |= u64::from(a & 0xffff) << n;
            n += a >> 16;
            acc |= u64::from(b & 0xffff) << n;
            n += b >> 16;
            buf[pos..pos + 8].copy_from_slice(&acc.to_le_bytes());
            let whole = n >> 3;
            pos += whole as usize;
            acc >>= whole * 8;
            n &= 7;
        }
        self.out.truncate(pos);
        (self.acc, self.n) = (acc, n);
        for &b in pairs.remainder() {
            let e = table[b as usize];
            self.put(e & 0xffff, e >> 16);
        }
    }

    /// The stream's bytes, padded to a whole byte after its last block.
    pub(super) fn finish(mut self) -> Vec<u8> {
        self.pad_to_byte();
        self.out
    }
}

/// The literal code of one block of bytes: its Huffman code lengths (at most 15 bits) and
/// the size it codes the block to.
pub(super) struct LiteralCode {
    /// Code lengths of the 256 byte values and end-of-block.
    lengths: [u8; 257],
    /// The block's bits under the code (the block's header left out).
    cost: u64,
}

/// End-of-block, the one length/literal symbol beside the bytes.
const END: usize = 256;

impl LiteralCode {
    pub(super) fn new(data: &[u8]) -> Self {
        // Four counts a value, summed after: consecutive equal bytes do not wait on each
        // other's increment.
        let mut counts = [[0u32; 256]; 4];
        let mut quads = data.chunks_exact(4);
        for q in &mut quads {
            for (k, &b) in q.iter().enumerate() {
                counts[k][b as usize] += 1;
            }
        }
        for &b in quads.remainder() {
            counts[0][b as usize] += 1;
        }
        let mut freq = [0u64; 257];
        for (v, f) in freq.iter_mut().take(256).enumerate() {
            *f = counts.iter().map(|c| u64::from(c[v])).sum();
        }
        freq[END] = 1;
        let mut lengths = [0u8; 257];
        lengths.copy_from_slice(&limited_lengths(&freq, 15));
        let cost = freq.iter().zip(&lengths).map(|(&f, &l)| f * l as u64).sum();
        LiteralCode { lengths, cost }
    }

    /// Bits the block's data takes under this code.
    pub(super) fn cost(&self) -> u64 {
        self.cost
    }

    /// Write `data` (the bytes the code was made for) as one block.
    pub(super) fn write(&self, data: &[u8], bits: &mut Bits, last: bool) {
        // The code lengths: 257 literal/length codes, then one distance code of length 0
        // (RFC 1951 3.2.7: the block holds literals only), coded with the code length code.
        const ORDER: [usize; 19] = [
            16, 17, 18, 0, 8, 7, 9, 6, 10, 5, 11, 4, 12, 3, 13, 2, 14, 1, 15,
        ];
        let seq = self.lengths.iter().copied().chain([0u8]);
        let mut freq = [0u64; 19];
        for l in seq.clone() {
            freq[l as usize] += 1;
        }
        let cl = limited_lengths(&freq, 7);
        let clen_codes = codes(&cl);
        let hclen = ORDER
            .iter()
            .rposition(|&s| cl[s] > 0)
            .map_or(4, |i| (i + 1).max(4));
        bits.put(u32::from(last), 1);
        bits.put(2, 2); // dynamic Huffman codes
        bits.put(0, 5); // HLIT: 257 codes
        bits.put(0, 5); // HDIST: 1 code
        bits.put((hclen - 4) as u32, 4);
        for &s in &ORDER[..hclen] {
            bits.put(cl[s] as u32, 3);
        }
        for l in seq {
            bits.put(clen_codes[l as usize], cl[l as usize] as u32);
        }
        let lit = codes(&self.lengths);
        let mut table = [0u32; 256];
        for (t, (&c, &l)) in table.iter_mut().zip(lit.iter().zip(&self.lengths)) {
            *t = c | (l as u32) << 16;
        }
        bits.put_bytes(data, &table);
        bits.put(lit[END], self.lengths[END] as u32);
    }
}

/// Huffman code lengths of at most `limit` bits for `freq` (0 for unused symbols). Where the
/// optimal code is too deep, the frequencies are flattened (halved, each kept at least 1) and
/// the code rebuilt: it stays a complete prefix code, and all-equal frequencies, which the
/// flattening ends at, give a balanced one (depth 9 for 257 symbols).
fn limited_lengths(freq: &[u64], limit: u8) -> Vec<u8> {
    let mut f = freq.to_vec();
    loop {
        let lengths = huffman_lengths(&f);
        if lengths.iter().all(|&l| l <= limit) {
            return lengths;
        }
        for x in f.iter_mut().filter(|x| **x > 0) {
            *x = (*x / 2).max(1);
        }
    }
}

/// Optimal (unlimited) code lengths, by the two-queue Huffman construction: leaves sorted by
/// weight, internal nodes made in order of weight, so the lighter of the two queues' heads is
/// always the next node to join.
fn huffman_lengths(freq: &[u64]) -> Vec<u8> {
    let mut lengths = vec![0u8; freq.len()];
    // Weight and symbol in one key (weights stay below 2^48: blocks are far smaller), so
    // the sort compares integers.
    let mut leaves: Vec<u64> = freq
        .iter()
        .enumerate()
        .filter(|&(_, &w)| w > 0)
        .map(|(i, &w)| (w << 16) | i as u64)
        .collect();
    let symbol = |key: u64| (key & 0xffff) as usize;
    match leaves.len() {
        0 => return lengths,
        1 => {
            lengths[symbol(leaves[0])] = 1;
            return lengths;
        }
        _ => {}
    }
    leaves.sort_unstable();
    let m = leaves.len();
    let mut weight: Vec<u64> = leaves.iter().map(|l| l >> 16).collect();
    weight.resize(2 * m - 1, 0);
    let mut parent = vec![0usize; 2 * m - 1];
    let (mut leaf, mut inner) = (0usize, m);
    for node in m..2 * m - 1 {
        let mut take = || {
            let from_leaf = leaf < m && (inner >= node || weight[leaf] <= weight[inner]);
            let i = if from_leaf { &mut leaf } else { &mut inner };
            *i += 1;
            *i - 1
        };
        let (a, b) = (take(), take());
        weight[node] = weight[a] + weight[b];
        parent[a] = node;
        parent[b] = node;
    }
    // Parents come after their children: depths from the root down.
    let mut depth = vec![0u8; 2 * m - 1];
    for node in (0..2 * m - 2).rev() {
        depth[node] = depth[parent[node]] + 1;
    }
    for (k, &key) in leaves.iter().enumerate() {
        lengths[symbol(key)] = depth[k];
    }
    lengths
}

/// Canonical codes for `lengths` (RFC 1951 3.2.2), bit-reversed for the LSB-first stream.
fn codes(lengths: &[u8]) -> Vec<u32> {
    let mut count = [0u32; 16];
    for &l in lengths {
        count[l as usize] += 1;
    }
    count[0] = 0;
    let mut next = [0u32; 16];
    let mut code = 0u32;
    for bits in 1..16 {
        code = (code + count[bits - 1]) << 1;
        next[bits] = code;
    }
    lengths
        .iter()
        .map(|&l| {
            if l == 0 {
                return 0;
            }
            let c = next[l as usize];
            next[l as usize] += 1;
            c.reverse_bits() >> (32 - l as u32)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A raw deflate stream of `data` in one literal block, inflated by zlib-rs.
    fn round_trip(data: &[u8]) {
        let code = LiteralCode::new(data);
        let mut bits = Bits::with_capacity(data.len());
        // zlib header (deflate, 32 KiB window, fastest), then the block, then Adler-32.
        bits.bytes(&[0x78, 0x01]);
        code.write(data, &mut bits, true);
        let mut out = bits.finish();
        out.extend_from_slice(&libdeflater::adler32(data).to_be_bytes());
        let mut back = vec![0u8; data.len()];
        let (got, rc) = zlib_rs::decompress_slice(&mut back, &out, Default::default());
        assert_eq!(rc, zlib_rs::ReturnCode::Ok, "{} bytes", data.len());
        assert_eq!(got, data);
        // The block's size is its header plus the code's cost.
        assert!((code.cost() as usize).div_ceil(8) <= out.len());
    }

    #[test]
    fn literal_blocks_inflate_to_their_bytes() {
        let mut seed = 0x2545_f491u32;
        let mut noise = || {
            seed ^= seed << 13;
            seed ^= seed >> 17;
            seed ^= seed << 5;
            seed
        };
        round_trip(&[]);
        round_trip(&[7]);
        round_trip(&[0; 1000]);
        round_trip(&(0..=255).collect::<Vec<u8>>());
        let uniform: Vec<u8> = (0..70_000).map(|_| noise() as u8).collect();
        round_trip(&uniform);
        // Mantissa-like: a few values common, the rest rare.
        let skewed: Vec<u8> = (0..50_000)
            .map(|_| {
                let r = noise();
                if r % 4 != 0 {
                    (r >> 8) as u8 & 7
                } else {
                    (r >> 8) as u8
                }
            })
            .collect();
        round_trip(&skewed);
    }

    #[test]
    fn deep_codes_are_limited_and_stay_complete() {
        // Fibonacci weights make the optimal code as deep as there are symbols.
        let mut fib = vec![1u64, 1];
        while fib.len() < 40 {
            fib.push(fib[fib.len() - 1] + fib[fib.len() - 2]);
        }
        assert!(huffman_lengths(&fib).iter().any(|&l| l > 15));
        let lengths = limited_lengths(&fib, 15);
        assert!(lengths.iter().all(|&l| (1..=15).contains(&l)));
        // Kraft's sum is exactly 1: a complete prefix code, as inflate requires.
        let kraft: f64 = lengths.iter().map(|&l| 0.5f64.powi(l as i32)).sum();
        assert_eq!(kraft, 1.0);
        // A block whose byte counts are Fibonacci numbers inflates too.
        let data: Vec<u8> = fib[..20]
            .iter()
            .enumerate()
            .flat_map(|(i, &f)| std::iter::repeat_n(i as u8, f as usize))
            .collect();
        round_trip(&data);
    }

    #[test]
    fn optimal_lengths_match_a_known_code() {
        // RFC 1951 3.2.2's example alphabet ABCDEFGH with lengths (3, 3, 3, 3, 3, 2, 4, 4)
        // comes from weights like these; the total cost is the optimum's.
        let freq = [10u64, 10, 10, 10, 10, 20, 5, 5];
        let lengths = huffman_lengths(&freq);
        let cost: u64 = freq.iter().zip(&lengths).map(|(&f, &l)| f * l as u64).sum();
        assert_eq!(cost, 230, "{lengths:?}");
        assert_eq!(
            codes(&[3, 3, 3, 3, 3, 2, 4, 4]),
            // 010 011 100 101 110 00 1110 1111, each reversed.
            [0b010, 0b110, 0b001, 0b101, 0b011, 0b00, 0b0111, 0b1111]
        );
    }
}
