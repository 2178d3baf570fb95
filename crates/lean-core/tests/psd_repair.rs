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
