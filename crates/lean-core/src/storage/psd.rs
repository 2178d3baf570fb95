//! The PSD repair: rounding the moments to their stored codes can leave `M - B B^T`
//! indefinite (at level 0, where the true covariance is zero, it often does). A texel that
//! is not PSD moves to the PSD texel nearest the exact one: B as stored, the codes of M
//! chosen so that the covariance error (the entry-wise largest difference from the float
//! chain's covariance, the error `s_max` comes from) is the least any PSD choice has.

use std::cell::Cell;

use half::f16;

use super::{BX, BY, Codec, MXX, MXY, MYY};

#[cfg(target_arch = "x86_64")]
pub(super) mod first_bound;

/// What [`fix_texel`]'s first bound found of a texel, where something else worked it out
/// ([`first_bound`]).
#[derive(Clone, Copy, Debug)]
pub(super) enum FirstBound {
    /// The bound meets the floor: the texel's covariance error and its codes of M.xx, M.yy
    /// and M.xy, as `fix_texel` gives them.
    Settled(f64, [u32; 3]),
    /// It does not: where [`search`] starts.
    Search(Bound),
    /// Not worked out: `fix_texel` from the start.
    Unknown,
}

/// Where the search past the first bound starts.
#[derive(Clone, Copy, Debug)]
pub(super) struct Bound {
    /// The bound's texel, if it found one: its error and codes of M.xx, M.yy and M.xy.
    pub(super) best: Option<(f64, [u32; 3])>,
    /// The least error any texel can have.
    pub(super) floor: f64,
    /// How near the nearest M.xy code comes to B.x B.y.
    pub(super) s_min: f64,
}

/// A covariance `(xx, yy, xy)` is positive semi-definite.
#[inline]
pub(super) fn is_psd(cov: &[f64; 3]) -> bool {
    cov[0] >= 0.0 && cov[1] >= 0.0 && cov[0] * cov[1] >= cov[2] * cov[2]
}

/// Largest entry-wise difference of two covariances.
#[inline]
pub(super) fn cov_error(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    (a[0] - b[0])
        .abs()
        .max((a[1] - b[1]).abs())
        .max((a[2] - b[2]).abs())
}

/// Stepping between adjacent codes of one channel encoding, and decoding a code (what the
/// PSD repair needs). [`Codec`] covers every format; [`HalfCodes`] is RGBA16F's fast path.
pub(super) trait Quanta {
    /// The next code up (larger value), if any.
    fn step_up(&self, q: u32) -> Option<u32>;
    /// The next code down (smaller value), if any.
    fn step_down(&self, q: u32) -> Option<u32>;
    /// Linear value of channel `c` from its bit code (the shader's unpack of one channel).
    fn value(&self, c: usize, q: u32) -> f64;
    /// The code of channel `c` nearest to linear value `v`.
    fn code_near(&self, c: usize, v: f64) -> u32;
}

impl Quanta for Codec {
    fn step_up(&self, q: u32) -> Option<u32> {
        self.code_of_ordered(self.ordered(q) + 1)
    }
    fn step_down(&self, q: u32) -> Option<u32> {
        self.code_of_ordered(self.ordered(q) - 1)
    }
    #[inline]
    fn value(&self, c: usize, q: u32) -> f64 {
        Codec::value(self, c, q)
    }
    fn code_near(&self, c: usize, v: f64) -> u32 {
        self.quantise(self.pack(c, v))
    }
}

/// RGBA16F codes: unscaled, sign-magnitude halves, never stepping into Inf or NaN.
pub(super) struct HalfCodes;

impl HalfCodes {
    #[inline]
    fn ordered(q: u32) -> i32 {
        let mag = (q & 0x7fff) as i32;
        if q & 0x8000 != 0 { -mag } else { mag }
    }
    #[inline]
    fn code(o: i32) -> Option<u32> {
        match o {
            o if o.abs() > 0x7bff => None,
            o if o >= 0 => Some(o as u32),
            o => Some(0x8000 | (-o) as u32),
        }
    }
}

impl Quanta for HalfCodes {
    #[inline]
    fn step_up(&self, q: u32) -> Option<u32> {
        Self::code(Self::ordered(q) + 1)
    }
    #[inline]
    fn step_down(&self, q: u32) -> Option<u32> {
        Self::code(Self::ordered(q) - 1)
    }
    #[inline(always)]
    fn value(&self, _c: usize, q: u32) -> f64 {
        half_value(q as u16)
    }
    #[inline(always)]
    fn code_near(&self, _c: usize, v: f64) -> u32 {
        half_bits(v as f32) as u32
    }
}

