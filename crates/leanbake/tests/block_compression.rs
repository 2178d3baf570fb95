//! `--format bc`: the roughness layout block-compressed (BC5 normals, BC4 roughness), baked
//! through the command line. Every level is decoded by an independent decoder (the PyPI
//! package `texture2ddecoder`, which `.ci/run` installs into `target/python`) and by
//! lean-core's own, and held against the float64 reference of SPEC section 8 (lean-core's test
//! support) within the error BC4 allows; the DDS header's DXGI format is read here from the
//! bytes. Odd sizes and 1x1 (partial blocks), steep and grazing normals, both Y conventions,
//! the refusals.

mod common;
mod maps;

#[path = "../../lean-core/tests/support/roughness_reference.rs"]
mod roughness_reference;

use std::ffi::OsStr;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use common::{leanbake, python_with};
use lean_core::storage::block::BlockFormat;
use lean_format::sidecar::Sidecar;
use maps::{normals, write_exr};
use roughness_reference::reference;

/// Where `.ci/run` installs texture2ddecoder, or `None` after saying the test is skipped (a
/// failure under CI).
fn decoder_path() -> Option<PathBuf> {
    python_with(
        "texture2ddecoder",
        "texture2ddecoder",
        "python3 -m pip install --target target/python texture2ddecoder==1.0.6",
    )
}

/// Each level decoded by texture2ddecoder: 8-bit codes, `channels()` a texel.
fn independent(path: &Path, levels: &[(BlockFormat, u32, u32, &[u8])]) -> Vec<Vec<u8>> {
    let request: Vec<serde_json::Value> = levels
        .iter()
        .map(|(f, w, h, data)| {
            let hex: String = data.iter().map(|b| format!("{b:02x}")).collect();
            serde_json::json!({"format": lean_core::names::Named::name(*f), "width": w, "height": h, "data": hex})
        })
        .collect();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/support/bc_decode.py");
    let mut child = Command::new("python3")
        .arg(script)
        .env("PYTHONPATH", path)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .expect("run python3");
    child
        .stdin
        .take()
        .unwrap()
        .write_all(serde_json::to_string(&request).unwrap().as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "texture2ddecoder failed");
    serde_json::from_slice(&out.stdout).unwrap()
}

fn os(s: &str) -> &OsStr {
    OsStr::new(s)
}

/// The DXGI format of a DDS file with a DX10 header: the first word after the magic and the
/// 124-byte header.
fn dxgi_format(path: &Path) -> u32 {
    let b = std::fs::read(path).unwrap();
    assert_eq!(&b[..4], b"DDS ");
    assert_eq!(&b[84..88], b"DX10", "a DX10 header");
    u32::from_le_bytes(b[128..132].try_into().unwrap())
}

/// The worst error BC4 may leave in a block of values spanning `range`: the eight-value
/// palette's half step between endpoints at the block's extremes is `range / 14`; twice that
/// leaves the encoder room to trade the extremes for the rest, plus the 8-bit rounding of
/// the encoder's input and of the endpoints.
fn bc4_bound(range: f64) -> f64 {
    range / 7.0 + 2.0 / 255.0
}

/// For every texel, the range of `values` over its 4x4 block.
fn block_ranges(values: &[f64], w: usize, h: usize) -> Vec<f64> {
    (0..w * h)
        .map(|i| {
            let (bx, by) = (i % w / 4 * 4, i / w / 4 * 4);
            let block: Vec<f64> = (by..(by + 4).min(h))
                .flat_map(|y| (bx..(bx + 4).min(w)).map(move |x| (x, y)))
                .map(|(x, y)| values[y * w + x])
                .collect();
            let max = block.iter().cloned().fold(f64::MIN, f64::max);
            let min = block.iter().cloned().fold(f64::MAX, f64::min);
            max - min
        })
        .collect()
}

/// Gently varying normals: slopes within 0.6, changing by at most 0.1 a texel.
fn smooth_normals(w: u32, h: u32) -> Vec<glam::Vec3> {
    (0..w * h)
        .map(|i| {
            let (x, y) = ((i % w) as f32, (i / w) as f32);
            glam::Vec3::new(0.5 * (x / 5.0).sin(), 0.3 * (y / 4.0).cos() + 0.1, 1.0).normalize()
        })
        .collect()
}

