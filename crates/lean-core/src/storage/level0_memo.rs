//! Level 0's PSD repairs, remembered by slope codes. Level 0's covariance is exactly
//! `(bv, bv, 0)`, so [`level0_nearest`] depends on nothing but the codec and B as stored.
//! Half of level 0's texels or more need the repair (in rgba8 nearly all: 16.7 M of a
//! 4096^2 map's 22.4 M chain texels), and they repeat: rgba8 has 65,536 pairs of slope
//! codes, and a map from 8-bit art has at most one pair per distinct colour (5,500 to
//! 72,000 in the maps the tests bake). rgba8 remembers every pair ([`Level0Memo`]); the 16-bit
//! formats remember each thread's latest ones ([`level0_cached`]).

use std::cell::RefCell;
use std::sync::atomic::{AtomicU32, AtomicU64, Ordering};

use super::psd::{Quanta, level0_error, level0_nearest};
use super::{BX, BY, MXX, MXY, MYY};

/// One entry per pair of slope codes: 0 until repaired, then [`KNOWN`], [`SETTLED`] where the
/// closed form settled the texel, and the codes of M.xx, M.yy and M.xy it left (bits 0-7,
/// 8-15, 16-23), also where it did not (the search then starts from them, as it would).
pub(super) struct Level0Memo(Box<[AtomicU32]>);

const KNOWN: u32 = 1 << 31;
const SETTLED: u32 = 1 << 24;

impl Level0Memo {
    pub(super) fn new() -> Self {
        Self((0..1 << 16).map(|_| AtomicU32::new(0)).collect())
    }

    /// [`level0_nearest`] of an rgba8 texel: its M codes in `q` and its covariance error,
    /// `None` where the closed form leaves the texel to the search. Threads that repair the
    /// same slopes at once store the same entry (the repair is a function of the codes).
    #[inline]
    pub(super) fn nearest(
        &self,
        c: &impl Quanta,
        lin: &[f64; 8],
        q: &mut [u32; 8],
        bv: f64,
    ) -> Option<f64> {
        let slot = &self.0[(q[BX] << 8 | q[BY]) as usize];
        let mut entry = slot.load(Ordering::Relaxed);
        if entry == 0 {
            let settled = level0_nearest(c, lin, q, bv).is_some();
            entry = KNOWN | if settled { SETTLED } else { 0 } | q[MXY] << 16 | q[MYY] << 8 | q[MXX];
            slot.store(entry, Ordering::Relaxed);
        }
        q[MXX] = entry & 0xff;
        q[MYY] = entry >> 8 & 0xff;
        q[MXY] = entry >> 16 & 0xff;
        (entry & SETTLED != 0).then(|| settled_error(c, lin, q, bv))
    }
}

/// Pairs of slope codes a thread's cache holds: 768 KiB a thread. A quarter as many let a
/// 4096^2 map of 48,906 colours miss a quarter of its pairs, and took 6-12% longer.
const CACHE_SLOTS: usize = 1 << 16;

/// One thread's latest level-0 repair of a pair of slope codes, in a slot by a hash of the
/// pair: `pair` its codes, `codes` M.xx's, M.yy's and M.xy's after the closed form, `state`
/// [`EMPTY`], [`LEFT`] where the closed form left the texel to the search, or [`SETTLED_SLOT`].
#[derive(Clone, Copy, Default)]
struct Slot {
    pair: u32,
    codes: [u16; 3],
    state: u8,
}

const EMPTY: u8 = 0;
const LEFT: u8 = 1;
const SETTLED_SLOT: u8 = 2;

struct Level0Cache {
    /// The codec whose repairs the slots hold ([`new_owner`]).
    owner: u64,
    slots: Box<[Slot]>,
}

thread_local! {
    static CACHE: RefCell<Level0Cache> = RefCell::new(Level0Cache {
        owner: 0,
        slots: vec![Slot::default(); CACHE_SLOTS].into(),
    });
}

/// A number no other codec has: a cache holds one codec's repairs, and a batch bakes many.
pub(super) fn new_owner() -> u64 {
    static NEXT: AtomicU64 = AtomicU64::new(1);
    NEXT.fetch_add(1, Ordering::Relaxed)
}