/// A half's value, exactly, by moving its bits: the search decodes codes by the million, and
/// `half`'s conversion checks for F16C at every call and cannot be inlined.
#[inline(always)]
fn half_value(h: u16) -> f64 {
    let sign = if h & 0x8000 != 0 { -1.0 } else { 1.0 };
    let man = (h & 0x3ff) as u64;
    match (h >> 10) & 0x1f {
        0 => sign * man as f64 * (1.0 / (1u64 << 24) as f64),
        0x1f => special(h),
        // Rebias the exponent (15 to 1023) and widen the mantissa (10 bits to 52).
        e => sign * f64::from_bits(((e as u64 + 1008) << 52) | (man << 42)),
    }
}

/// The half nearest `x` (ties to even), as F16C's `vcvtps2ph` rounds it: the code of a
/// value rounded first to f32, as `half`'s `f16::from_f64` gives it where F16C is there,
/// now on every machine, and inlined.
#[inline(always)]
fn half_bits(x: f32) -> u16 {
    let bits = x.to_bits();
    let sign = (bits >> 16) & 0x8000;
    let exp = (bits >> 23) & 0xff;
    let man = bits & 0x007f_ffff;
    if exp == 0xff {
        // Infinity, or a NaN kept quiet.
        let nan = if man == 0 { 0 } else { 0x0200 | (man >> 13) };
        return (sign | 0x7c00 | nan) as u16;
    }
    let e = exp as i32 - 127 + 15;
    if e >= 0x1f {
        return (sign | 0x7c00) as u16;
    }
    // The bits that go, and where the half's last kept bit is: ties round to even.
    let round = |kept: u32, dropped: u32, half: u32| -> u32 {
        kept + u32::from(dropped > half || (dropped == half && kept & 1 == 1))
    };
    if e <= 0 {
        // A subnormal half (or zero): the implicit bit joins the mantissa.
        let shift = (14 - e) as u32;
        if shift > 24 {
            return sign as u16;
        }
        let m = man | 0x0080_0000;
        let kept = m >> shift;
        let dropped = m & ((1 << shift) - 1);
        return (sign | round(kept, dropped, 1 << (shift - 1))) as u16;
    }
    // A carry out of the mantissa moves to the next exponent, or to infinity: both right.
    let kept = ((e as u32) << 10) | (man >> 13);
    (sign | round(kept, man & 0x1fff, 0x1000)) as u16
}

/// Infinities and NaNs, out of the inlined path.
#[cold]
fn special(h: u16) -> f64 {
    f16::from_bits(h).to_f64()
}

/// Codes a diagonal's search goes from the code nearest its target (each way).
const REACH: usize = 64;

/// A code of a diagonal channel: (code, variance, |variance - target|).
type Item = (u32, f64, f64);

thread_local! {
    /// The search's two lists of codes, one thread's, kept from texel to texel: one repaired
    /// texel in five is searched, and allocating both lists cost it a tenth of its time.
    static LISTS: Cell<[Vec<Item>; 2]> = const { Cell::new([Vec::new(), Vec::new()]) };
}

