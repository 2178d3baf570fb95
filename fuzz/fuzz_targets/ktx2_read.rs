//! Read arbitrary bytes as a KTX2 file the way `leanbake verify` and the readers do: nothing
//! may panic, allocate beyond what the file's own levels need, or hang; whatever reads must
//! write back (uncompressed) to a file that reads to the same texture. `cargo fuzz run
//! ktx2_read` (nightly, or RUSTC_BOOTSTRAP=1).
#![no_main]

use lean_format::ktx2::{self, Ktx2Options};
use lean_format::TextureLevels;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = ktx2::metadata(data);
    let _ = ktx2::bake_id(&mut std::io::Cursor::new(data));
    let Ok(t) = ktx2::read(data) else { return };
    for (k, (w, h, bytes)) in t.levels.iter().enumerate() {
        let want = lean_core::storage::level_bytes(t.format, t.channels, t.block, (*w, *h));
        assert_eq!(bytes.len(), want, "level {k}");
    }
    let levels = TextureLevels {
        format: t.format,
        channels: t.channels,
        block: t.block,
        levels: t.levels.iter().map(|(w, h, b)| (*w, *h, &b[..])).collect(),
    };
    let mut out = Vec::new();
    let id = t.bake_id.unwrap_or_default();
    ktx2::write_levels(&levels, &id, &Ktx2Options::default(), &mut out).unwrap();
    let back = ktx2::read(&out).unwrap();
    assert_eq!(back.levels, t.levels);
    assert_eq!(
        (back.format, back.channels, back.block),
        (t.format, t.channels, t.block)
    );
});