#[test]
fn bc_textures_decode_independently_to_the_float64_reference() {
    let Some(python) = decoder_path() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // Steep random maps (a block spans most of the range: the bound is loose there), and a
    // smooth one, where a block spans little and the bound is tight.
    let cases = [
        ((13, 6), false, false),
        ((4, 9), true, false),
        ((1, 1), false, false),
        ((37, 20), false, false),
        ((32, 16), false, true),
    ];
    for ((w, h), y_down, smooth) in cases {
        let n = if smooth {
            smooth_normals(w, h)
        } else {
            normals(w, h, (w * 17 + h) as u64)
        };
        let input = d.join(format!("in_{w}x{h}.exr"));
        write_exr(&input, w, h, &n, y_down);
        let want = reference(&n, &vec![0.35; n.len()], w as usize, h as usize);
        let sign = if y_down { -1.0 } else { 1.0 };
        let mut flags = vec![
            "--layout",
            "roughness",
            "--base-roughness",
            "0.35",
            "--format",
            "bc",
        ];
        if y_down {
            flags.push("--y-down");
        }
        let mut baked = Vec::new();
        for ext in ["dds", "ktx2"] {
            let (np, rp) = (d.join(format!("n{w}.{ext}")), d.join(format!("r{w}.{ext}")));
            let mut args: Vec<&OsStr> = vec![input.as_os_str()];
            args.extend(flags.iter().map(|s| os(s)));
            args.extend([os("-o"), np.as_os_str(), rp.as_os_str()]);
            let out = leanbake(&args);
            assert_eq!(out.code, 0, "{w}x{h} {ext}: {}", out.stderr);
            let v = leanbake(&[os("verify"), np.as_os_str()]);
            assert_eq!(v.code, 0, "{}", v.stderr);
            baked.push((np, rp));
        }
        let (dds_n, dds_r) = &baked[0];
        // DXGI_FORMAT_BC5_UNORM 83, DXGI_FORMAT_BC4_UNORM 80 (the DXGI_FORMAT enumeration).
        assert_eq!((dxgi_format(dds_n), dxgi_format(dds_r)), (83, 80));
        let nt = lean_format::read_texture(dds_n).unwrap();
        let rt = lean_format::read_texture(dds_r).unwrap();
        assert_eq!(
            (nt.block, rt.block),
            (Some(BlockFormat::Bc5), Some(BlockFormat::Bc4))
        );
        assert_eq!(nt.levels.len(), want.len(), "{w}x{h}: a full chain");
        // The KTX2 bake holds the same blocks.
        for (ktx, dds) in [(&baked[1].0, &nt), (&baked[1].1, &rt)] {
            let k = lean_format::read_texture(ktx).unwrap();
            assert_eq!(
                (k.block, &k.levels),
                (dds.block, &dds.levels),
                "{}",
                ktx.display()
            );
        }
        let mut requests = Vec::new();
        for k in 0..want.len() {
            let (lw, lh, nb) = &nt.levels[k];
            let (_, _, rb) = &rt.levels[k];
            // Whole 4x4 blocks, a partial one rounded up.
            let blocks = (lw.div_ceil(4) * lh.div_ceil(4)) as usize;
            assert_eq!(
                (nb.len(), rb.len()),
                (16 * blocks, 8 * blocks),
                "{w}x{h} level {k}"
            );
            requests.push((BlockFormat::Bc5, *lw, *lh, &nb[..]));
            requests.push((BlockFormat::Bc4, *lw, *lh, &rb[..]));
        }
        let theirs = independent(&python, &requests);
        let mut worst = 0.0f64;
        for (k, level) in want.iter().enumerate() {
            let (lw, lh) = (nt.levels[k].0 as usize, nt.levels[k].1 as usize);
            let ours_n = BlockFormat::Bc5.decode(lw as u32, lh as u32, &nt.levels[k].2);
            let ours_r = BlockFormat::Bc4.decode(lw as u32, lh as u32, &rt.levels[k].2);
            // Ours decodes exactly, theirs to 8 bits (its integer palette rounds down): within
            // one code.
            for (a, b) in ours_n
                .iter()
                .chain(&ours_r)
                .zip(theirs[2 * k].iter().chain(&theirs[2 * k + 1]))
            {
                assert!(
                    (*a as f64 * 255.0 - *b as f64).abs() <= 1.0 + 1e-3,
                    "{w}x{h} level {k}: {a} against {b}/255"
                );
            }
            let r_ref: Vec<f64> = level.iter().map(|t| t.1).collect();
            let x_ref: Vec<f64> = level.iter().map(|t| 0.5 * t.0[0] + 0.5).collect();
            let y_ref: Vec<f64> = level.iter().map(|t| 0.5 * sign * t.0[1] + 0.5).collect();
            let ranges = [&r_ref, &x_ref, &y_ref].map(|v| block_ranges(v, lw, lh));
            for i in 0..lw * lh {
                let r = theirs[2 * k + 1][i] as f64 / 255.0;
                let bound = bc4_bound(ranges[0][i]) + 1.0 / 255.0;
                assert!(
                    (r - r_ref[i]).abs() <= bound,
                    "{w}x{h} level {k} texel {i}: roughness {r} against {} (bound {bound})",
                    r_ref[i]
                );
                worst = worst.max((ours_r[i] as f64 - r_ref[i]).abs());
                for (c, refs) in [(0, &x_ref), (1, &y_ref)] {
                    let v = theirs[2 * k][2 * i + c] as f64 / 255.0;
                    let bound = bc4_bound(ranges[1 + c][i]) + 1.0 / 255.0;
                    assert!(
                        (v - refs[i]).abs() <= bound,
                        "{w}x{h} level {k} texel {i} channel {c}: {v} against {} (bound {bound})",
                        refs[i]
                    );
                }
            }
        }
        // The sidecar names the block formats and reports the error measured here.
        let side = Sidecar::read(&lean_format::sidecar::path_for(dds_n)).unwrap();
        let texels: Vec<&str> = side.textures.iter().map(|t| t.texel.as_str()).collect();
        assert_eq!(texels, ["bc5", "bc4"]);
        assert_eq!(lean_core::names::Named::name(side.format), "bc");
        // Against the exporter's f32 roughness, not the f64 reference: within its rounding.
        let reported = side.max_roughness_error.unwrap();
        assert!(
            (reported - worst).abs() < 1e-4,
            "{w}x{h}: reported {reported}, measured {worst}"
        );
    }
}