/// Make one texel's decoded covariance PSD with the least covariance error against
/// `truth`: B stays as stored, M's codes move to the nearest PSD texel (ties: the first
/// found, smallest variance errors first). `lin` holds the linear values `q` decodes to.
/// Returns the covariance error.
pub(super) fn fix_texel(
    c: &impl Quanta,
    lin: &[f64; 8],
    q: &mut [u32; 8],
    truth: &[f64; 3],
) -> f64 {
    let (bx, by) = (lin[BX], lin[BY]);
    // Each diagonal's code of least error: most texels are settled by these alone (the
    // bound below meets the floor), and the search's ordered lists are made only where not.
    let (x0, y0) = (
        least_error_code(c, MXX, bx * bx, truth[0]),
        least_error_code(c, MYY, by * by, truth[1]),
    );
    let mut best: Option<(f64, [u32; 3])> = None;
    // No M.xy code gives a covariance nearer 0 than the code nearest B.x B.y: a pair of
    // variances whose product is below its square fits no M.xy (the common case, skipped
    // before the codes around are tried).
    let s_min = xy_distance(c, bx * by);
    // A first bound: each diagonal's nearest code with the other raised straight to what
    // the determinant needs. The search below only looks at pairs that can beat it.
    let raised = |m: usize, b2: f64, need: f64, target: f64| -> Option<Item> {
        if !need.is_finite() {
            return None;
        }
        let k = first_code_above(c, m, b2, need)?;
        let v = c.value(m, k) - b2;
        v.is_finite().then(|| (k, v, (v - target).abs()))
    };
    let need = |v: f64| {
        if v > 0.0 {
            s_min * s_min / v
        } else {
            f64::INFINITY
        }
    };
    if let (Some((kx, vx, ex)), Some((ky, vy, ey))) = (x0, y0) {
        let mut shared: Option<XyCodes> = None;
        let mut try_pair = |((kx, vx, ex), (ky, vy, ey)): (Item, Item)| {
            let r = (vx * vy).sqrt();
            let centre = truth[2].clamp(-r, r);
            let codes = match shared.take() {
                Some(codes) if codes.centre.to_bits() == centre.to_bits() => codes,
                _ => XyCodes::around(c, bx * by, centre, truth[2]),
            };
            let fit = codes.fitting(vx, vy);
            shared = Some(codes);
            fit.map(|(kxy, exy)| (ex.max(ey).max(exy), [kx, ky, kxy]))
        };
        if let Some(y) = raised(MYY, by * by, need(vx).max(0.0), truth[1]) {
            best = try_pair(((kx, vx, ex), y));
        }
        // The second pair keeps y0's code and moves x off x0, whose error is the least of any
        // x code with a variance >= 0: its error is at least `ex.max(ey)`, and it replaces
        // the first only with less. Where the first has no more (most texels), it is not made.
        if !best.is_some_and(|(e, _)| e <= ex.max(ey))
            && let Some(x) = raised(MXX, bx * bx, need(vy).max(0.0), truth[0])
            && let Some((e, codes)) = try_pair((x, (ky, vy, ey)))
            && best.is_none_or(|(b, _)| e < b)
        {
            best = Some((e, codes));
        }
    }
    // No texel has less error than each channel's nearest code alone: a texel found with
    // that error is the nearest, and the first found is kept, as the search would keep it.
    let floor = {
        let exy = xy_distance(c, bx * by + truth[2]);
        let ex = x0.map_or(f64::INFINITY, |x| x.2);
        let ey = y0.map_or(f64::INFINITY, |y| y.2);
        ex.max(ey).max(exy)
    };
    if let Some((e, codes)) = best.filter(|&(e, _)| e <= floor) {
        [q[MXX], q[MYY], q[MXY]] = codes;
        return e;
    }
    search(c, lin, q, truth, Bound { best, floor, s_min })
}

/// [`fix_texel`] past its first bound, which did not meet the floor: the pairs of diagonal
/// codes in order of error, each with the M.xy code that fits it best, until none can do
/// better than the best found.
pub(super) fn search(
    c: &impl Quanta,
    lin: &[f64; 8],
    q: &mut [u32; 8],
    truth: &[f64; 3],
    bound: Bound,
) -> f64 {
    let (bx, by) = (lin[BX], lin[BY]);
    let Bound {
        mut best,
        floor,
        s_min,
    } = bound;
    let [x_list, y_list] = LISTS.take();
    let mut xs = Diagonal::new(c, MXX, bx * bx, truth[0], x_list);
    let mut ys = Diagonal::new(c, MYY, by * by, truth[1], y_list);
    let mut i = 0;
    while let Some((kx, vx, ex)) = xs.get(i) {
        i += 1;
        if best.is_some_and(|(e, _)| ex >= e || e <= floor) {
            break; // in order of error: no later x can do better
        }
        let mut j = 0;
        while let Some((ky, vy, ey)) = ys.get(j) {
            j += 1;
            let bound = best.map_or(f64::INFINITY, |(e, _)| e);
            if ey >= bound || bound <= floor {
                break;
            }
            if vx * vy < s_min * s_min {
                continue;
            }
            // Every PSD M.xy is within sqrt(vx vy) of 0, so its error is at least this: a
            // pair that cannot beat the bound is not looked at.
            let reach = (vx * vy).sqrt();
            if truth[2].abs() - reach >= bound {
                continue;
            }
            if let Some((kxy, exy)) = off_diagonal(c, bx * by, vx, vy, truth[2]) {
                let e = ex.max(ey).max(exy);
                if e < bound {
                    best = Some((e, [kx, ky, kxy]));
                }
            }
        }
    }
    LISTS.set([xs.items, ys.items]);
    match best {
        Some((e, [kx, ky, kxy])) => {
            q[MXX] = kx;
            q[MYY] = ky;
            q[MXY] = kxy;
            e
        }
        None => nudge_texel(c, lin, q, truth),
    }
}

