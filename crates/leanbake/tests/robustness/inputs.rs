//! Hostile inputs: damaged PNGs, pipes and devices, usage errors, decompression bombs, lying EXR headers.

use std::path::Path;
use std::time::{Duration, Instant};

use crate::MEASURING;
use crate::common::*;
use crate::helpers::*;
#[cfg(target_os = "linux")]
use crate::memory::peak_kib_of;

#[test]
fn a_png_damaged_after_its_last_row_is_refused_as_corrupt() {
    let _shared = MEASURING.read().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let good = std::fs::read(shared("normal_maps/water_normals.png")).unwrap();
    // The last IDAT chunk: flip a bit of its data, leaving the CRC as it was.
    let mut at = 8;
    let mut last_idat = None;
    while at + 12 <= good.len() {
        let len = u32::from_be_bytes(good[at..at + 4].try_into().unwrap()) as usize;
        if &good[at + 4..at + 8] == b"IDAT" {
            last_idat = Some((at, len));
        }
        at += 12 + len;
    }
    let (at, len) = last_idat.unwrap();
    let mut bad = good.clone();
    bad[at + 8 + len - 2] ^= 0x01;
    let input = d.join("flipped.png");
    std::fs::write(&input, &bad).unwrap();
    let out = bake(&input, &d.join("a.dds"), &d.join("b.dds"), &[]);
    assert_eq!(out.code, 1, "{}", out.stderr);
    assert!(
        out.stderr.contains("error[corrupt]") && out.stderr.contains("flipped.png"),
        "{}",
        out.stderr
    );
    assert_eq!(non_lock_entries(d), ["flipped.png"], "nothing written");
}

#[cfg(unix)]
#[test]
fn pipes_and_devices_are_refused_at_once() {
    let _shared = MEASURING.read().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let fifo = d.join("pipe.png");
    let c = std::ffi::CString::new(fifo.as_os_str().as_encoded_bytes()).unwrap();
    // SAFETY: a valid NUL-terminated path.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o644) }, 0);
    for input in [
        fifo.as_path(),
        Path::new("/dev/zero"),
        Path::new("/dev/urandom"),
    ] {
        let t = Instant::now();
        let out = bake(input, &d.join("a.dds"), &d.join("b.dds"), &[]);
        assert_eq!(out.code, 1, "{}", out.stderr);
        assert!(out.stderr.contains("error[unreadable]"), "{}", out.stderr);
        assert!(out.stderr.contains("regular file"), "{}", out.stderr);
        assert!(t.elapsed() < Duration::from_secs(1), "{:?}", t.elapsed());
    }
    assert!(!d.join("a.dds").exists());
}