/// [`level0_nearest`] of a texel in a 16-bit format (codes below 2^16) of the codec `owner`
/// (from [`new_owner`], one for all the codes `c` gives): remembered in this thread's cache,
/// which a slope pair keeps until another pair with its hash comes.
#[inline]
pub(super) fn level0_cached(
    owner: u64,
    c: &impl Quanta,
    lin: &[f64; 8],
    q: &mut [u32; 8],
    bv: f64,
) -> Option<f64> {
    debug_assert!(q[BX] < 1 << 16 && q[BY] < 1 << 16);
    let (pair, hash) = pair_and_slot(q[BX], q[BY]);
    let slot = CACHE.with_borrow_mut(|cache| {
        if cache.owner != owner {
            cache.slots.fill(Slot::default());
            cache.owner = owner;
        }
        let slot = &mut cache.slots[hash];
        if slot.state == EMPTY || slot.pair != pair {
            let settled = level0_nearest(c, lin, q, bv).is_some();
            *slot = Slot {
                pair,
                codes: [MXX, MYY, MXY].map(|m| q[m] as u16),
                state: if settled { SETTLED_SLOT } else { LEFT },
            };
        }
        *slot
    });
    [q[MXX], q[MYY], q[MXY]] = slot.codes.map(u32::from);
    (slot.state == SETTLED_SLOT).then(|| settled_error(c, lin, q, bv))
}

/// Whether this thread's cache holds the repair of slope codes `(bx, by)` for `owner`.
#[cfg(test)]
fn cache_holds(owner: u64, bx: u32, by: u32) -> bool {
    let (pair, slot) = pair_and_slot(bx, by);
    CACHE.with_borrow(|cache| {
        let slot = &cache.slots[slot];
        cache.owner == owner && slot.state != EMPTY && slot.pair == pair
    })
}

/// A pair of slope codes as one number, and its slot (a multiplicative hash: neighbouring
/// codes spread).
#[inline]
fn pair_and_slot(bx: u32, by: u32) -> (u32, usize) {
    let pair = bx << 16 | by;
    let hash = pair.wrapping_mul(0x9e37_79b1) >> (32 - CACHE_SLOTS.trailing_zeros());
    (pair, hash as usize)
}

