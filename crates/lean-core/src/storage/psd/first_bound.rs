//! [`fix_texel`](super::fix_texel)'s first bound for RGBA16F, four texels at once in AVX2
//! and F16C: most texels above level 0 that the repair sees are settled by it (the bound
//! meets the floor), and the scalar code spends most of its time on them in data-dependent
//! branches. Here every candidate code the scalar walks could visit is decoded side by side
//! and chosen with masks. A lane whose texel needs more than that (a walk longer than the
//! codes decoded, a code out of the finite halves, NaN) is left to `fix_texel`, which then
//! does all of it again, and one whose bound does not meet the floor to the search; every
//! settled lane holds what `fix_texel` returns, bit for bit (the same operations in the same
//! order on the same values: F16C converts as [`super::HalfCodes`] does, and no FMA).

use std::arch::x86_64::*;

use super::{Bound, FirstBound};

/// Four f64 lanes.
type F4 = __m256d;
/// Four i32 lanes: a half's code each.
type C4 = __m128i;

/// A code with its variance (or covariance) and its error: [`super::Item`], four lanes.
#[derive(Clone, Copy)]
struct Item4 {
    code: C4,
    v: F4,
    e: F4,
}

/// The first bound of four texels whose decoded B is `bx`, `by` and whose float chain's
/// covariance is `truth` (xx, yy, xy): each lane as `fix_texel` would settle it, or where
/// its search would start, or [`FirstBound::Unknown`]. Its callers check that the CPU has
/// AVX2 and F16C.
#[target_feature(enable = "avx2,f16c")]
pub(in crate::storage) fn settle(
    bx: [f64; 4],
    by: [f64; 4],
    truth: [[f64; 4]; 3],
) -> [FirstBound; 4] {
    let (bx, by) = (load(bx), load(by));
    let [t0, t1, t2] = [load(truth[0]), load(truth[1]), load(truth[2])];
    let (sxx, syy, bxy) = (
        _mm256_mul_pd(bx, bx),
        _mm256_mul_pd(by, by),
        _mm256_mul_pd(bx, by),
    );
    // Finite inputs: the lanes this handles.
    let mut ok = _mm256_and_pd(
        _mm256_and_pd(finite(bx), finite(by)),
        _mm256_and_pd(finite(t2), _mm256_and_pd(finite(t0), finite(t1))),
    );
    let all = ones();
    let x0 = least_error(sxx, t0, &mut ok);
    let y0 = least_error(syy, t1, &mut ok);
    let s_min = xy_distance(bxy, all, &mut ok);
    let need = |v: F4| {
        let q = _mm256_div_pd(_mm256_mul_pd(s_min, s_min), v);
        _mm256_max_pd(_mm256_blendv_pd(inf(), q, gt(v, zero())), zero())
    };
    let diagonals = _mm256_max_pd(x0.e, y0.e);

    // The first pair: x0, and y raised to what x0's variance needs.
    let (y, has_y) = raised(syy, need(x0.v), t1, all, &mut ok);
    let (a_xy, fit_a) = pair_xy(bxy, t2, x0.v, y.v, has_y, &mut ok);
    let has_a = _mm256_and_pd(has_y, fit_a);
    let e_a = _mm256_max_pd(_mm256_max_pd(x0.e, y.e), a_xy.e);
    // The second, where the first has more error than the diagonals' least.
    let live_b = _mm256_andnot_pd(_mm256_and_pd(has_a, le(e_a, diagonals)), all);
    let (x, has_x) = raised(sxx, need(y0.v), t0, live_b, &mut ok);
    let live_b = _mm256_and_pd(live_b, has_x);
    let (b_xy, fit_b) = pair_xy(bxy, t2, x.v, y0.v, live_b, &mut ok);
    let has_b = _mm256_and_pd(live_b, fit_b);
    let e_b = _mm256_max_pd(_mm256_max_pd(x.e, y0.e), b_xy.e);
    let take_b = _mm256_and_pd(has_b, _mm256_or_pd(not(has_a), lt(e_b, e_a)));

    let floor = _mm256_max_pd(diagonals, xy_distance(_mm256_add_pd(bxy, t2), all, &mut ok));
    let e = _mm256_blendv_pd(e_a, e_b, take_b);
    let found = _mm256_or_pd(has_a, take_b);
    let settled = _mm256_and_pd(found, le(e, floor));
    let pick = |a: C4, b: C4| store_codes(blend_codes(a, b, take_b));
    let (kx, ky, kxy) = (
        pick(x0.code, x.code),
        pick(y.code, y0.code),
        pick(a_xy.code, b_xy.code),
    );
    let [e, floor, s_min] = [e, floor, s_min].map(|v| store(v));
    let [ok, found, settled] = [ok, found, settled].map(|m| store(m).map(|b| b.to_bits() != 0));
    std::array::from_fn(|i| {
        let codes = [kx[i], ky[i], kxy[i]];
        match (ok[i], settled[i]) {
            (false, _) => FirstBound::Unknown,
            (true, true) => FirstBound::Settled(e[i], codes),
            (true, false) => FirstBound::Search(Bound {
                best: found[i].then_some((e[i], codes)),
                floor: floor[i],
                s_min: s_min[i],
            }),
        }
    })
}