#[test]
fn usage_errors_exit_2_and_say_so_in_json() {
    let _shared = MEASURING.read().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let water = shared("normal_maps/water_normals.png");
    let (l1, l2) = (d.join("a.dds"), d.join("b.dds"));
    let bake_cases: &[&[&str]] = &[
        &["--format", "rgba8", "--scale", "nan"],
        &["--format", "rgba8", "--scale", "inf"],
        &["--format", "rgba8", "--scale", "0"],
        &["--format", "rgba8", "--scale=-1"],
        &["--format", "rgba8", "--scale", "-1"],
        &["--from-height", "--height-scale", "nan"],
        &["--from-height", "--height-scale=-4"],
        &["--threads", "100000"],
        &["--threads", "0"],
        &["--ext", "exr"],
    ];
    for extra in bake_cases {
        let t = Instant::now();
        let out = bake(&water, &l1, &l2, extra);
        assert_eq!(out.code, 2, "{extra:?}: {}", out.stderr);
        // The message names the flag at fault (the library names its parameter; the CLI
        // says the flag).
        let flag = extra
            .iter()
            .rev()
            .find(|a| a.starts_with("--"))
            .map(|a| a.split('=').next().unwrap())
            .unwrap();
        assert!(out.stderr.contains(flag), "{extra:?}: {}", out.stderr);
        assert!(
            t.elapsed() < Duration::from_secs(2),
            "{extra:?} took {:?}",
            t.elapsed()
        );
    }
    let analyze_cases: &[&[&str]] = &[
        &["--z-min", "2"],
        &["--max-error", "nan"],
        &["--samples", "0"],
        &["--base-power", "-3"],
    ];
    for extra in analyze_cases {
        let mut args = vec![os("analyze"), water.as_os_str()];
        args.extend(extra.iter().map(|s| os(s)));
        let out = leanbake(&args);
        assert_eq!(out.code, 2, "analyze {extra:?}: {}", out.stderr);
        assert!(
            out.stderr.contains(extra[0]),
            "analyze {extra:?}: {}",
            out.stderr
        );
    }
    // --json: a JSON error object on stdout, the exit code unchanged.
    for args in [
        vec![
            water.as_os_str(),
            os("--json"),
            os("--scale"),
            os("nan"),
            os("-o"),
            l1.as_os_str(),
            l2.as_os_str(),
        ],
        vec![water.as_os_str(), os("--json"), os("--no-such-flag")],
    ] {
        let out = leanbake(&args);
        assert_eq!(out.code, 2, "{}", out.stderr);
        let v: serde_json::Value = serde_json::from_str(&out.stdout).expect("JSON on stdout");
        assert_eq!(v["ok"], false);
        assert_eq!(v["error"]["code"], "parameter");
    }
    let missing = d.join("missing.png");
    let out = leanbake(&[os("analyze"), missing.as_os_str(), os("--json")]);
    assert_eq!(out.code, 1);
    let v: serde_json::Value = serde_json::from_str(&out.stdout).expect("JSON on stdout");
    assert_eq!(v["error"]["code"], "unreadable");
}

/// An ICC profile chunk that inflates to 600 MB (a decompression bomb in an ancillary chunk
/// decoders inflate whole) does not cost its inflated size: a 64x64 map bakes under
/// `--max-memory 200` at the peak of a small map.
#[cfg(target_os = "linux")]
#[test]
fn an_icc_bomb_in_a_png_bakes_within_the_memory_budget() {
    let _alone = MEASURING.write().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let plain = d.join("plain.png");
    noise_png(&plain, 64, 5);
    let bytes = std::fs::read(&plain).unwrap();
    // iCCP: name, NUL, method 0, a zlib stream of 600 MB of zeros.
    let mut z = fdeflate::Compressor::new(Vec::new()).unwrap();
    let zeros = vec![0u8; 1 << 20];
    for _ in 0..600 {
        z.write_data(&zeros).unwrap();
    }
    let mut iccp = b"bomb\0\0".to_vec();
    iccp.extend(z.finish().unwrap());
    // After IHDR (8 bytes of signature, 25 of IHDR), before the image data.
    let mut png = bytes[..33].to_vec();
    png_chunk(&mut png, b"iCCP", &iccp);
    png.extend_from_slice(&bytes[33..]);
    let bomb = d.join("bomb.png");
    std::fs::write(&bomb, &png).unwrap();
    let (a, b) = (d.join("a.dds"), d.join("b.dds"));
    let [input, l1, l2] = [&bomb, &a, &b].map(|p| p.to_str().unwrap());
    let args = [
        input,
        "-o",
        l1,
        l2,
        "-q",
        "--assume-linear",
        "--max-memory",
        "200",
    ];
    let (bomb_peak, code) = peak_kib_of(&args);
    assert_eq!(code, 0, "the bomb's map did not bake");
    let (plain_peak, code) = peak_kib_of(&[plain.to_str().unwrap(), "-o", l1, l2, "-q"]);
    assert_eq!(code, 0);
    eprintln!("peak: {bomb_peak} KiB with the bomb, {plain_peak} KiB without");
    assert!(
        bomb_peak < plain_peak + (16 << 10),
        "the ICC bomb cost {bomb_peak} KiB against {plain_peak} KiB"
    );
    // And the bake is the plain map's: the profile is not what the texels depend on.
    let baked = lean_format::read_texture(&d.join("a.dds")).unwrap();
    assert_eq!(baked.levels[0].0, 64);
}

