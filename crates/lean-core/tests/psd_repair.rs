//! The PSD repair on a real map: the 16-bit ninja map in rgba16f, whose level 0 needs a
//! repair in most texels and levels 1-3 in hundreds. Every repaired texel is checked by
//! brute force over the half-float codes of M.xx, M.yy and M.xy around the nearest ones to
//! the float chain's values: no PSD choice among them has a smaller covariance error than
//! the one the packer stored. At level 0 the exact covariance is zero (a unit normal has no
//! spread), whatever rounding the float chain did.

use std::path::Path;

use half::f16;
use lean_core::mip::{EdgeMode, Precision};
use lean_core::normal::DecodeOptions;
use lean_core::pass;
use lean_core::storage::{PackOptions, StorageFormat};

/// Codes each way from the nearest that the brute force tries.
const WINDOW: i32 = 4;

fn half(bytes: &[u8], i: usize) -> (u16, f64) {
    let bits = u16::from_le_bytes([bytes[2 * i], bytes[2 * i + 1]]);
    (bits, f16::from_bits(bits).to_f64())
}

/// The half `o` codes from `bits` in value order, where finite.
fn step(bits: u16, o: i32) -> Option<f64> {
    let ordered = if bits & 0x8000 != 0 {
        -((bits & 0x7fff) as i32)
    } else {
        bits as i32
    } + o;
    if ordered.abs() > 0x7bff {
        return None;
    }
    let code = if ordered >= 0 {
        ordered as u16
    } else {
        0x8000 | (-ordered) as u16
    };
    Some(f16::from_bits(code).to_f64())
}

fn psd(c: [f64; 3]) -> bool {
    c[0] >= 0.0 && c[1] >= 0.0 && c[0] * c[1] >= c[2] * c[2]
}

fn error(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|i| (a[i] - b[i]).abs()).fold(0.0, f64::max)
}

#[test]
fn every_repaired_texel_of_a_real_map_is_the_nearest_psd_one() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/normal_maps/ninja_normal_16bit.png");
    let bytes = std::fs::read(&path).expect("../shared/data beside the repository");
    let raw = lean_core::input::decode(&bytes, &path).unwrap();
    let opts = DecodeOptions::default();
    let chain = pass::decode(raw, &opts, EdgeMode::Wrap, Precision::F32, None)
        .unwrap()
        .chain;
    let packed = StorageFormat::Rgba16F
        .pack_chain(&chain, &PackOptions::default())
        .unwrap();
    let mut repaired = [0usize; 4];
    for (k, repaired) in repaired.iter_mut().enumerate() {
        let level = &packed.levels[k];
        for y in 0..level.height {
            for x in 0..level.width {
                let i = (y * level.width + x) as usize;
                let t = chain.texel_f64(k, x, y);
                let truth = if k == 0 {
                    [0.0; 3]
                } else {
                    [t[6] - t[4] * t[4], t[7] - t[5] * t[5], t[3] - t[4] * t[5]]
                };
                let (bx, by) = (half(&level.lean2, 4 * i).1, half(&level.lean2, 4 * i + 1).1);
                let (mxy_bits, mxy) = half(&level.lean1, 4 * i + 3);
                let (mxx_bits, mxx) = half(&level.lean2, 4 * i + 2);
                let (myy_bits, myy) = half(&level.lean2, 4 * i + 3);
                let nearest = [t[6], t[7], t[3]].map(|v| f16::from_f64(v).to_bits());
                if nearest == [mxx_bits, myy_bits, mxy_bits] {
                    continue; // plain rounding: not a repair
                }
                *repaired += 1;
                let stored = [mxx - bx * bx, myy - by * by, mxy - bx * by];
                assert!(psd(stored), "L{k} ({x}, {y}): the repair is not PSD");
                let stored_error = error(stored, truth);
                for dxx in -WINDOW..=WINDOW {
                    for dyy in -WINDOW..=WINDOW {
                        for dxy in -WINDOW..=WINDOW {
                            let (Some(a), Some(b), Some(c)) = (
                                step(nearest[0], dxx),
                                step(nearest[1], dyy),
                                step(nearest[2], dxy),
                            ) else {
                                continue;
                            };
                            let cov = [a - bx * bx, b - by * by, c - bx * by];
                            if psd(cov) {
                                let e = error(cov, truth);
                                assert!(
                                    e >= stored_error * (1.0 - 1e-9),
                                    "L{k} ({x}, {y}): codes ({dxx}, {dyy}, {dxy}) from the \
                                     nearest are PSD with error {e}, the stored texel's is \
                                     {stored_error}"
                                );
                            }
                        }
                    }
                }
            }
        }
    }
    assert!(
        repaired[0] > 10_000,
        "only {} repairs at level 0",
        repaired[0]
    );
    let above: usize = repaired[1..].iter().sum();
    assert!(above > 100, "only {above} repairs in levels 1-3");
}

/// A stored channel code `o` codes from `code`, where it exists: unorm codes are integers up
/// to `max`; f32 codes are bit patterns in value order (finite only).
fn step_code(code: u32, o: i32, max: Option<u32>) -> Option<u32> {
    match max {
        Some(max) => {
            let k = code as i64 + o as i64;
            (0..=max as i64).contains(&k).then_some(k as u32)
        }
        None => {
            let ordered = if code & 0x8000_0000 != 0 {
                -((code & 0x7fff_ffff) as i64)
            } else {
                code as i64
            } + o as i64;
            let bits = if ordered >= 0 {
                ordered as u32
            } else {
                0x8000_0000 | (-ordered) as u32
            };
            f32::from_bits(bits).is_finite().then_some(bits)
        }
    }
}