/// `least_error_code` on a diagonal (slope square `b2`, target `t`): the nearest code
/// (`nearest_code`'s walk, here at most one code from where the rounding lands), then the
/// least error with a variance >= 0, below a negative target too (a float covariance of 0
/// rounded below it: 7% of the repaired texels of the bench map), as `least_error_code`
/// argues.
#[target_feature(enable = "avx2,f16c")]
#[inline]
fn least_error(b2: F4, t: F4, ok: &mut F4) -> Item4 {
    let k = near(_mm256_add_pd(_mm256_max_pd(t, zero()), b2));
    let all = ones();
    check(ok, all, finite_code(k));
    let at = |d: i32, ok: &mut F4| {
        let (code, valid) = step(k, d);
        check(ok, all, codes_mask(valid));
        item(code, b2, t)
    };
    let (m2, m1, p1, p2) = (at(-2, ok), at(-1, ok), at(1, ok), at(2, ok));
    let c = item(k, b2, t);
    // The walk: up while the error falls, then down. One code each way is decoded past
    // where it may stop; a walk that would go on leaves the lane to the scalar code.
    let up = lt(p1.e, c.e);
    check(ok, up, not(lt(p2.e, p1.e)));
    let down = _mm256_andnot_pd(up, lt(m1.e, c.e));
    check(ok, down, not(lt(m2.e, m1.e)));
    let start = select(select(c, m1, down), p1, up);
    let below = select(select(m1, m2, down), c, up);
    let above = select(select(p1, c, down), p2, up);
    // The first code from `start` up with a variance >= 0 (one step at most, here), and the
    // code below `start` where its variance is >= 0: the lesser error, ties the upper.
    let start_ok = ge(start.v, zero());
    check(ok, not(start_ok), ge(above.v, zero()));
    let u = select(above, start, start_ok);
    let take_down = _mm256_and_pd(ge(below.v, zero()), not(le(u.e, below.e)));
    select(u, below, take_down)
}

/// `first_code_above` and the variance it gives: the first code whose variance is at least
/// `need` (one step up from where the rounding lands, at most, here), and whether there is
/// one (`need` finite). Lanes outside `live` are not looked at.
#[target_feature(enable = "avx2,f16c")]
#[inline]
fn raised(b2: F4, need: F4, target: F4, live: F4, ok: &mut F4) -> (Item4, F4) {
    let has = _mm256_and_pd(live, finite(need));
    let k0 = near(_mm256_add_pd(b2, need));
    let (k1, valid1) = step(k0, 1);
    let (v0, v1) = (variance(k0, b2), variance(k1, b2));
    let (short0, short1) = (lt(v0, need), lt(v1, need));
    check(ok, has, finite_code(k0));
    check(
        ok,
        _mm256_and_pd(has, short0),
        _mm256_and_pd(codes_mask(valid1), not(short1)),
    );
    let code = blend_codes(k0, k1, short0);
    let v = _mm256_blendv_pd(v0, v1, short0);
    let e = abs(_mm256_sub_pd(v, target));
    (Item4 { code, v, e }, has)
}