/// An EXR whose header claims 100663297 x 1 texels is refused from the header: no memory is
/// spent on the size it claims.
#[cfg(target_os = "linux")]
#[test]
fn an_exr_header_that_claims_a_huge_size_is_refused_from_the_header() {
    let _alone = MEASURING.write().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let small = d.join("small.exr");
    exr::prelude::write_rgb_file(&small, 4, 1, |_, _| (0.5f32, 0.5, 1.0)).unwrap();
    let mut bytes = std::fs::read(&small).unwrap();
    // Every box2i attribute (dataWindow, displayWindow): xMax becomes 100663296.
    for name in [&b"dataWindow\0box2i\0"[..], &b"displayWindow\0box2i\0"[..]] {
        let at = bytes
            .windows(name.len())
            .position(|w| w == name)
            .expect("the attribute")
            + name.len()
            + 4; // the attribute's size
        bytes[at + 8..at + 12].copy_from_slice(&100_663_296i32.to_le_bytes());
    }
    let huge = d.join("huge.exr");
    std::fs::write(&huge, &bytes).unwrap();
    let start = Instant::now();
    let out = leanbake(&[
        huge.as_os_str(),
        os("-o"),
        d.join("a.dds").as_os_str(),
        d.join("b.dds").as_os_str(),
    ]);
    assert!(
        start.elapsed() < Duration::from_secs(1),
        "{:?}",
        start.elapsed()
    );
    assert_eq!(out.code, 1, "{}", out.stderr);
    assert!(
        out.stderr.contains("huge.exr") && out.stderr.contains("too-large"),
        "{}",
        out.stderr
    );
    let (a, b) = (d.join("a.dds"), d.join("b.dds"));
    let [input, l1, l2] = [&huge, &a, &b].map(|p| p.to_str().unwrap());
    let (peak, code) = peak_kib_of(&[input, "-o", l1, l2]);
    assert_eq!(code, 1);
    assert!(peak < 64 << 10, "peak {peak} KiB before the refusal");
}

/// A valid EXR whose channels are subsampled is a file leanbake does not read, not a damaged
/// one: `unsupported-format`, from the header.
#[test]
fn a_subsampled_exr_is_unsupported_not_corrupt() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let plain = d.join("plain.exr");
    exr::prelude::write_rgb_file(&plain, 4, 2, |_, _| (0.5f32, 0.5, 1.0)).unwrap();
    let mut bytes = std::fs::read(&plain).unwrap();
    // The channel list holds "B\0", then pixel type (4 bytes), pLinear and 3 reserved bytes,
    // then xSampling and ySampling: B becomes sampled every second texel both ways.
    let list = bytes
        .windows(7)
        .position(|w| w == b"chlist\0")
        .expect("a channel list");
    let b = list
        + bytes[list..]
            .windows(2)
            .position(|w| w == b"B\0")
            .expect("channel B");
    let sampling = b + 2 + 4 + 4;
    bytes[sampling..sampling + 4].copy_from_slice(&2i32.to_le_bytes());
    bytes[sampling + 4..sampling + 8].copy_from_slice(&2i32.to_le_bytes());
    let sub = d.join("sub.exr");
    std::fs::write(&sub, &bytes).unwrap();
    let out = leanbake(&[
        sub.as_os_str(),
        os("-o"),
        d.join("a.dds").as_os_str(),
        d.join("b.dds").as_os_str(),
    ]);
    assert_eq!(out.code, 1, "{}", out.stderr);
    assert!(
        out.stderr.contains("sub.exr")
            && out.stderr.contains("unsupported-format")
            && out.stderr.contains("subsampled"),
        "{}",
        out.stderr
    );
}