/// The covariance error `level0_nearest` returns for the PSD texel it settled on, from its
/// codes (the same values through the same [`level0_error`], so the same bits).
#[inline]
fn settled_error(c: &impl Quanta, lin: &[f64; 8], q: &[u32; 8], bv: f64) -> f64 {
    let (bx, by) = (lin[BX], lin[BY]);
    let vx = c.value(MXX, q[MXX]) - bx * bx;
    let vy = c.value(MYY, q[MYY]) - by * by;
    let cxy = c.value(MXY, q[MXY]) - bx * by;
    level0_error(vx, vy, cxy, bv)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mip::Precision;
    use crate::storage::codec::Codec;
    use crate::storage::psd::HalfCodes;
    use crate::storage::{StorageFormat, psd::tests::uniform};

    /// Every pair of rgba8 slope codes, at scales and base variances a bake uses, from
    /// M codes rounded as a texel's would be: the memo's codes and error (first asked and
    /// asked again) are the closed form's, bit for bit.
    #[test]
    fn remembered_repairs_are_the_closed_forms_for_every_slope_code() {
        let mut rand = uniform(0x9e37_79b9);
        for (sc, bv) in [(1.0, 0.0), (2.0, 1.0 / 256.0), (0.37, 1e-4)] {
            let codec = Codec::new(StorageFormat::Rgba8Unorm, sc, bv, Precision::F64);
            let memo = Level0Memo::new();
            let (mut settled, mut left) = (0, 0);
            for key in 0..1u32 << 16 {
                let mut q = [0u32; 8];
                (q[BX], q[BY]) = (key >> 8, key & 0xff);
                // Whatever M codes the texel came with: the repair must not depend on them.
                for m in [MXX, MYY, MXY] {
                    q[m] = (rand() * 256.0) as u32;
                }
                let lin: [f64; 8] = std::array::from_fn(|i| codec.value(i, q[i]));
                let mut direct = q;
                let expected = level0_nearest(&codec, &lin, &mut direct, bv);
                for _ in 0..2 {
                    let mut ours = q;
                    let got = memo.nearest(&codec, &lin, &mut ours, bv);
                    assert_eq!(ours, direct, "slope codes {key:#06x} at sc {sc}");
                    assert_eq!(got.map(f64::to_bits), expected.map(f64::to_bits));
                }
                if expected.is_some() {
                    settled += 1
                } else {
                    left += 1
                }
            }
            // Both kinds of entry are exercised (the search takes the slopes at the ends of
            // the range, whose squares M's codes cannot hold).
            assert!(settled > 60_000, "{settled} settled at sc {sc}");
            assert!(left > 0, "none left to the search at sc {sc}");
        }
    }

    /// The 16-bit formats' cache, with slope pairs that repeat, collide and alternate with a
    /// second codec's: every answer is the closed form's, bit for bit, hit or miss.
    #[test]
    fn cached_repairs_are_the_closed_forms() {
        let mut rand = uniform(0x51ed_270b);
        let unorm = [(2.0, 0.0), (0.37, 1e-4)].map(|(sc, bv)| {
            (
                Codec::new(StorageFormat::Rgba16Unorm, sc, bv, Precision::F64),
                bv,
            )
        });
        let owners = [new_owner(), new_owner(), new_owner()];
        // A few hundred pairs asked over and over (hits), among fresh ones (misses and
        // collisions), (0, 0) among them: an empty slot must not pass for it.
        let mut common: Vec<(u32, u32)> = (0..300)
            .map(|_| ((rand() * 65536.0) as u32, (rand() * 65536.0) as u32))
            .chain([(0, 0)])
            .collect();
        // Rivals: pairs in the same slots as some common ones, which evict them.
        let rivals: Vec<(u32, u32)> = common[..20]
            .iter()
            .map(|&(bx, by)| {
                let slot = pair_and_slot(bx, by).1;
                (0..u32::MAX)
                    .map(|k| (k >> 16, (k & 0xffff) ^ 0x5a5a))
                    .find(|&(x, y)| (x, y) != (bx, by) && pair_and_slot(x, y).1 == slot)
                    .unwrap()
            })
            .collect();
        common.extend(rivals);
        let (mut asked, mut settled, mut hits) = (0, 0, 0);
        for round in 0..40 {
            for i in 0..2_500 {
                let (bx, by) = if i % 5 == 0 {
                    ((rand() * 65536.0) as u32, (rand() * 65536.0) as u32)
                } else {
                    common[(rand() * common.len() as f64) as usize]
                };
                let mut q: [u32; 8] = std::array::from_fn(|_| (rand() * 65536.0) as u32);
                (q[BX], q[BY]) = (bx, by);
                let which = round % 3;
                if which == 2 {
                    // Half codes: B finite (below 0x7c00 in magnitude).
                    (q[BX], q[BY]) = (q[BX] & 0xbbff, q[BY] & 0xbbff);
                }
                hits += cache_holds(owners[which], q[BX], q[BY]) as u32;
                let (expected, direct, got, ours) = if which < 2 {
                    let (codec, bv) = &unorm[which];
                    let lin: [f64; 8] = std::array::from_fn(|k| codec.value(k, q[k]));
                    let (mut direct, mut ours) = (q, q);
                    let expected = level0_nearest(codec, &lin, &mut direct, *bv);
                    let got = level0_cached(owners[which], codec, &lin, &mut ours, *bv);
                    (expected, direct, got, ours)
                } else {
                    let lin: [f64; 8] = std::array::from_fn(|k| HalfCodes.value(k, q[k]));
                    let (mut direct, mut ours) = (q, q);
                    let expected = level0_nearest(&HalfCodes, &lin, &mut direct, 1.0 / 512.0);
                    let got = level0_cached(owners[2], &HalfCodes, &lin, &mut ours, 1.0 / 512.0);
                    (expected, direct, got, ours)
                };
                assert_eq!(ours, direct, "codec {which}, slope codes {bx:#x} {by:#x}");
                assert_eq!(got.map(f64::to_bits), expected.map(f64::to_bits));
                asked += 1;
                settled += expected.is_some() as u32;
            }
        }
        assert!(settled > asked / 2, "{settled} of {asked} settled");
        assert!(hits > asked / 2, "{hits} of {asked} remembered");
    }
}
