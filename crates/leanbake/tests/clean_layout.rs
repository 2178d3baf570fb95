//! `--layout clean`: CLEAN's one texture `(B.x, B.y, m, 1)`, baked through the command line
//! and read back through lean-format's reader, against the float64 reference (lean-core's
//! test support, which calls nothing under test): both float formats in DDS, KTX2 and EXR,
//! odd sizes and 1x1, the stored variance's error against the sidecar's figure, the hard
//! cases (a constant map, whose variance is exactly 0 at every level, and a checkerboard,
//! whose variance is known in closed form), the base power, `verify`, batch naming and the
//! refusals.

mod common;
mod maps;

#[path = "../../lean-core/tests/support/roughness_reference.rs"]
mod roughness_reference;

use std::ffi::OsStr;
use std::path::{Path, PathBuf};

use common::{assert_no_temporaries, leanbake};
use glam::Vec3;
use lean_format::sidecar::Sidecar;
use maps::{normals, write_exr};
use roughness_reference::reference_levels;

fn os(s: &str) -> &OsStr {
    OsStr::new(s)
}

/// Bake `input` in the clean layout to `out` with `extra` flags.
fn bake(input: &Path, out: &Path, extra: &[&str]) -> common::Output {
    let mut args: Vec<&OsStr> = vec![input.as_os_str(), os("--layout"), os("clean")];
    args.extend(extra.iter().map(|s| os(s)));
    args.extend([os("-o"), out.as_os_str()]);
    leanbake(&args)
}

fn sidecar(texture: &Path) -> Sidecar {
    Sidecar::read(&lean_format::sidecar::path_for(texture)).unwrap()
}

/// Relative rounding of one stored channel.
fn unit_roundoff(format: &str) -> f64 {
    match format {
        "rgba16f" => 2f64.powi(-11),
        _ => 2f64.powi(-24),
    }
}

/// Per level and texel, the stored `(B.x, B.y, m, alpha)`.
fn stored(path: &Path) -> Vec<(u32, u32, Vec<[f64; 4]>)> {
    let t = lean_format::read_texture(path).unwrap();
    assert_eq!((t.channels, t.block), (4, None), "{}", path.display());
    let cb = t.format.channel_bytes();
    t.levels
        .iter()
        .map(|(w, h, bytes)| {
            let texels = bytes
                .chunks_exact(4 * cb)
                .map(|px| std::array::from_fn(|c| t.format.channel_value(&px[c * cb..]) as f64))
                .collect();
            (*w, *h, texels)
        })
        .collect()
}

/// Check a clean texture against the reference of `normals` (Y-up), with `base_variance`
/// baked into m; returns the largest |stored - reference| per-axis variance.
fn check_against_reference(
    path: &Path,
    (w, h): (u32, u32),
    normals: &[Vec3],
    format: &str,
    base_variance: f64,
) -> f64 {
    let want = reference_levels(normals, &vec![0.0; normals.len()], w as usize, h as usize);
    let got = stored(path);
    assert_eq!(got.len(), want.len(), "{format}: a full chain");
    let u = unit_roundoff(format);
    let mut worst = 0.0f64;
    for (k, (level, (lw, lh, texels))) in want.iter().zip(&got).enumerate() {
        assert_eq!(
            (*lw, *lh),
            ((w >> k).max(1), (h >> k).max(1)),
            "{format} level {k}"
        );
        for (i, (r, s)) in level.iter().zip(texels).enumerate() {
            let m = (r[2] + r[3]) / 2.0 + base_variance;
            // Each channel within its rounding, and the f32 chain's (relative to the
            // footprint's slopes, whose squares m averages). m may be raised to the stored
            // |B|^2/2 where rounding B left the variance negative (the repair).
            let stored_half_b2 = (s[0] * s[0] + s[1] * s[1]) / 2.0;
            let expect = [r[0], r[1], m.max(stored_half_b2), 1.0];
            for c in 0..4 {
                let bound = 2.0 * u * expect[c].abs() + 1e-6 * (1.0 + m);
                assert!(
                    (s[c] - expect[c]).abs() <= bound,
                    "{format} level {k} texel {i} channel {c}: {} against {}",
                    s[c],
                    expect[c]
                );
            }
            // The variance a shader rebuilds: never negative, and within the cancellation's
            // bound (each of m and |B|^2/2 rounded relative to itself).
            let v_ref = m - (r[0] * r[0] + r[1] * r[1]) / 2.0;
            let v = s[2] - (s[0] * s[0] + s[1] * s[1]) / 2.0;
            assert!(v >= 0.0, "{format} level {k} texel {i}: variance {v} < 0");
            let half_b2 = (r[0] * r[0] + r[1] * r[1]) / 2.0;
            let bound = (3.0 * u + 1e-6) * (m + half_b2) + 1e-12;
            assert!(
                (v - v_ref).abs() <= bound,
                "{format} level {k} texel {i}: variance {v} against {v_ref} (bound {bound})"
            );
            worst = worst.max((v - v_ref).abs());
        }
    }
    worst
}