/// `XyCodes::around` and `fitting` for variances `vx`, `vy`: of the five M.xy codes around
/// the covariance nearest `t2` that the variances allow, the first of least error that
/// keeps the texel PSD, and whether one does. Lanes outside `live` are not looked at.
#[target_feature(enable = "avx2,f16c")]
#[inline]
fn pair_xy(bxy: F4, t2: F4, vx: F4, vy: F4, live: F4, ok: &mut F4) -> (Item4, F4) {
    let product = _mm256_mul_pd(vx, vy);
    let r = _mm256_sqrt_pd(product);
    let neg_r = _mm256_xor_pd(r, _mm256_set1_pd(-0.0));
    // `t2.clamp(-r, r)`: below the least, the least; above the most, the most.
    let centre = _mm256_blendv_pd(_mm256_blendv_pd(t2, r, gt(t2, r)), neg_r, lt(t2, neg_r));
    let k0 = near(_mm256_add_pd(bxy, centre));
    check(ok, live, finite_code(k0));
    let diagonals_ok = _mm256_and_pd(ge(vx, zero()), ge(vy, zero()));
    let mut best = Item4 {
        code: k0,
        v: zero(),
        e: zero(),
    };
    let mut have = _mm256_setzero_pd();
    for d in [0, 1, 2, -1, -2] {
        // The code itself, not `step(k0, 0)`, which would turn -0's code into +0's.
        let (code, valid) = if d == 0 {
            (k0, all_codes())
        } else {
            step(k0, d)
        };
        check(ok, live, codes_mask(valid));
        let s = _mm256_sub_pd(value(code), bxy);
        let e = abs(_mm256_sub_pd(s, t2));
        let psd = _mm256_and_pd(diagonals_ok, ge(product, _mm256_mul_pd(s, s)));
        let take = _mm256_and_pd(psd, _mm256_or_pd(not(have), lt(e, best.e)));
        best = select(best, Item4 { code, v: s, e }, take);
        have = _mm256_or_pd(have, take);
    }
    (best, have)
}

/// `xy_distance`: how near the nearest M.xy code comes to `v`, of the rounding's code and
/// its two neighbours.
#[target_feature(enable = "avx2,f16c")]
#[inline]
fn xy_distance(v: F4, live: F4, ok: &mut F4) -> F4 {
    let k = near(v);
    check(ok, live, finite_code(k));
    let mut d = inf();
    for step_by in [0, 1, -1] {
        let (code, valid) = if step_by == 0 {
            (k, all_codes())
        } else {
            step(k, step_by)
        };
        check(ok, live, codes_mask(valid));
        d = _mm256_min_pd(d, abs(_mm256_sub_pd(value(code), v)));
    }
    d
}

/// A diagonal's code with its variance and error against `t`.
#[target_feature(enable = "avx2,f16c")]
#[inline]
fn item(code: C4, b2: F4, t: F4) -> Item4 {
    let v = variance(code, b2);
    Item4 {
        code,
        v,
        e: abs(_mm256_sub_pd(v, t)),
    }
}

#[target_feature(enable = "avx2,f16c")]
#[inline]
fn variance(code: C4, b2: F4) -> F4 {
    _mm256_sub_pd(value(code), b2)
}

/// A half's value from its code, exactly (through f32, as `half_value` gives it).
#[target_feature(enable = "avx2,f16c")]
#[inline]
fn value(code: C4) -> F4 {
    _mm256_cvtps_pd(_mm_cvtph_ps(_mm_packus_epi32(code, code)))
}

/// The code nearest `v` as `HalfCodes::code_near` rounds it: to f32, then to half (ties to
/// even both times).
#[target_feature(enable = "avx2,f16c")]
#[inline]
fn near(v: F4) -> C4 {
    _mm_cvtepu16_epi32(_mm_cvtps_ph::<_MM_FROUND_TO_NEAREST_INT>(_mm256_cvtpd_ps(
        v,
    )))
}

/// The code `d` codes from `code` in value order (`HalfCodes::step_up`/`step_down`), and
/// where that is a finite half (all ones).
#[target_feature(enable = "avx2,f16c")]
#[inline]
fn step(code: C4, d: i32) -> (C4, C4) {
    let magnitude = _mm_and_si128(code, _mm_set1_epi32(0x7fff));
    let negative = _mm_srai_epi32::<31>(_mm_slli_epi32::<16>(code));
    let ordered = _mm_sub_epi32(_mm_xor_si128(magnitude, negative), negative);
    let o = _mm_add_epi32(ordered, _mm_set1_epi32(d));
    let m = _mm_abs_epi32(o);
    let valid = _mm_cmpgt_epi32(_mm_set1_epi32(0x7c00), m);
    let sign = _mm_and_si128(
        _mm_cmpgt_epi32(_mm_setzero_si128(), o),
        _mm_set1_epi32(0x8000),
    );
    (_mm_or_si128(m, sign), valid)
}

/// Where a code is a finite half's (all ones, as f64 lanes).
#[target_feature(enable = "avx2,f16c")]
#[inline]
fn finite_code(code: C4) -> F4 {
    let m = _mm_and_si128(code, _mm_set1_epi32(0x7fff));
    codes_mask(_mm_cmpgt_epi32(_mm_set1_epi32(0x7c00), m))
}