/// How near the nearest M.xy code comes to the value `v` (it is within one of the code
/// `code_near` gives).
fn xy_distance(c: &impl Quanta, v: f64) -> f64 {
    let k = c.code_near(MXY, v);
    [Some(k), c.step_up(k), c.step_down(k)]
        .into_iter()
        .flatten()
        .map(|k| (c.value(MXY, k) - v).abs())
        .fold(f64::INFINITY, f64::min)
}

/// The first code of channel `m` whose value less `offset` is at least `t`.
fn first_code_above(c: &impl Quanta, m: usize, offset: f64, t: f64) -> Option<u32> {
    let mut k = c.code_near(m, offset + t);
    while c.value(m, k) - offset < t {
        k = c.step_up(k)?;
    }
    Some(k)
}

/// Level 0's nearest PSD texel in closed form, in any format: there the float covariance
/// is exactly `(bv, bv, 0)`. With B as stored, M.xy takes the code nearest `B.x B.y` (the
/// least |covariance|, which also relaxes the determinant most); each diagonal starts at
/// the code nearest `B.x^2 + bv`, raised to at least the first code whose variance is
/// non-negative (no code below either has less error and stays non-negative); while the
/// determinant is negative, the diagonal whose next code has the smaller error moves up,
/// in jumps (straight to the code the determinant needs, or as far as the other diagonal's
/// next code has no more error). Visiting both diagonals' codes in order of error, the
/// first PSD texel is the nearest (a larger code is never less PSD). Returns the covariance
/// error, or `None` where it runs out of codes or rounds (the search takes over).
pub(super) fn level0_nearest(
    c: &impl Quanta,
    lin: &[f64; 8],
    q: &mut [u32; 8],
    bv: f64,
) -> Option<f64> {
    // The first code of channel `m` whose value is at least `t`.
    let roundup = |m: usize, t: f64| first_code_above(c, m, 0.0, t);
    let (bx, by) = (lin[BX], lin[BY]);
    let (sxx, syy) = (bx * bx, by * by);
    q[MXY] = c.code_near(MXY, bx * by);
    let cxy = c.value(MXY, q[MXY]) - bx * by;
    let c2 = cxy * cxy;
    for (m, s) in [(MXX, sxx), (MYY, syy)] {
        let (near, up) = (c.code_near(m, s + bv), roundup(m, s)?);
        q[m] = if c.value(m, near) >= c.value(m, up) {
            near
        } else {
            up
        };
    }
    for _ in 0..16 {
        let (vx, vy) = (c.value(MXX, q[MXX]) - sxx, c.value(MYY, q[MYY]) - syy);
        if vx >= 0.0 && vy >= 0.0 && vx * vy >= c2 {
            return Some(level0_error(vx, vy, cxy, bv));
        }
        let (nx, ny) = (c.step_up(q[MXX])?, c.step_up(q[MYY])?);
        let ex = (c.value(MXX, nx) - sxx - bv).abs();
        let ey = (c.value(MYY, ny) - syy - bv).abs();
        let (m, s, other, e_other, next) = if ex <= ey {
            (MXX, sxx, vy, ey, nx)
        } else {
            (MYY, syy, vx, ex, ny)
        };
        let cap = s + bv + e_other;
        let need = if other > 0.0 {
            s + c2 / other
        } else {
            f64::INFINITY
        };
        let mut k = roundup(m, need.min(cap)).unwrap_or(next);
        if c.value(m, k) > cap {
            k = c.step_down(k).unwrap_or(k);
        }
        q[m] = if c.value(m, k) > c.value(m, next) {
            k
        } else {
            next
        };
    }
    None
}

/// The covariance error of a level-0 texel whose variances are `vx`, `vy` and covariance
/// `cxy`, against level 0's exact `(bv, bv, 0)`.
#[inline]
pub(super) fn level0_error(vx: f64, vy: f64, cxy: f64, bv: f64) -> f64 {
    (vx - bv).abs().max((vy - bv).abs()).max(cxy.abs())
}

/// The codes of diagonal channel `m` (whose slope square is `b2`) with a variance >= 0
/// within [`REACH`] of the code nearest `target` each way, as (code, variance,
/// |variance - target|), least error first, made as they are asked for: the errors grow
/// away from the nearest code on either side, so merging the two sides orders them (ties:
/// the upper side first), and the search usually stops after a few.
struct Diagonal<'c, C: Quanta> {
    c: &'c C,
    m: usize,
    b2: f64,
    target: f64,
    /// The next code up and how many codes up are left to look at.
    up: (Option<u32>, usize),
    /// The next code down and how many are left; `None` once a variance went negative.
    down: (Option<u32>, usize),
    peeked_up: Option<Item>,
    peeked_down: Option<Item>,
    items: Vec<Item>,
}

