//! The box filter of one MIP step, and its row kernel (shared with the pass over level 0,
//! `crate::pass`, which filters level 1 as it decodes).

use rayon::prelude::*;

use super::axis_weights;
use crate::moments::{Real, moments_of};
use crate::normal::NormalMap;

/// The rows of the level a filter step reads.
pub(super) trait FineRows<T>: Sync {
    /// Per-thread buffers.
    type Scratch: Default + Send;
    /// Row `y`, as moments in layout order.
    fn row<'a>(&'a self, y: usize, s: &'a mut Self::Scratch) -> &'a [[T; 8]];
}

/// A stored level (`.1` is its width).
pub(super) struct Stored<'a, T>(pub &'a [[T; 8]], pub usize);

impl<T: Real> FineRows<T> for Stored<'_, T> {
    type Scratch = ();
    fn row<'a>(&'a self, y: usize, _: &'a mut ()) -> &'a [[T; 8]] {
        &self.0[y * self.1..(y + 1) * self.1]
    }
}

/// Level 0: the moments of the normals, row by row.
pub(super) struct FromNormals<'a>(pub &'a NormalMap);

impl<T: Real> FineRows<T> for FromNormals<'_> {
    type Scratch = (Vec<glam::Vec3>, Vec<[T; 8]>);
    fn row<'a>(&'a self, y: usize, (ns, ms): &'a mut Self::Scratch) -> &'a [[T; 8]] {
        let row = self.0.row(y as u32, ns);
        ms.clear();
        ms.extend(row.iter().map(|&n| moments_of::<T>(n)));
        ms
    }
}

/// One level of the box filter over the fine rows `src`. Each coarse texel sums its fine
/// texels in a fixed order (rows, then columns), whatever the thread count.
pub(super) fn downsample<T: Real>(
    sw: u32,
    sh: u32,
    dw: u32,
    dh: u32,
    src: &impl FineRows<T>,
) -> Vec<[T; 8]> {
    let (wx, wy) = (weights::<T>(sw, dw), weights::<T>(sh, dh));
    let half = (sw == 2 * dw).then(|| T::from_f64(0.5));
    let mut out = vec![[T::default(); 8]; dw as usize * dh as usize];
    // Each fine row is added into the coarse row as soon as it is read: one scratch serves.
    out.par_chunks_mut(dw as usize).enumerate().for_each_init(
        Default::default,
        |scratch, (oy, row)| {
            let (fy, wys) = &wy[oy];
            for (dy, &wyv) in wys.iter().enumerate() {
                add_row(row, src.row(fy + dy, scratch), wyv, &wx, half, dy == 0);
            }
        },
    );
    out
}

/// [`axis_weights`] in the chain's precision.
pub(crate) fn weights<T: Real>(src: u32, dst: u32) -> Vec<(usize, Vec<T>)> {
    axis_weights(src, dst)
        .into_iter()
        .map(|(f, w)| (f, w.into_iter().map(T::from_f64).collect()))
        .collect()
}

/// `acc += wyv * (the x-filtered fine row)`, term by term in the order of the general filter:
/// `acc = acc + (wyv * wx) * t` for each fine texel `t` left to right, starting from zero when
/// `first` (the coarse row's first fine row). `half` is the x weight when the width is even
/// (every coarse texel is two fine texels), the fast case.
///
/// The first row assigns rather than adds to what is there: the level's fresh memory is then
/// first touched by a write. (Reading it first maps the kernel's shared zero page, and the
/// write that follows copies it and flushes the other core's TLB: 20% of a 4096^2 bake.)
pub(crate) fn add_row<T: Real>(
    acc: &mut [[T; 8]],
    fine: &[[T; 8]],
    wyv: T,
    wx: &[(usize, Vec<T>)],
    half: Option<T>,
    first: bool,
) {
    crate::simd::dispatch!(
        avx2 => add_row_avx2(acc, fine, wyv, wx, half, first),
        add_row_body(acc, fine, wyv, wx, half, first),
    )
}

/// [`add_row_body`] for AVX2: a texel's 8 f32 moments are one register (same operations,
/// same bits).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn add_row_avx2<T: Real>(
    acc: &mut [[T; 8]],
    fine: &[[T; 8]],
    wyv: T,
    wx: &[(usize, Vec<T>)],
    half: Option<T>,
    first: bool,
) {
    add_row_body(acc, fine, wyv, wx, half, first)
}

#[inline(always)]
fn add_row_body<T: Real>(
    acc: &mut [[T; 8]],
    fine: &[[T; 8]],
    wyv: T,
    wx: &[(usize, Vec<T>)],
    half: Option<T>,
    first: bool,
) {
    let add = |a: &mut [T; 8], start: [T; 8], w: T, t: &[T; 8]| {
        *a = std::array::from_fn(|c| start[c] + w * t[c]);
    };
    let zero = [T::default(); 8];
    match half {
        Some(h) => {
            let w = wyv * h;
            for (a, pair) in acc.iter_mut().zip(fine.chunks_exact(2)) {
                let start = if first { zero } else { *a };
                add(a, start, w, &pair[0]);
                let start = *a;
                add(a, start, w, &pair[1]);
            }
        }
        None => {
            for (a, (fx, wxs)) in acc.iter_mut().zip(wx) {
                for (dx, &wxv) in wxs.iter().enumerate() {
                    let start = if first && dx == 0 { zero } else { *a };
                    add(a, start, wyv * wxv, &fine[fx + dx]);
                }
            }
        }
    }
}
