//! Decode + validate + bake arbitrary bytes the way `leanbake` does (an 8-bit PNG streamed
//! into the pass over level 0, anything else decoded whole first): nothing may panic or hang,
//! whatever decodes must pack to finite values, and a streamed PNG must give the counts of the
//! whole-image path. `cargo fuzz run decode_bake` (nightly, or RUSTC_BOOTSTRAP=1).
#![no_main]

use std::path::Path;

use lean_core::mip::{EdgeMode, LeanChain, Precision};
use lean_core::normal::DecodeOptions;
use lean_core::storage::{PackOptions, StorageFormat};
use lean_core::validate::{self, CheckOptions};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    // The first byte picks the extension the decoder falls back on (TGA has no signature).
    let (name, bytes) = match data.split_first() {
        Some((b, rest)) => ([ "f.png", "f.tga", "f.tif", "f.jpg", "f.exr" ][*b as usize % 5], rest),
        None => return,
    };
    let path = Path::new(name);
    let decode = DecodeOptions::default();
    let (_, raw, first) = lean_core::input::decode_streaming(bytes, path, |_| (), |header, rows| {
        // Keep iterations fast; size limits are the decoders' business.
        (header.texels() <= 1 << 20)
            .then(|| LeanChain::decode_rows(header, &decode, Precision::F32, None, rows))
    });
    let Ok(raw) = raw else { return };
    if raw.texels() > 1 << 20 {
        return;
    }
    let opts = CheckOptions::default();
    let _ = validate::check_raw(&raw, &opts);
    let whole = lean_core::input::decode(bytes, path)
        .ok()
        .and_then(|w| LeanChain::decode(w, &decode, EdgeMode::Wrap, Precision::F32).ok());
    let (chain, stats) = match first {
        Some(Some(Ok(Some(first)))) => first.into_chain(raw.clone(), EdgeMode::Wrap),
        _ => match LeanChain::decode(raw.clone(), &decode, EdgeMode::Wrap, Precision::F32) {
            Ok(c) => c,
            Err(_) => return,
        },
    };
    if let Some((_, whole_stats)) = &whole {
        assert_eq!(&stats, whole_stats, "streamed and whole-image decodes disagree");
    }
    assert!(chain.normals().data().iter().all(|n| n.is_finite() && n.z > 0.0));
    let _ = validate::check_normals(&raw, &chain, &stats, &opts);
    for f in [StorageFormat::Rgba16F, StorageFormat::Rgba8Unorm] {
        if let Ok(p) = f.pack_chain(&chain, &PackOptions::default()) {
            for l in &p.levels {
                for t in f.decode_level(p.scale, &l.lean1, &l.lean2) {
                    assert!(t.to_array().iter().all(|v| v.is_finite()));
                }
            }
        }
    }
});