/// The code of diagonal channel `m` whose variance (its value less `b2`) is nearest `target`,
/// exactly: a codec's rounding may land one off (unorm codes decode through f32), and
/// [`Diagonal`]'s merge needs errors that grow away from it.
fn nearest_code(c: &impl Quanta, m: usize, b2: f64, target: f64) -> u32 {
    let error = |k: u32| (c.value(m, k) - b2 - target).abs();
    let mut start = c.code_near(m, target.max(0.0) + b2);
    let mut e = error(start);
    for step in [Quanta::step_up, Quanta::step_down] {
        while let Some(n) = step(c, start) {
            let en = error(n);
            // `en < e`, not `en >= e`: a NaN error stops the walk.
            if en < e {
                (start, e) = (n, en);
            } else {
                break;
            }
        }
    }
    start
}

/// `Diagonal::new(c, m, b2, target, list).get(0)` without the list: the code of least error
/// with a variance >= 0, the first of the two sides' next codes (ties: the upper). Below a
/// negative target that is the least code whose variance is >= 0: there the error grows
/// with the variance, so `nearest_code`'s walk stops where the code below has a variance
/// < 0 (or is past the last), and the first code up from its stop is that one.
fn least_error_code(c: &impl Quanta, m: usize, b2: f64, target: f64) -> Option<Item> {
    let start = nearest_code(c, m, b2, target);
    let item = |k: u32| {
        let v = c.value(m, k) - b2;
        (k, v, (v - target).abs())
    };
    let mut up = None;
    let mut k = Some(start);
    for _ in 0..REACH {
        let Some(at) = k else { break };
        let it = item(at);
        if it.1 >= 0.0 {
            up = Some(it);
            break;
        }
        k = c.step_up(at);
    }
    let down = c.step_down(start).map(item).filter(|it| it.1 >= 0.0);
    match (up, down) {
        (Some(u), Some(d)) => Some(if u.2 <= d.2 { u } else { d }),
        (u, d) => u.or(d),
    }
}

impl<'c, C: Quanta> Diagonal<'c, C> {
    /// The list, made in `items` (cleared first: a buffer kept for its capacity).
    fn new(c: &'c C, m: usize, b2: f64, target: f64, mut items: Vec<Item>) -> Self {
        items.clear();
        let start = nearest_code(c, m, b2, target);
        let mut d = Self {
            c,
            m,
            b2,
            target,
            up: (Some(start), REACH),
            down: (c.step_down(start), REACH),
            peeked_up: None,
            peeked_down: None,
            items,
        };
        d.peeked_up = d.next_up();
        d.peeked_down = d.next_down();
        d
    }

    fn item(&self, k: u32) -> Item {
        let v = self.c.value(self.m, k) - self.b2;
        (k, v, (v - self.target).abs())
    }

    /// The next code up with a variance >= 0 (below it, variances are negative).
    fn next_up(&mut self) -> Option<Item> {
        while let (Some(k), left @ 1..) = self.up {
            self.up = (self.c.step_up(k), left - 1);
            let item = self.item(k);
            if item.1 >= 0.0 {
                return Some(item);
            }
        }
        None
    }

    /// The next code down, until a variance is negative (every one below is too).
    fn next_down(&mut self) -> Option<Item> {
        let (Some(k), left @ 1..) = self.down else {
            return None;
        };
        let item = self.item(k);
        if item.1 < 0.0 {
            self.down = (None, 0);
            return None;
        }
        self.down = (self.c.step_down(k), left - 1);
        Some(item)
    }

    /// The `i`-th code in order of error, if there are that many.
    fn get(&mut self, i: usize) -> Option<Item> {
        if self.target < 0.0 && self.items.is_empty() {
            // Below a negative target every error is `v - target`: smallest at the lowest
            // variance, so the lower side comes first, reversed (a float covariance of 0
            // rounded below it: 7% of the bench map's repaired texels).
            let mut down = Vec::new();
            while let Some(item) = self.peeked_down.take() {
                down.push(item);
                self.peeked_down = self.next_down();
            }
            self.items.extend(down.into_iter().rev());
        }
        while self.items.len() <= i {
            let take_up = match (self.peeked_up, self.peeked_down) {
                (None, None) => return None,
                (Some(u), Some(d)) => u.2 <= d.2,
                (u, _) => u.is_some(),
            };
            if take_up {
                self.items.push(self.peeked_up.take().expect("peeked"));
                self.peeked_up = self.next_up();
            } else {
                self.items.push(self.peeked_down.take().expect("peeked"));
                self.peeked_down = self.next_down();
            }
        }
        Some(self.items[i])
    }
}