#[test]
fn bc_is_refused_where_it_cannot_hold_the_textures() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let n = normals(8, 8, 3);
    let input = d.join("in.exr");
    write_exr(&input, 8, 8, &n, false);
    let (a, b) = (d.join("a.dds"), d.join("b.dds"));
    let (ae, be) = (d.join("a.exr"), d.join("b.exr"));
    let roughness = ["--layout", "roughness", "--base-roughness", "0.3"];
    let cases: [(Vec<&str>, [&Path; 2], &str); 2] = [
        (
            vec![],
            [&a, &b],
            "--format bc applies to the roughness and clean layouts only",
        ),
        (
            roughness.to_vec(),
            [&ae, &be],
            "format bc is block-compressed",
        ),
    ];
    for (flags, outs, says) in cases {
        let mut args: Vec<&OsStr> = vec![input.as_os_str(), os("--format"), os("bc")];
        args.extend(flags.iter().map(|s| os(s)));
        args.extend([os("-o"), outs[0].as_os_str(), outs[1].as_os_str()]);
        let out = leanbake(&args);
        assert_eq!(out.code, 2, "{flags:?}: {}", out.stderr);
        assert!(out.stderr.contains(says), "{flags:?}: {}", out.stderr);
        assert!(!outs[0].exists() && !outs[1].exists(), "nothing written");
    }
}