#[test]
fn every_format_and_container_matches_the_float64_reference() {
    let dir = tempfile::tempdir().unwrap();
    for (w, h) in [(13, 6), (1, 1), (4, 9)] {
        let n = normals(w, h, (w * 17 + h) as u64);
        let input = dir.path().join(format!("in_{w}x{h}.exr"));
        write_exr(&input, w, h, &n, false);
        for format in ["rgba16f", "rgba32f"] {
            for ext in ["dds", "ktx2", "exr"] {
                let out = dir.path().join(format!("c_{w}x{h}_{format}.{ext}"));
                let r = bake(&input, &out, &["--format", format]);
                assert_eq!(r.code, 0, "{format} {ext}: {}", r.stderr);
                let worst = check_against_reference(&out, (w, h), &n, format, 0.0);
                let side = sidecar(&out);
                assert_eq!(side.layout, lean_core::layout::Layout::Clean);
                assert_eq!(side.textures.len(), 1);
                assert_eq!(
                    (
                        side.textures[0].role.as_str(),
                        side.textures[0].texel.as_str()
                    ),
                    ("clean", format)
                );
                assert_eq!((side.width, side.height), (w, h));
                // The sidecar's figure is measured against the f32 chain, the test's against
                // float64: they agree to the chain's rounding.
                let reported = side.max_covariance_error.expect("clean reports its error");
                assert!(
                    (reported - worst).abs() <= 1e-5 * (1.0 + worst),
                    "{format} {ext}: sidecar {reported} against measured {worst}"
                );
                let s_max = side.max_supported_power.unwrap();
                assert!(
                    (s_max - (1.0 / reported).min(1e6)).abs() <= 1e-6 * s_max,
                    "{s_max}"
                );
                let v = leanbake(&[os("verify"), out.as_os_str()]);
                assert_eq!(v.code, 0, "{}", v.stderr);
                assert!(v.stderr.contains("clean layout"), "{}", v.stderr);
            }
        }
    }
}

/// Every level of a BC6H clean texture, decoded by `bcdec_rs` (independent of the encoder,
/// Intel's ISPC compressor): per texel `(R, G, B)` as floats.
fn decoded_bc6h(path: &Path) -> Vec<(u32, u32, Vec<[f64; 3]>)> {
    let t = lean_format::read_texture(path).unwrap();
    assert_eq!(
        (t.channels, t.block),
        (3, Some(lean_core::storage::block::BlockFormat::Bc6h)),
        "{}",
        path.display()
    );
    t.levels
        .iter()
        .map(|(w, h, bytes)| {
            let bw = w.div_ceil(4) as usize;
            assert_eq!(
                bytes.len(),
                bw * h.div_ceil(4) as usize * 16,
                "whole blocks"
            );
            let texels = (0..*h as usize)
                .flat_map(|y| (0..*w as usize).map(move |x| (x, y)))
                .map(|(x, y)| {
                    let at = ((y / 4) * bw + x / 4) * 16;
                    let mut rgb = [0f32; 48];
                    bcdec_rs::bc6h_float(&bytes[at..at + 16], &mut rgb, 12, false);
                    let t = ((y % 4) * 4 + x % 4) * 3;
                    [rgb[t] as f64, rgb[t + 1] as f64, rgb[t + 2] as f64]
                })
                .collect();
            (*w, *h, texels)
        })
        .collect()
}