/// The M.xy code whose covariance `value - bxy` keeps the texel with variances `vx`, `vy`
/// PSD and is nearest `target`: (code, error); `None` where no code fits.
fn off_diagonal(c: &impl Quanta, bxy: f64, vx: f64, vy: f64, target: f64) -> Option<(u32, f64)> {
    let r = (vx * vy).sqrt();
    XyCodes::around(c, bxy, target.clamp(-r, r), target).fitting(vx, vy)
}

/// The M.xy codes [`off_diagonal`] chooses from: within two of the code nearest the
/// covariance `centre` (the nearest fitting code is), as (code, covariance, error against
/// `target`), in the order it prefers on ties. Two variance pairs whose clamp gives the same
/// centre share them.
struct XyCodes {
    items: [(u32, f64, f64); 5],
    len: usize,
    centre: f64,
}

impl XyCodes {
    fn around(c: &impl Quanta, bxy: f64, centre: f64, target: f64) -> Self {
        let k0 = c.code_near(MXY, bxy + centre);
        let up = c.step_up(k0);
        let down = c.step_down(k0);
        let codes = [
            Some(k0),
            up,
            up.and_then(|k| c.step_up(k)),
            down,
            down.and_then(|k| c.step_down(k)),
        ];
        let mut out = Self {
            items: [(0, 0.0, 0.0); 5],
            len: 0,
            centre,
        };
        for k in codes.into_iter().flatten() {
            let s = c.value(MXY, k) - bxy;
            out.items[out.len] = (k, s, (s - target).abs());
            out.len += 1;
        }
        out
    }

    /// The first code of least error that keeps variances `vx`, `vy` PSD.
    fn fitting(&self, vx: f64, vy: f64) -> Option<(u32, f64)> {
        let mut best: Option<(u32, f64)> = None;
        for &(k, s, e) in &self.items[..self.len] {
            if is_psd(&[vx, vy, s]) && best.is_none_or(|b| e.total_cmp(&b.1).is_lt()) {
                best = Some((k, e));
            }
        }
        best
    }
}