#[test]
fn an_orm_base_gives_a_bc7_orm_texture_that_decodes_independently() {
    let Some(py) = decoder_path() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (w, h) = (13u32, 6u32);
    let n = normals(w, h, 21);
    let input = d.join("n.exr");
    write_exr(&input, w, h, &n, false);
    // As ORM maps are: occlusion and roughness varying smoothly and independently, metallic
    // 0 or 1 by region with its edge inside a block (channels that do not vary together are
    // BC7's hard case: its modes share one set of indices across them), as 16-bit codes.
    let q = |v: f64| (v * 65535.0).round() / 65535.0;
    let orm: Vec<[f64; 3]> = (0..w * h)
        .map(|i| {
            let (x, y) = ((i % w) as f64, (i / w) as f64);
            let metal = if x < 6.0 { 0.0 } else { 1.0 };
            [q(0.3 + 0.05 * x), q(0.8 - 0.1 * y), metal]
        })
        .collect();
    let map = d.join("orm.png");
    image::ImageBuffer::<image::Rgb<u16>, _>::from_fn(w, h, |x, y| {
        let t = orm[(y * w + x) as usize];
        image::Rgb(t.map(|v| (v * 65535.0).round() as u16))
    })
    .save(&map)
    .unwrap();
    let (np, op) = (d.join("n.dds"), d.join("orm.dds"));
    let out = leanbake(&[
        input.as_os_str(),
        os("--layout"),
        os("roughness"),
        os("--orm"),
        map.as_os_str(),
        os("--format"),
        os("bc"),
        os("-o"),
        np.as_os_str(),
        op.as_os_str(),
    ]);
    assert_eq!(out.code, 0, "{}", out.stderr);
    assert_eq!(dxgi_format(&op), 98, "DXGI_FORMAT_BC7_UNORM");
    assert_eq!(dxgi_format(&np), 83, "DXGI_FORMAT_BC5_UNORM");
    let t = lean_format::read_texture(&op).unwrap();
    assert_eq!((t.block, t.channels), (Some(BlockFormat::Bc7), 4));
    // The float64 reference: roughness per level, occlusion and metallic box-filtered.
    let rough: Vec<f64> = orm.iter().map(|t| t[1]).collect();
    let want = reference(&n, &rough, w as usize, h as usize);
    let mut level: Vec<[f64; 5]> = orm.iter().map(|t| [t[0], t[2], 0.0, 0.0, 0.0]).collect();
    let (mut lw, mut lh) = (w as usize, h as usize);
    let requests: Vec<(BlockFormat, u32, u32, &[u8])> = t
        .levels
        .iter()
        .map(|(lw, lh, b)| (BlockFormat::Bc7, *lw, *lh, &b[..]))
        .collect();
    let theirs = independent(&py, &requests);
    let (mut worst_r, mut worst_other, mut sum, mut count) = (0.0f64, 0.0f64, 0.0f64, 0usize);
    for (k, want_k) in want.iter().enumerate() {
        if k > 0 {
            (level, lw, lh) = roughness_reference::filter(&level, lw, lh);
        }
        let (tw, th, bytes) = &t.levels[k];
        assert_eq!((*tw as usize, *th as usize), (lw, lh));
        let ours = BlockFormat::Bc7.decode(*tw, *th, bytes);
        for (i, (_, r, _)) in want_k.iter().enumerate() {
            for c in 0..4 {
                let (a, b) = (ours[i * 4 + c] as f64 * 255.0, theirs[k][i * 4 + c] as f64);
                assert!(
                    (a - b).abs() <= 1.0,
                    "level {k} texel {i} channel {c}: ours {a}, texture2ddecoder {b}"
                );
            }
            let got = |c: usize| theirs[k][i * 4 + c] as f64 / 255.0;
            // Mode 6 shares a p-bit between colour and alpha: 254 or 255, never less.
            assert!(theirs[k][i * 4 + 3] >= 254, "alpha is within a code of 1");
            worst_r = worst_r.max((got(1) - r).abs());
            for (c, expect) in [(0, level[i][0]), (2, level[i][1])] {
                worst_other = worst_other.max((got(c) - expect).abs());
                sum += (got(c) - expect).abs();
                count += 1;
            }
            sum += (got(1) - r).abs();
            count += 1;
        }
    }
    // BC7 has no per-channel bound like BC4's (its indices are shared across channels): the
    // decoded errors are held to a few 8-bit codes on smooth channels and a few hundredths at
    // the metallic edge (measured 0.003 mean, 0.006 roughness, 0.028 occlusion/metallic), and
    // the sidecar must report the roughness error the independent decoder finds.
    let mean = sum / count as f64;
    assert!(mean < 0.01, "mean |decoded - reference| {mean}");
    assert!(worst_r < 0.03, "roughness {worst_r}");
    assert!(worst_other < 0.08, "occlusion/metallic {worst_other}");
    let side = Sidecar::read(&lean_format::sidecar::path_for(&np)).unwrap();
    let texels: Vec<&str> = side.textures.iter().map(|t| t.texel.as_str()).collect();
    assert_eq!(texels, ["bc5", "bc7"]);
    let reported = side.max_roughness_error.unwrap();
    assert!(
        (reported - worst_r).abs() <= 0.5 / 255.0 + 1e-6,
        "reported {reported}, measured {worst_r}"
    );
    eprintln!(
        "BC7 ORM: mean error {mean:.4}, worst roughness {worst_r:.4}, worst R/B {worst_other:.4}"
    );
    let v = leanbake(&[os("verify"), np.as_os_str()]);
    assert_eq!(v.code, 0, "{}", v.stderr);
}
