//! PNG's five row filters undone (PNG spec section 9), for 3 and 4 bytes per pixel. Each
//! filter is its own loop over whole pixels so that the compiler keeps the pixel in
//! registers; only Sub, Average and Paeth carry a dependency from pixel to pixel.

/// The rows of one image: undoes each row's filter against the previous unfiltered row.
pub(super) struct Rows {
    /// The row just unfiltered, and the one before it (zeros before the first row).
    current: Vec<u8>,
    previous: Vec<u8>,
    bytes_per_pixel: usize,
}

impl Rows {
    pub(super) fn new(row_len: usize, bytes_per_pixel: usize) -> Self {
        Self {
            current: vec![0; row_len],
            previous: vec![0; row_len],
            bytes_per_pixel,
        }
    }

    /// Unfilter one filtered row (its filter type byte, then its bytes). An unknown filter
    /// type is returned as the error.
    pub(super) fn next(&mut self, filtered: &[u8]) -> Result<&[u8], u8> {
        std::mem::swap(&mut self.current, &mut self.previous);
        let (kind, src) = (filtered[0], &filtered[1..]);
        let (out, up) = (&mut self.current[..], &self.previous[..]);
        match self.bytes_per_pixel {
            3 => unfilter::<3>(kind, src, up, out)?,
            4 => unfilter::<4>(kind, src, up, out)?,
            n => unreachable!("{n} bytes per pixel"),
        }
        Ok(&self.current)
    }
}

/// Undo filter `kind` of `src` into `out`, with `up` the previous unfiltered row.
fn unfilter<const N: usize>(kind: u8, src: &[u8], up: &[u8], out: &mut [u8]) -> Result<(), u8> {
    match kind {
        0 => out.copy_from_slice(src),
        1 => {
            let mut left = [0u8; N];
            for ((o, s), _) in pixels::<N>(out, src, up) {
                for k in 0..N {
                    left[k] = s[k].wrapping_add(left[k]);
                }
                o.copy_from_slice(&left);
            }
        }
        2 => {
            for ((o, s), u) in out.iter_mut().zip(src).zip(up) {
                *o = s.wrapping_add(*u);
            }
        }
        3 => {
            let mut left = [0u8; N];
            for ((o, s), u) in pixels::<N>(out, src, up) {
                for k in 0..N {
                    let mean = ((left[k] as u16 + u[k] as u16) >> 1) as u8;
                    left[k] = s[k].wrapping_add(mean);
                }
                o.copy_from_slice(&left);
            }
        }
        4 => {
            let (mut left, mut up_left) = ([0u8; N], [0u8; N]);
            for ((o, s), u) in pixels::<N>(out, src, up) {
                for k in 0..N {
                    left[k] = s[k].wrapping_add(paeth(left[k], u[k], up_left[k]));
                }
                up_left.copy_from_slice(u);
                o.copy_from_slice(&left);
            }
        }
        other => return Err(other),
    }
    Ok(())
}

/// The pixels of a row: (out, src) and up.
type Pixels<'a> = std::iter::Zip<
    std::iter::Zip<std::slice::ChunksExactMut<'a, u8>, std::slice::ChunksExact<'a, u8>>,
    std::slice::ChunksExact<'a, u8>,
>;

fn pixels<'a, const N: usize>(out: &'a mut [u8], src: &'a [u8], up: &'a [u8]) -> Pixels<'a> {
    out.chunks_exact_mut(N)
        .zip(src.chunks_exact(N))
        .zip(up.chunks_exact(N))
}

/// The Paeth predictor: of left (a), up (b) and up-left (c), the one nearest a + b - c,
/// ties going to a, then b. Written as two selects rather than the spec's if-chain: on
/// photographic data the branches are unpredictable, and this is the loop's critical path.
fn paeth(a: u8, b: u8, c: u8) -> u8 {
    let (a16, b16, c16) = (a as i16, b as i16, c as i16);
    let pa = (b16 - c16).abs();
    let pb = (a16 - c16).abs();
    let pc = (a16 + b16 - 2 * c16).abs();
    let (nearer_of_b_c, distance) = if pb <= pc { (b, pb) } else { (c, pc) };
    if pa <= distance { a } else { nearer_of_b_c }
}

#[cfg(test)]
mod tests {
    use super::paeth;

    /// The spec's own formulation (PNG section 9.4), for every input.
    #[test]
    fn paeth_is_the_specs_predictor_for_every_input() {
        for a in 0..=255u8 {
            for b in 0..=255u8 {
                for c in 0..=255u8 {
                    let p = a as i32 + b as i32 - c as i32;
                    let (pa, pb, pc) = (
                        (p - a as i32).abs(),
                        (p - b as i32).abs(),
                        (p - c as i32).abs(),
                    );
                    let spec = if pa <= pb && pa <= pc {
                        a
                    } else if pb <= pc {
                        b
                    } else {
                        c
                    };
                    assert_eq!(paeth(a, b, c), spec, "{a} {b} {c}");
                }
            }
        }
    }
}
