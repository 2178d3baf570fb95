//! Decode + validate + bake arbitrary bytes the way `leanbake` does (an 8-bit PNG streamed
//! into the pass over level 0, anything else decoded whole first): nothing may panic or hang,
//! whatever decodes must pack to finite values, a streamed PNG must give the counts of the
//! whole-image path, and level 0 packed during the pass (as the bake writes it) must hold the
//! bytes of the chain's packer. `cargo fuzz run decode_bake` (nightly, or RUSTC_BOOTSTRAP=1).
//! Compile-checked by `cargo check --manifest-path fuzz/Cargo.toml` (the fuzz crate is not in
//! the workspace, so nothing else builds it).
#![no_main]

use std::path::Path;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};

use lean_core::mip::{EdgeMode, Precision};
use lean_core::normal::DecodeOptions;
use lean_core::pass::{self, Decoded, LevelOneRows, LevelZeroRows, PassSink, Streamed};
use lean_core::storage::{EarlyPacker, PackOptions, PackScratch, StorageFormat};
use lean_core::validate::{self, CheckOptions};
use libfuzzer_sys::fuzz_target;

/// Packs levels 0 and 1 in RGBA16F as the bake's writer does, keeping the bands.
struct Early {
    packer: EarlyPacker,
    bands: Mutex<Vec<(u32, Vec<u8>, Vec<u8>)>>,
    level1: Mutex<Vec<(u32, Vec<u8>, Vec<u8>)>>,
    refused: AtomicBool,
}

impl Early {
    fn new() -> Self {
        let packer = StorageFormat::Rgba16F
            .early_packer(&PackOptions::default(), Precision::F32)
            .unwrap()
            .expect("a float format packs early");
        Self {
            packer,
            bands: Mutex::default(),
            level1: Mutex::default(),
            refused: AtomicBool::new(false),
        }
    }

    /// Levels 0 and 1 of both textures, the bands in row order.
    fn levels(self) -> [(Vec<u8>, Vec<u8>); 2] {
        [self.bands, self.level1].map(|bands| {
            let mut bands = bands.into_inner().unwrap();
            bands.sort_by_key(|b| b.0);
            let a = bands.iter().flat_map(|b| b.1.iter().copied()).collect();
            let b = bands.iter().flat_map(|b| b.2.iter().copied()).collect();
            (a, b)
        })
    }
}

impl PassSink for Early {
    fn rows(&self, r: LevelZeroRows<'_>) {
        let n = self.packer.row_bytes(r.width) * (r.normals.len() / r.width as usize);
        let (mut a, mut b) = (vec![0; n], vec![0; n]);
        match self.packer.pack(r, &mut a, &mut b, &mut PackScratch::default()) {
            Some(_) => self.bands.lock().unwrap().push((r.first_row, a, b)),
            None => self.refused.store(true, Ordering::Relaxed),
        }
    }

    fn takes_level_one(&self) -> bool {
        true
    }

    fn level_one(&self, r: LevelOneRows<'_>) {
        let n = self.packer.row_bytes(r.width) * (r.moments.len() / r.width as usize);
        let (mut a, mut b) = (vec![0; n], vec![0; n]);
        self.packer.pack_level_one(r, &mut a, &mut b, &mut PackScratch::default());
        self.level1.lock().unwrap().push((r.first_row, a, b));
    }
}

fuzz_target!(|data: &[u8]| {
    // The first byte picks the extension the decoder falls back on (TGA has no signature).
    let (name, bytes) = match data.split_first() {
        Some((b, rest)) => ([ "f.png", "f.tga", "f.tif", "f.jpg", "f.exr" ][*b as usize % 5], rest),
        None => return,
    };
    let path = Path::new(name);
    // Keep iterations fast; size limits are the decoders' business.
    if lean_core::input::dimensions(bytes, path).is_ok_and(|d| d.width as u64 * d.height as u64 > 1 << 20) {
        return;
    }
    let decode = DecodeOptions::default();
    let (streamed_early, whole_early) = (Early::new(), Early::new());
    let (_, streamed) =
        pass::decode_streaming(bytes, path, |_| (), &decode, Precision::F32, Some(&streamed_early));
    let Ok(Streamed { image: raw, outcome }) = streamed else { return };
    if raw.texels() > 1 << 20 {
        return;
    }
    let opts = CheckOptions::default();
    let _ = validate::check_raw(&raw, &opts);
    let whole = lean_core::input::decode(bytes, path)
        .ok()
        .and_then(|w| pass::decode(w, &decode, EdgeMode::Wrap, Precision::F32, None).ok());
    let (Decoded { chain, stats, sums }, early) = match outcome {
        Some(outcome) => (outcome.into_chain(raw.clone(), EdgeMode::Wrap), streamed_early),
        None => match pass::decode(raw.clone(), &decode, EdgeMode::Wrap, Precision::F32, Some(&whole_early)) {
            Ok(d) => (d, whole_early),
            Err(_) => return,
        },
    };
    if let Some(w) = &whole {
        assert_eq!(&stats, &w.stats, "streamed and whole-image decodes disagree");
    }
    assert!(chain.normals().data().iter().all(|n| n.is_finite() && n.z > 0.0));
    // The same map with every level kept: what the sink took must not change a thing.
    let kept = pass::decode(raw.clone(), &decode, EdgeMode::Wrap, Precision::F32, None).unwrap();
    assert_eq!(
        validate::check_normals(&raw, &chain, &sums, &stats, &opts),
        validate::check_normals(&raw, &kept.chain, &kept.sums, &kept.stats, &opts),
        "findings differ where level 1 went to the sink"
    );
    let kept = kept.chain;
    let handed = chain.level_count() > 1 && chain.first_stored() == 2;
    let refused = early.refused.load(Ordering::Relaxed);
    match StorageFormat::Rgba16F.pack_chain(&kept, &PackOptions::default()) {
        Ok(p) => {
            assert!(!refused, "level 0 refused early but not by the chain's packer");
            let levels = early.levels();
            let level = |k: usize| (p.levels[k].lean1.clone(), p.levels[k].lean2.clone());
            assert!(levels[0] == level(0), "level 0 packed early differs");
            if handed {
                assert!(levels[1] == level(1), "level 1 packed early differs");
            } else {
                assert!(levels[1].0.is_empty(), "level 1 handed over but kept");
            }
            let packer = StorageFormat::Rgba16F.packer(&chain, &PackOptions::default()).unwrap();
            for k in 2..p.levels.len() {
                let (w, h) = chain.level_dims(k);
                let n = packer.row_bytes(k) * h as usize;
                let (mut a, mut b) = (vec![0; n], vec![0; n]);
                packer.pack_rows(k, 0..h, &mut a, &mut b);
                assert!((a, b) == level(k), "level {k} ({w}x{h}) differs where level 1 was handed over");
            }
        }
        Err(_) => assert!(refused, "the chain's packer refused a map packed early"),
    }
    for f in [StorageFormat::Rgba16F, StorageFormat::Rgba8Unorm] {
        if let Ok(p) = f.pack_chain(&kept, &PackOptions::default()) {
            for l in &p.levels {
                for t in f.decode_level(p.scale, &l.lean1, &l.lean2) {
                    assert!(t.to_array().iter().all(|v| v.is_finite()));
                }
            }
        }
    }
});