/// The other formats' level 0 (rgba16f's is checked above): every repaired texel (its codes
/// not plain rounding's) of a sample of the ninja map's level 0 is the nearest PSD texel among the codes of M.xx, M.yy and
/// M.xy around it, decoded here from the bytes as the shader unpacks them (unorm: `v` the
/// code over its maximum in f32, `(2v - 1) sc` for B, `v sc^2` for M.xx and M.yy,
/// `(2v - 1) sc^2` for M.xy). The exact
/// covariance is zero there.
#[test]
fn every_format_repairs_level_zero_to_the_nearest_psd_texel() {
    const W: i32 = 3;
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/normal_maps/ninja_normal_16bit.png");
    let bytes = std::fs::read(&path).expect("../shared/data beside the repository");
    let raw = lean_core::input::decode(&bytes, &path).unwrap();
    let chain = pass::decode(
        raw,
        &DecodeOptions::default(),
        EdgeMode::Wrap,
        Precision::F32,
        None,
    )
    .unwrap()
    .chain;
    for format in [
        StorageFormat::Rgba32F,
        StorageFormat::Rgba16Unorm,
        StorageFormat::Rgba8Unorm,
    ] {
        let packed = format.pack_chain(&chain, &PackOptions::default()).unwrap();
        let sc = packed.scale as f64;
        let (bytes_per, max) = match format {
            StorageFormat::Rgba32F => (4, None),
            StorageFormat::Rgba16Unorm => (2, Some(65535u32)),
            _ => (1, Some(255u32)),
        };
        let code_at = |b: &[u8], i: usize| -> u32 {
            let s = &b[i * bytes_per..(i + 1) * bytes_per];
            match bytes_per {
                4 => u32::from_le_bytes(s.try_into().unwrap()),
                2 => u16::from_le_bytes(s.try_into().unwrap()) as u32,
                _ => s[0] as u32,
            }
        };
        // Linear values: `kind` 0 for B, 1 for M.xx and M.yy, 2 for M.xy.
        let value = |code: u32, kind: u8| -> f64 {
            match max {
                None => f32::from_bits(code) as f64,
                Some(m) => {
                    // The GPU's unorm conversion: the code over its maximum, in f32.
                    let v = (code as f32 / m as f32) as f64;
                    match kind {
                        0 => (2.0 * v - 1.0) * sc,
                        1 => v * sc * sc,
                        _ => (2.0 * v - 1.0) * sc * sc,
                    }
                }
            }
        };
        // The codes plain rounding gives the float chain's M (`kind` as for `value`).
        let rounded = |v: f64, kind: u8| -> u32 {
            match max {
                None => (v as f32).to_bits(),
                Some(m) => {
                    let n = match kind {
                        1 => v / (sc * sc),
                        _ => (v / (sc * sc)) * 0.5 + 0.5,
                    };
                    (n.clamp(0.0, 1.0) * m as f64).round() as u32
                }
            }
        };
        let level = &packed.levels[0];
        let (mut repaired, mut checked) = (0, 0);
        for i in (0..(level.width * level.height) as usize).step_by(5) {
            let (bx, by) = (
                value(code_at(&level.lean2, 4 * i), 0),
                value(code_at(&level.lean2, 4 * i + 1), 0),
            );
            let codes = [
                code_at(&level.lean2, 4 * i + 2),
                code_at(&level.lean2, 4 * i + 3),
                code_at(&level.lean1, 4 * i + 3),
            ];
            let cov = |k: [u32; 3]| {
                [
                    value(k[0], 1) - bx * bx,
                    value(k[1], 1) - by * by,
                    value(k[2], 2) - bx * by,
                ]
            };
            let stored = cov(codes);
            assert!(psd(stored), "{format:?} #{i}: not PSD");
            checked += 1;
            let (x, y) = (i as u32 % level.width, i as u32 / level.width);
            let t = chain.texel_f64(0, x, y);
            if codes == [rounded(t[6], 1), rounded(t[7], 1), rounded(t[3], 2)] {
                continue; // plain rounding: not a repair
            }
            repaired += 1;
            let e = error(stored, [0.0; 3]);
            let mut moved = false;
            for dxx in -W..=W {
                for dyy in -W..=W {
                    for dxy in -W..=W {
                        let (Some(a), Some(b), Some(c)) = (
                            step_code(codes[0], dxx, max),
                            step_code(codes[1], dyy, max),
                            step_code(codes[2], dxy, max),
                        ) else {
                            continue;
                        };
                        let other = cov([a, b, c]);
                        if psd(other) {
                            let e2 = error(other, [0.0; 3]);
                            moved |= e2 < e;
                            assert!(
                                e2 >= e * (1.0 - 1e-9),
                                "{format:?} #{i}: codes ({dxx}, {dyy}, {dxy}) away are PSD \
                                 with error {e2}, the stored texel's is {e}"
                            );
                        }
                    }
                }
            }
            assert!(!moved);
        }
        assert!(
            repaired > checked / 10,
            "{format:?}: only {repaired} of {checked} sampled texels were repaired"
        );
    }
}