/// `--format bc`: `(B.x + c, B.y + c, m + d)` in unsigned BC6H, `c` twice the largest |B|
/// and `d` the largest `m` of the float64 chain (rounded to half), recorded in the sidecar
/// and the KTX2 keys; every level in whole blocks (odd sizes and 1x1 padded); the sidecar's
/// variance error the one the test measures on the decoded blocks against the float64
/// reference. BC6H has no per-texel bound (one palette index per texel for all three
/// channels: slopes that vary in x and y across a block are off its line), but a decoded
/// channel stays near its block's range of true values: within half that range beyond it
/// (the encoder's least-squares endpoints may overshoot the values they fit), plus the
/// endpoints' rounding (at worst 10-bit endpoints, 31 half-float steps, 3% of the value).
#[test]
fn bc_stores_offset_slopes_in_bc6h_that_decode_independently() {
    let dir = tempfile::tempdir().unwrap();
    let smooth = |x: u32, y: u32| {
        let (u, v) = (x as f32 / 32.0, y as f32 / 16.0);
        Vec3::new(
            0.3 * (std::f32::consts::TAU * u).sin(),
            0.2 * (std::f32::consts::TAU * v).cos(),
            1.0,
        )
        .normalize()
    };
    let cases: Vec<(&str, u32, u32, Vec<Vec3>)> = vec![
        (
            "smooth",
            32,
            16,
            (0..32 * 16).map(|i| smooth(i % 32, i / 32)).collect(),
        ),
        ("rough", 13, 6, normals(13, 6, 3)),
        ("single", 1, 1, normals(1, 1, 4)),
    ];
    for (name, w, h, n) in cases {
        let input = dir.path().join(format!("{name}.exr"));
        write_exr(&input, w, h, &n, false);
        let want = reference_levels(&n, &vec![0.0; n.len()], w as usize, h as usize);
        let largest = want
            .iter()
            .flatten()
            .fold(0.0f64, |a, r| a.max(r[0].abs()).max(r[1].abs()));
        let largest_m = want
            .iter()
            .flatten()
            .fold(0.0f64, |a, r| a.max((r[2] + r[3]) / 2.0));
        for ext in ["dds", "ktx2"] {
            let out = dir.path().join(format!("{name}.{ext}"));
            let r = bake(&input, &out, &["--format", "bc"]);
            assert_eq!(r.code, 0, "{name} {ext}: {}", r.stderr);
            let side = sidecar(&out);
            assert_eq!(side.textures[0].texel, "bc6h");
            let c = side.slope_offset.expect("bc records its slope offset");
            assert!(
                (c - 2.0 * largest).abs() <= 2.0 * largest * 2f64.powi(-11) + 1e-7,
                "{name}: offset {c} for largest |B| {largest}"
            );
            let d = side.moment_offset.expect("bc records its moment offset");
            assert!(
                (d - largest_m).abs() <= largest_m * 2f64.powi(-11) + 1e-7,
                "{name}: offset {d} for largest m {largest_m}"
            );
            let got = decoded_bc6h(&out);
            assert_eq!(got.len(), want.len(), "{name}: a full chain");
            let (mut worst, mut b_err) = (0.0f64, 0.0f64);
            for (k, (level, (lw, lh, texels))) in want.iter().zip(&got).enumerate() {
                assert_eq!((*lw, *lh), ((w >> k).max(1), (h >> k).max(1)));
                let stored = |r: &[f64]| [r[0] + c, r[1] + c, (r[2] + r[3]) / 2.0 + d];
                for (i, (r, s)) in level.iter().zip(texels).enumerate() {
                    let (m, b) = ((r[2] + r[3]) / 2.0, [s[0] - c, s[1] - c]);
                    let exact = m - (r[0] * r[0] + r[1] * r[1]) / 2.0;
                    let v = s[2] - d - (b[0] * b[0] + b[1] * b[1]) / 2.0;
                    worst = worst.max((v - exact).abs());
                    b_err = b_err.max((b[0] - r[0]).abs()).max((b[1] - r[1]).abs());
                    // The texel's block: its true values' range per channel.
                    let (x, y) = (i as u32 % lw, i as u32 / lw);
                    let block: Vec<[f64; 3]> = level
                        .iter()
                        .enumerate()
                        .filter(|(j, _)| {
                            let (bx, by) = (*j as u32 % lw, *j as u32 / lw);
                            (bx / 4, by / 4) == (x / 4, y / 4)
                        })
                        .map(|(_, r)| stored(r))
                        .collect();
                    for ch in 0..3 {
                        let lo = block.iter().map(|v| v[ch]).fold(f64::INFINITY, f64::min);
                        let hi = block
                            .iter()
                            .map(|v| v[ch])
                            .fold(f64::NEG_INFINITY, f64::max);
                        let slack = 0.5 * (hi - lo) + 0.031 * hi + 1e-6;
                        assert!(
                            (lo - slack..=hi + slack).contains(&s[ch]),
                            "{name} {ext} level {k} texel {i} channel {ch}: {} outside its block's {lo}..{hi}",
                            s[ch]
                        );
                    }
                }
            }
            let reported = side.max_covariance_error.unwrap();
            assert!(
                (reported - worst).abs() <= 1e-5 * (1.0 + worst),
                "{name} {ext}: sidecar {reported} against measured {worst}"
            );
            eprintln!("{name} {ext}: largest slope error {b_err:.4}, variance error {worst:.2e}");
        }
        // The DDS and KTX2 files hold the same blocks.
        let dds = lean_format::read_texture(&dir.path().join(format!("{name}.dds"))).unwrap();
        let ktx = lean_format::read_texture(&dir.path().join(format!("{name}.ktx2"))).unwrap();
        assert_eq!(dds.levels, ktx.levels, "{name}");
    }
}