/// An i32 lane mask as an f64 lane mask.
#[target_feature(enable = "avx2,f16c")]
#[inline]
fn codes_mask(m: C4) -> F4 {
    _mm256_castsi256_pd(_mm256_cvtepi32_epi64(m))
}

/// An f64 lane mask as an i32 lane mask.
#[target_feature(enable = "avx2,f16c")]
#[inline]
fn lanes_mask(m: F4) -> C4 {
    let idx = _mm256_setr_epi32(0, 2, 4, 6, 0, 2, 4, 6);
    _mm256_castsi256_si128(_mm256_permutevar8x32_epi32(_mm256_castpd_si256(m), idx))
}

/// `b` where `m`, else `a`.
#[target_feature(enable = "avx2,f16c")]
#[inline]
fn blend_codes(a: C4, b: C4, m: F4) -> C4 {
    _mm_blendv_epi8(a, b, lanes_mask(m))
}

#[target_feature(enable = "avx2,f16c")]
#[inline]
fn select(a: Item4, b: Item4, m: F4) -> Item4 {
    Item4 {
        code: blend_codes(a.code, b.code, m),
        v: _mm256_blendv_pd(a.v, b.v, m),
        e: _mm256_blendv_pd(a.e, b.e, m),
    }
}

/// Lanes in `live` where `holds` fails leave the fast path.
#[target_feature(enable = "avx2,f16c")]
#[inline]
fn check(ok: &mut F4, live: F4, holds: F4) {
    *ok = _mm256_andnot_pd(_mm256_andnot_pd(holds, live), *ok);
}

#[target_feature(enable = "avx2,f16c")]
#[inline]
fn lt(a: F4, b: F4) -> F4 {
    _mm256_cmp_pd::<_CMP_LT_OQ>(a, b)
}

#[target_feature(enable = "avx2,f16c")]
#[inline]
fn le(a: F4, b: F4) -> F4 {
    _mm256_cmp_pd::<_CMP_LE_OQ>(a, b)
}

#[target_feature(enable = "avx2,f16c")]
#[inline]
fn gt(a: F4, b: F4) -> F4 {
    _mm256_cmp_pd::<_CMP_GT_OQ>(a, b)
}

#[target_feature(enable = "avx2,f16c")]
#[inline]
fn ge(a: F4, b: F4) -> F4 {
    _mm256_cmp_pd::<_CMP_GE_OQ>(a, b)
}

#[target_feature(enable = "avx2,f16c")]
#[inline]
fn not(m: F4) -> F4 {
    _mm256_andnot_pd(m, ones())
}

#[target_feature(enable = "avx2,f16c")]
#[inline]
fn finite(v: F4) -> F4 {
    lt(abs(v), inf())
}

#[target_feature(enable = "avx2,f16c")]
#[inline]
fn abs(v: F4) -> F4 {
    _mm256_andnot_pd(_mm256_set1_pd(-0.0), v)
}

#[target_feature(enable = "avx2,f16c")]
#[inline]
fn zero() -> F4 {
    _mm256_setzero_pd()
}

#[target_feature(enable = "avx2,f16c")]
#[inline]
fn inf() -> F4 {
    _mm256_set1_pd(f64::INFINITY)
}

#[target_feature(enable = "avx2,f16c")]
#[inline]
fn ones() -> F4 {
    _mm256_castsi256_pd(_mm256_set1_epi32(-1))
}

#[target_feature(enable = "avx2,f16c")]
#[inline]
fn all_codes() -> C4 {
    _mm_set1_epi32(-1)
}

#[target_feature(enable = "avx2,f16c")]
#[inline]
fn load(v: [f64; 4]) -> F4 {
    _mm256_setr_pd(v[0], v[1], v[2], v[3])
}

#[target_feature(enable = "avx2,f16c")]
#[inline]
fn store(v: F4) -> [f64; 4] {
    let mut out = [0.0; 4];
    // SAFETY: `out` holds four f64s.
    unsafe { _mm256_storeu_pd(out.as_mut_ptr(), v) };
    out
}

#[target_feature(enable = "avx2,f16c")]
#[inline]
fn store_codes(c: C4) -> [u32; 4] {
    let mut out = [0u32; 4];
    // SAFETY: `out` holds four u32s.
    unsafe { _mm_storeu_si128(out.as_mut_ptr().cast(), c) };
    out
}

#[cfg(test)]
mod tests {
    use super::super::tests::{assert_nearest, rounded, uniform};
    use super::super::{HalfCodes, Quanta, fix_texel, is_psd, search};
    use super::*;
    use crate::storage::{BX, BY, MXX, MXY, MYY, covariance};

