//! Decode + validate + bake arbitrary bytes: nothing may panic, and whatever decodes must
//! pack to finite values. `cargo fuzz run decode_bake` (nightly, or RUSTC_BOOTSTRAP=1).
#![no_main]

use std::path::Path;

use lean_core::mip::{EdgeMode, LeanChain, Precision};
use lean_core::normal::{DecodeOptions, decode_normals};
use lean_core::storage::{PackOptions, StorageFormat};
use lean_core::validate::{self, CheckOptions};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    // The first byte picks the extension the decoder falls back on (TGA has no signature).
    let (name, bytes) = match data.split_first() {
        Some((b, rest)) => ([ "f.png", "f.tga", "f.tif", "f.jpg", "f.exr" ][*b as usize % 5], rest),
        None => return,
    };
    let Ok(raw) = lean_core::input::decode(bytes, Path::new(name)) else { return };
    if raw.texels() > 1 << 20 {
        return; // keep iterations fast; size limits are the decoders' business
    }
    let opts = CheckOptions::default();
    let _ = validate::check_raw(&raw, &opts);
    let Ok((normals, stats)) = decode_normals(&raw, &DecodeOptions::default()) else { return };
    assert!(normals.data().iter().all(|n| n.is_finite() && n.z > 0.0));
    let chain = LeanChain::from_normals(normals, EdgeMode::Wrap, Precision::F32);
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