/// Write `n` (one normal everywhere, or per texel) as an EXR.
fn map(dir: &Path, name: &str, w: u32, h: u32, texel: impl Fn(u32, u32) -> Vec3) -> PathBuf {
    let n: Vec<Vec3> = (0..w * h).map(|i| texel(i % w, i / w)).collect();
    let path = dir.join(name);
    write_exr(&path, w, h, &n, false);
    path
}

#[test]
fn a_constant_map_stores_no_variance_and_a_checkerboard_its_closed_form() {
    let dir = tempfile::tempdir().unwrap();
    // Tilted, so |B|^2/2 and m are large and cancel: rounding alone would leave some
    // texels' half-float variance negative; the repair keeps it at 0 or one step above.
    let tilt = Vec3::new(0.61, -0.43, 0.66).normalize();
    let constant = map(dir.path(), "flat.exr", 16, 8, |_, _| tilt);
    let out = dir.path().join("flat.dds");
    let r = bake(&constant, &out, &[]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    for (k, (_, _, texels)) in stored(&out).iter().enumerate() {
        for s in texels {
            let v = s[2] - (s[0] * s[0] + s[1] * s[1]) / 2.0;
            // One half-float step of m at most.
            assert!(
                (0.0..=s[2] * 2f64.powi(-10)).contains(&v),
                "level {k}: variance {v} of a constant map"
            );
        }
    }
    // A checkerboard of slopes +-a along x: from level 1 on, B = 0 and m = a^2 / 2 (the mean
    // of x's variance a^2 and y's 0) exactly; level 0 holds each texel's own slope.
    let a = 2.0f64;
    let tilted = |s: f64| Vec3::new(s as f32, 0.0, 1.0).normalize();
    let board = map(dir.path(), "board.exr", 8, 8, |x, y| {
        tilted(if (x + y) % 2 == 0 { a } else { -a })
    });
    let out = dir.path().join("board.ktx2");
    let r = bake(&board, &out, &["--format", "rgba32f"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let levels = stored(&out);
    assert_eq!(levels.len(), 4);
    let a = tilted(a).x as f64 / tilted(a).z as f64; // the slope the f32 normal holds
    for (k, (_, _, texels)) in levels.iter().enumerate().skip(1) {
        for s in texels {
            assert!(s[0].abs() < 1e-6 && s[1].abs() < 1e-6, "level {k}: B {s:?}");
            assert!((s[2] - a * a / 2.0).abs() < 1e-5, "level {k}: m {}", s[2]);
        }
    }
    // A constant map's level 0 in the pair is exact; so is CLEAN's: B is the slope, m |B|^2/2.
    let (_, _, top) = &stored(&dir.path().join("flat.dds"))[0];
    let (bx, by) = (tilt.x as f64 / tilt.z as f64, tilt.y as f64 / tilt.z as f64);
    assert!((top[0][0] - bx).abs() < 1e-3 && (top[0][1] - by).abs() < 1e-3);
}

#[test]
fn a_base_power_adds_its_variance_to_m_and_is_recorded() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (9, 5);
    let n = normals(w, h, 5);
    let input = dir.path().join("n.exr");
    write_exr(&input, w, h, &n, false);
    let out = dir.path().join("c.exr");
    let r = bake(&input, &out, &["--format", "rgba32f", "--base-power", "64"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    check_against_reference(&out, (w, h), &n, "rgba32f", 1.0 / 64.0);
    assert_eq!(sidecar(&out).base_variance_baked, Some(1.0 / 64.0));
}

#[test]
fn verify_finds_a_changed_or_torn_clean_bake_and_skip_unchanged_skips() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let n = normals(6, 6, 9);
    let input = d.join("n.exr");
    write_exr(&input, 6, 6, &n, false);
    let out = d.join("c.dds");
    assert_eq!(bake(&input, &out, &[]).code, 0);
    let again = bake(&input, &out, &["--skip-unchanged"]);
    assert_eq!(again.code, 0, "{}", again.stderr);
    assert!(
        again.stderr.contains("skipped") && again.stderr.contains("c.dds is up to date"),
        "{}",
        again.stderr
    );
    // The reader engines use reads it whole, checked as it reads.
    let read = lean_format::outputs::read(&out).unwrap();
    assert_eq!(read.textures.len(), 1);
    assert_eq!(read.textures[0].levels.len() as u32, read.sidecar.levels);
    // One texel changed: the digest no longer matches.
    let mut bytes = std::fs::read(&out).unwrap();
    let last = bytes.len() - 1;
    bytes[last] ^= 1;
    std::fs::write(&out, &bytes).unwrap();
    let v = leanbake(&[os("verify"), out.as_os_str()]);
    assert_eq!(v.code, 1, "{}", v.stderr);
    assert!(v.stderr.contains("c.dds"), "{}", v.stderr);
    let e = lean_format::outputs::read(&out).unwrap_err().to_string();
    assert!(e.contains("c.dds"), "{e}");
    // Torn: another bake's texture beside this bake's sidecar.
    let other = d.join("other.dds");
    let n2 = normals(6, 6, 10);
    write_exr(&input, 6, 6, &n2, false);
    assert_eq!(bake(&input, &other, &[]).code, 0);
    std::fs::copy(&other, &out).unwrap();
    let v = leanbake(&[os("verify"), out.as_os_str()]);
    assert_eq!(v.code, 1, "{}", v.stderr);
    assert!(v.stderr.contains("error[torn]"), "{}", v.stderr);
}

#[test]
fn batch_names_the_one_output_by_role_and_the_depfile_declares_it() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let input = d.join("rock.exr");
    write_exr(&input, 5, 3, &normals(5, 3, 2), false);
    let out_dir = d.join("baked");
    let dep = d.join("bake.d");
    let r = leanbake(&[
        input.as_os_str(),
        os("--layout"),
        os("clean"),
        os("--out-dir"),
        out_dir.as_os_str(),
        os("--ext"),
        os("ktx2"),
        os("--depfile"),
        dep.as_os_str(),
        os("--json"),
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let baked = out_dir.join("rock.clean.ktx2");
    assert!(baked.is_file() && out_dir.join("rock.clean.ktx2.json").is_file());
    let report: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
    let rep = &report["files"][0]["report"];
    assert_eq!(rep["layout"], "clean");
    assert_eq!(rep["textures"].as_array().unwrap().len(), 1);
    assert!(rep["lean1"].as_str().unwrap().ends_with("rock.clean.ktx2"));
    assert!(rep.get("lean2").is_none(), "one texture: {rep}");
    assert!(rep["max_supported_power"].as_f64().unwrap() > 0.0);
    let depfile = std::fs::read_to_string(&dep).unwrap();
    let (targets, read) = depfile.trim_end().split_once(": ").unwrap();
    assert_eq!(targets, baked.to_str().unwrap(), "{depfile}");
    assert_eq!(read, input.to_str().unwrap());
}

/// `--bc6h-quality` picks the BC6H encoder's search: against the float bake's level 0 (the
/// texels the blocks were made from), decoded by `bcdec_rs`, the error falls as the search
/// grows and the default, fast, is within 5% of basic's; the default is fast's bytes and
/// id, and each other search has its own id.
#[test]
fn bc6h_quality_picks_the_search_and_names_it_in_the_bake_id() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let input = common::shared("normal_maps/water_normals.png");
    let float = d.join("float.dds");
    assert_eq!(bake(&input, &float, &[]).code, 0);
    let want = &stored(&float)[0].2;
    let id = |p: &Path| lean_format::read_bake_id(p).unwrap().expect("a bake id");
    let mut errors = Vec::new();
    let mut ids = Vec::new();
    for q in ["default", "very-fast", "fast", "basic"] {
        let out = d.join(format!("{q}.dds"));
        let flags: &[&str] = match q {
            "default" => &["--format", "bc"],
            q => &["--format", "bc", "--bc6h-quality", q],
        };
        let r = bake(&input, &out, flags);
        assert_eq!(r.code, 0, "{q}: {}", r.stderr);
        let side = sidecar(&out);
        let (c, m) = (side.slope_offset.unwrap(), side.moment_offset.unwrap());
        let got = &decoded_bc6h(&out)[0].2;
        let se: f64 = want
            .iter()
            .zip(got)
            .map(|(w, g)| {
                (g[0] - c - w[0]).powi(2) + (g[1] - c - w[1]).powi(2) + (g[2] - m - w[2]).powi(2)
            })
            .sum();
        errors.push((se / (3 * want.len()) as f64).sqrt());
        ids.push(id(&out));
    }
    let [default, very_fast, fast, basic] = errors[..] else {
        unreachable!()
    };
    eprintln!("RMSE: very-fast {very_fast:.3e}, fast {fast:.3e}, basic {basic:.3e}");
    assert_eq!(default, fast);
    assert!(very_fast > fast && fast <= 1.05 * basic, "{errors:?}");
    assert_eq!(
        std::fs::read(d.join("default.dds")).unwrap(),
        std::fs::read(d.join("fast.dds")).unwrap()
    );
    assert_eq!(ids[0], ids[2], "the default is fast");
    assert!(
        ids[1] != ids[2] && ids[2] != ids[3] && ids[1] != ids[3],
        "{ids:?}"
    );
}

#[test]
fn what_clean_cannot_hold_is_refused_before_anything_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let input = d.join("n.exr");
    write_exr(&input, 4, 4, &normals(4, 4, 1), false);
    let out = d.join("c.dds");
    for (flags, says) in [
        (&["--format", "rgba8"][..], "--format rgba8 is a unorm type"),
        (&["--format", "rgba16"][..], "rgba16f, rgba32f or bc"),
        (&["--scale", "2"][..], "--scale"),
        (&["--base-roughness", "0.5"][..], "roughness layout only"),
        (&["--bc6h-quality", "slow"][..], "--bc6h-quality"),
    ] {
        let r = bake(&input, &out, flags);
        assert_eq!(r.code, 2, "{flags:?}: {}", r.stderr);
        assert!(r.stderr.contains(says), "{flags:?}: {}", r.stderr);
    }
    // One texture: two outputs are a usage error, and the pair's one output is too.
    let (a, b) = (d.join("a.dds"), d.join("b.dds"));
    let r = leanbake(&[
        input.as_os_str(),
        os("--layout"),
        os("clean"),
        os("-o"),
        a.as_os_str(),
        b.as_os_str(),
    ]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(
        r.stderr
            .contains("clean writes 1 texture (clean), but 2 outputs were given"),
        "{}",
        r.stderr
    );
    let r = leanbake(&[input.as_os_str(), os("-o"), a.as_os_str()]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(
        r.stderr
            .contains("lean writes 2 textures (lean1, lean2), but 1 output was given"),
        "{}",
        r.stderr
    );
    // EXR holds only the float formats it is offered in; an output over the input is refused.
    let exr = d.join("c.exr");
    let r = bake(&input, &exr, &["--format", "bc"]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(r.stderr.contains("block-compressed"), "{}", r.stderr);
    assert!(!exr.exists());
    let r = bake(&input, &input, &[]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(r.stderr.contains("its own input"), "{}", r.stderr);
    for p in [&out, &a, &b] {
        assert!(!p.exists(), "{} written", p.display());
    }
    assert_no_temporaries(d);
}