/// The nudge loop: step the codes of M by whole quanta until the covariance is PSD (the
/// variances up first, then M.xy toward B.x B.y or the smaller variance up). What
/// [`fix_texel`] falls back on where no PSD texel lies within [`REACH`] codes.
fn nudge_texel(c: &impl Quanta, lin: &[f64; 8], q: &mut [u32; 8], truth: &[f64; 3]) -> f64 {
    // B is never nudged: only M moves.
    let (bx, by) = (lin[BX], lin[BY]);
    // Diagonals first: M.xx >= B.x^2 after decoding. A larger M.xx raises the variance.
    let mut var = [0.0f64; 2];
    for (slot, (m, b)) in [(MXX, bx), (MYY, by)].into_iter().enumerate() {
        let mut v = lin[m] - b * b;
        for _ in 0..64 {
            if v >= 0.0 {
                break;
            }
            match c.step_up(q[m]) {
                Some(n) => q[m] = n,
                None => break,
            }
            v = c.value(m, q[m]) - b * b;
        }
        var[slot] = v;
    }
    // Then the determinant: shrink |cov_xy| toward 0, or raise the smaller variance.
    let mut sxy = lin[MXY] - bx * by;
    // Jump M.xy to the code nearest the boundary |cov_xy| = sqrt(var_x var_y) first: a float
    // M.xy much smaller than B.x B.y has codes far finer than the distance to go (one texel
    // needed 320 steps). The loop then steps to the first code inside, as it would have.
    let [sxx, syy] = var;
    if sxx >= 0.0 && syy >= 0.0 && sxx * syy - sxy * sxy < 0.0 {
        let near = c.code_near(MXY, bx * by + sxy.signum() * (sxx * syy).sqrt());
        let s2 = c.value(MXY, near) - bx * by;
        if s2.abs() < sxy.abs() {
            q[MXY] = near;
            sxy = s2;
        }
    }
    for _ in 0..256 {
        let [sxx, syy] = var;
        if sxx * syy - sxy * sxy >= 0.0 {
            break;
        }
        let toward = if sxy > 0.0 {
            c.step_down(q[MXY])
        } else {
            c.step_up(q[MXY])
        };
        let improved = toward.and_then(|n| {
            let sxy2 = c.value(MXY, n) - bx * by;
            (sxy2.abs() < sxy.abs()).then_some((n, sxy2))
        });
        match improved {
            Some((n, s2)) => {
                q[MXY] = n;
                sxy = s2;
            }
            None => {
                let (slot, m, b) = if sxx <= syy {
                    (0, MXX, bx)
                } else {
                    (1, MYY, by)
                };
                match c.step_up(q[m]) {
                    Some(n) => q[m] = n,
                    None => break,
                }
                var[slot] = c.value(m, q[m]) - b * b;
            }
        }
    }
    cov_error(&[var[0], var[1], sxy], truth)
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use crate::mip::Precision;
    use crate::storage::{StorageFormat, covariance};

    /// The rounding to half is F16C's (the `half` crate's, which uses it here) on a spread of
    /// every f32's bit patterns, every half's value and the points halfway between halves.
    #[test]
    fn halves_round_as_f16c_rounds_them() {
        let check = |x: f32| {
            let (ours, theirs) = (half_bits(x), f16::from_f32(x).to_bits());
            let both_nan = f16::from_bits(ours).is_nan() && f16::from_bits(theirs).is_nan();
            assert!(
                ours == theirs || both_nan,
                "{x:e} ({:#010x}): {ours:#06x} against {theirs:#06x}",
                x.to_bits()
            );
        };
        for bits in (0..=u32::MAX).step_by(997) {
            check(f32::from_bits(bits));
        }
        for h in 0..0x7c00u16 {
            let (v, next) = (half_value(h), half_value(h + 1));
            for x in [v, (v + next) / 2.0, -v, -(v + next) / 2.0] {
                check(x as f32);
                check((x as f32).next_up());
                check((x as f32).next_down());
            }
        }
    }

    #[test]
    fn half_values_are_the_half_crates_for_every_code() {
        for h in 0..=u16::MAX {
            let (ours, theirs) = (half_value(h), f16::from_bits(h).to_f64());
            assert!(
                ours.to_bits() == theirs.to_bits() || (ours.is_nan() && theirs.is_nan()),
                "{h:#06x}: {ours} against {theirs}"
            );
        }
    }

    /// A level-1 texel that proptest found: a strong negative covariance (-3.9) with a small
    /// M.xy (0.39) next to B.x B.y = 4.3, so M.xy's half codes are ~16x finer than the error
    /// to repair. The nudge loop alone ran out of steps and stored a negative determinant.
    #[test]
    fn the_repair_reaches_psd_when_m_xy_codes_are_fine() {
        let q0: [u32; 8] = [9228, 15125, 11857, 13614, 14266, 18549, 19914, 21762];
        let truth = [22.92, 0.66, -3.90];
        fn repaired(c: &impl Quanta, q0: [u32; 8], truth: &[f64; 3]) -> [u32; 8] {
            let mut q = q0;
            fix_texel(c, &q0.map(|code| c.value(0, code)), &mut q, truth);
            q
        }
        let half = Codec::new(StorageFormat::Rgba16F, 1.0, 0.0, Precision::F32);
        let cov = |q: [u32; 8]| covariance(&q.map(|c| HalfCodes.value(0, c)), 0.0);
        assert!(!is_psd(&cov(q0)), "the case needs a repair");
        for q in [
            repaired(&HalfCodes, q0, &truth),
            repaired(&half, q0, &truth),
        ] {
            assert!(is_psd(&cov(q)), "{:?}", cov(q));
            // B and N untouched; no PSD texel within a window of codes is nearer.
            assert_eq!(q[..3], q0[..3]);
            assert_eq!(q[4..6], q0[4..6]);
            assert_nearest(&HalfCodes, &q, &truth, 8);
        }
    }

    /// Below a negative target `least_error_code`'s walk gives the search list's first code
    /// (`Diagonal::get(0)`, which orders that side its own way), in every format, for
    /// targets from -1 to about -1e-12.
    #[test]
    fn below_a_negative_target_the_least_error_code_is_the_lists_first() {
        let mut rand = uniform(77);
        let key = |x: Option<Item>| x.map(|(k, v, e)| (k, v.to_bits(), e.to_bits()));
        for format in [
            StorageFormat::Rgba16F,
            StorageFormat::Rgba16Unorm,
            StorageFormat::Rgba8Unorm,
        ] {
            let codec = Codec::new(format, 2.0, 0.0, Precision::F64);
            for _ in 0..20_000 {
                let b = codec.value(BX, codec.code_near(BX, (rand() - 0.5) * 3.6));
                let t = -(10f64).powf(-12.0 * rand()) * rand();
                let ours = least_error_code(&codec, MXX, b * b, t);
                let listed = Diagonal::new(&codec, MXX, b * b, t, Vec::new()).get(0);
                assert_eq!(key(ours), key(listed), "{format:?}: B {b}, target {t}");
                let ours = least_error_code(&HalfCodes, MYY, b * b, t);
                let listed = Diagonal::new(&HalfCodes, MYY, b * b, t, Vec::new()).get(0);
                assert_eq!(key(ours), key(listed), "half: B {b}, target {t}");
            }
        }
    }

    /// Uniform values in [0, 1) from a xorshift of `seed`: the tests' texels, reproducibly.
    pub(in crate::storage) fn uniform(mut seed: u64) -> impl FnMut() -> f64 {
        move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// The codes `c` rounds the exact moments of slopes `b` with covariance `cov` (xx, yy,
    /// xy) to, and what they decode to.
    pub(super) fn rounded(c: &impl Quanta, b: [f64; 2], cov: [f64; 3]) -> ([u32; 8], [f64; 8]) {
        let [sx, sy, sxy] = cov;
        let exact = [
            0.0,
            0.0,
            1.0,
            b[0] * b[1] + sxy,
            b[0],
            b[1],
            b[0] * b[0] + sx,
            b[1] * b[1] + sy,
        ];
        let q: [u32; 8] = std::array::from_fn(|i| c.code_near(i, exact[i]));
        (q, std::array::from_fn(|i| c.value(i, q[i])))
    }

    /// Every PSD texel whose M codes lie within `w` codes of `q`'s in each channel has a
    /// covariance error at least `q`'s (brute force, independent of the search).
    pub(super) fn assert_nearest(c: &impl Quanta, q: &[u32; 8], truth: &[f64; 3], w: usize) {
        let lin = |q: &[u32; 8]| -> [f64; 8] { std::array::from_fn(|i| c.value(i, q[i])) };
        let cov = covariance(&lin(q), 0.0);
        assert!(is_psd(&cov), "{cov:?}");
        let mine = cov_error(&cov, truth);
        let around = |k: u32| {
            let mut v = vec![k];
            let (mut up, mut down) = (Some(k), Some(k));
            for _ in 0..w {
                up = up.and_then(|k| c.step_up(k));
                down = down.and_then(|k| c.step_down(k));
                v.extend(up.into_iter().chain(down));
            }
            v
        };
        for &kx in &around(q[MXX]) {
            for &ky in &around(q[MYY]) {
                for &kxy in &around(q[MXY]) {
                    let mut o = *q;
                    (o[MXX], o[MYY], o[MXY]) = (kx, ky, kxy);
                    let cv = covariance(&lin(&o), 0.0);
                    if is_psd(&cv) {
                        let e = cov_error(&cv, truth);
                        assert!(e >= mine, "{o:?} is PSD with error {e} < {mine} of {q:?}");
                    }
                }
            }
        }
    }

    /// Texels rounded from exact moments near the PSD boundary (a small random covariance,
    /// often zero as at level 0), in half and in unorm: the repair reaches PSD and no PSD
    /// texel within 6 codes a channel is nearer the exact covariance.
    #[test]
    fn the_repair_is_the_nearest_psd_texel_in_every_format() {
        let mut rand = uniform(0x2545_f491_4f6c_dd1d);
        let mut repaired = 0;
        for format in [
            StorageFormat::Rgba16F,
            StorageFormat::Rgba16Unorm,
            StorageFormat::Rgba8Unorm,
        ] {
            let codec = Codec::new(format, 2.0, 0.0, Precision::F64);
            for _ in 0..400 {
                let b = [rand() * 3.6 - 1.8, rand() * 3.6 - 1.8];
                let spread = if rand() < 0.3 { 0.0 } else { rand() * 0.05 };
                let (sx, sy) = (spread * rand(), spread * rand());
                let sxy = (sx * sy).sqrt() * (2.0 * rand() - 1.0);
                let (mut q, lin) = rounded(&codec, b, [sx, sy, sxy]);
                if is_psd(&covariance(&lin, 0.0)) {
                    continue;
                }
                let truth = [sx, sy, sxy];
                let e = fix_texel(&codec, &lin, &mut q, &truth);
                assert_nearest(&codec, &q, &truth, 6);
                let lin: [f64; 8] = std::array::from_fn(|i| codec.value(i, q[i]));
                assert_eq!(e, cov_error(&covariance(&lin, 0.0), &truth));
                repaired += 1;
            }
        }
        assert!(repaired > 300, "the cases need repairs: {repaired}");
    }
}
