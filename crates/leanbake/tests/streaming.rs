//! The streamed DDS pair (packed band by band straight into both files) holds exactly the
//! bytes of the in-memory path: `pack_chain` then one `write` per texture.

use glam::Vec3;
use lean_core::mip::{EdgeMode, LeanChain, Precision};
use lean_core::normal::NormalMap;
use lean_core::storage::{PackOptions, StorageFormat};
use leanbake::formats::{Container, Texture, dds};

fn map(w: u32, h: u32) -> NormalMap {
    NormalMap::from_fn(w, h, |x, y| {
        let (u, v) = (x as f32 * 0.91, y as f32 * 1.37);
        Vec3::new(
            (u.sin() * 2.0 + v.cos()) * 0.6,
            (v * 0.7).sin() - u.cos() * 0.3,
            1.0,
        )
    })
}

#[test]
fn streamed_pair_equals_the_in_memory_pair_for_any_band_size() {
    let opts = PackOptions {
        scale: None,
        base_variance: 0.01,
    };
    for (w, h) in [(64, 64), (37, 5), (3, 200), (1, 1), (130, 17)] {
        let chain = LeanChain::build(&map(w, h), EdgeMode::Wrap, Precision::F32);
        for format in StorageFormat::ALL {
            let packed = format.pack_chain(&chain, &opts).unwrap();
            let want = |t| {
                let mut v = Vec::new();
                Container::Dds
                    .write(&packed, t, &mut std::io::Cursor::new(&mut v))
                    .unwrap();
                v
            };
            let (want1, want2) = (want(Texture::Lean1), want(Texture::Lean2));
            let packer = format.packer(&chain, &opts).unwrap();
            // One row per band, a few rows, and the bake's band size.
            for band in [
                1,
                3 * w as usize * format.bytes_per_texel(),
                dds::BAND_BYTES,
            ] {
                let (mut got1, mut got2) = (Vec::new(), Vec::new());
                let stats = dds::write_pair_streamed(
                    &packer,
                    ("a.dds".as_ref(), &mut got1),
                    ("b.dds".as_ref(), &mut got2),
                    band,
                )
                .unwrap();
                let what = format!("{w}x{h} {} band {band}", format.name());
                assert!(got1 == want1, "lean1 {what}");
                assert!(got2 == want2, "lean2 {what}");
                assert_eq!(stats.psd_fixes, packed.psd_fixes, "{what}");
                assert_eq!(stats.max_cov_error, packed.max_cov_error, "{what}");
            }
        }
    }
}