    /// Texels rounded to half from exact moments near the PSD boundary (as the chain's
    /// levels above 0 give them: most of them indefinite), with hard cases among them:
    /// steep slopes, zero and negative covariances, targets just below 0 and NaN, slopes near
    /// the largest half. Every lane the first bound settles, and every search from where a
    /// lane leaves it, gives `fix_texel`'s codes and error, bit for bit, and the nearest PSD
    /// texel within 6 codes a channel.
    #[test]
    fn the_lanes_settle_texels_as_the_search_does() {
        if !crate::simd::for_test("avx2 and f16c", crate::simd::has_avx2_f16c()) {
            return;
        }
        let mut rand = uniform(0x9e37_79b9_7f4a_7c15);
        let mut texels = Vec::new();
        while texels.len() < 40_000 {
            let slope = match texels.len() % 10 {
                0 => 60.0,  // grazing
                1 => 250.0, // B.x^2 near the largest half
                _ => 3.6,
            };
            let b = [(rand() - 0.5) * slope, (rand() - 0.5) * slope];
            let spread = match texels.len() % 7 {
                0 => 0.0,
                1 => 1e-7,
                _ => rand() * 0.05,
            };
            let (mut sx, mut sy) = (spread * rand(), spread * rand());
            // A float covariance rounded below 0 (7% of the bench map's repaired texels): the
            // chain's variance is 0 there, its f32 rounding a little less.
            let below_zero = -1e-9 * rand();
            match texels.len() % 13 {
                0 => sx = 0.0,
                1 => sy = 0.0,
                _ => {}
            }
            let sxy = (sx * sy).sqrt() * (2.0 * rand() - 1.0);
            let mut truth = [sx, sy, sxy];
            match texels.len() % 13 {
                0 => truth[0] = below_zero,
                1 => truth[1] = below_zero,
                _ => {}
            }
            if texels.len() % 11 == 3 {
                // M.xx's variance target halfway between two codes' (ties in the walks).
                let bx = HalfCodes.value(BX, HalfCodes.code_near(BX, b[0]));
                let k = HalfCodes.code_near(MXX, bx * bx + sx);
                let below = HalfCodes.step_down(k).unwrap();
                let variance = |k| HalfCodes.value(MXX, k) - bx * bx;
                truth[0] = (variance(k) + variance(below)) / 2.0;
            }
            if texels.len() % 97 == 2 {
                truth[2] = f64::NAN;
            }
            let (q, lin) = rounded(&HalfCodes, b, [sx, sy, sxy]);
            if !is_psd(&covariance(&lin, 0.0)) && lin.iter().all(|v| v.is_finite()) {
                texels.push((lin, q, truth));
            }
        }
        let (mut settled, mut searched) = (0, 0);
        for group in texels.chunks(4) {
            let bx = std::array::from_fn(|j| group.get(j).map_or(0.0, |t| t.0[BX]));
            let by = std::array::from_fn(|j| group.get(j).map_or(0.0, |t| t.0[BY]));
            let truth = std::array::from_fn(|k| {
                std::array::from_fn(|j| group.get(j).map_or(0.0, |t| t.2[k]))
            });
            // SAFETY: `for_test` found AVX2 and F16C.
            let lanes = unsafe { settle(bx, by, truth) };
            for ((lin, q0, truth), lane) in group.iter().zip(lanes) {
                let mut q = *q0;
                let scalar = fix_texel(&HalfCodes, lin, &mut q, truth);
                let (e, codes) = match lane {
                    FirstBound::Unknown => continue,
                    FirstBound::Settled(e, codes) => (e, codes),
                    FirstBound::Search(bound) => {
                        let mut from = *q0;
                        searched += 1;
                        let e = search(&HalfCodes, lin, &mut from, truth, bound);
                        (e, [from[MXX], from[MYY], from[MXY]])
                    }
                };
                assert_eq!(codes, [q[MXX], q[MYY], q[MXY]], "{lin:?} {truth:?}");
                assert_eq!(e.to_bits(), scalar.to_bits(), "{lin:?} {truth:?}");
                if settled % 16 == 0 {
                    assert_nearest(&HalfCodes, &q, truth, 6);
                }
                settled += 1;
            }
        }
        // Most texels are worked out here, as on the bench map (93%), some by a search.
        let n = texels.len();
        assert!(settled > n / 2, "{settled} of {n} worked out");
        assert!(
            searched > n / 20,
            "{searched} of {n} searched from the lanes"
        );
    }
}
