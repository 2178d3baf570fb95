//! LEAN maps generated on the GPU, against the baker.

use glam::Vec3;
use lean_core::mip::EdgeMode;

use crate::support::gpu;

#[test]
fn gpu_lean_generation_agrees_with_the_baker() {
    let Some(gpu) = gpu() else { return };
    use lean_core::input::{RawImage, Samples, SourceInfo};
    use lean_core::mip::{LeanChain, Precision};
    use lean_core::normal::{DecodeOptions, decode_normals};
    // An odd-sized 8-bit map with steep and grazing texels (37x21: odd weights at every level).
    let img = image::RgbaImage::from_fn(37, 21, |x, y| {
        let a = (x as f32 * 0.7).sin() * 0.9;
        let b = (y as f32 * 0.45).cos() * 0.9;
        let n = Vec3::new(a, b, if (x + y) % 7 == 0 { 0.02 } else { 0.6 }).normalize();
        image::Rgba([0, 1, 2, 3].map(|c| {
            if c == 3 {
                255
            } else {
                ((n[c] * 0.5 + 0.5) * 255.0).round() as u8
            }
        }))
    });
    for y_down in [false, true] {
        let generated =
            lean_runtime::generate::generate(&gpu, &img, y_down, lean_core::normal::DEFAULT_Z_MIN);
        let raw = RawImage {
            width: 37,
            height: 21,
            channels: 4,
            channel_names: vec![],
            samples: Samples::U8(img.as_raw().clone()),
            info: SourceInfo {
                container: "png",
                bit_depth: 8,
                ..Default::default()
            },
        };
        let opts = DecodeOptions {
            y: if y_down {
                lean_core::normal::YConvention::YDown
            } else {
                lean_core::normal::YConvention::YUp
            },
            ..Default::default()
        };
        let (normals, _) = decode_normals(&raw, &opts).unwrap();
        let chain = LeanChain::from_normals(normals, EdgeMode::Wrap, Precision::F64);
        assert_eq!(generated.len(), chain.level_count());
        for (k, (w, h, l1, l2)) in generated.iter().enumerate() {
            assert_eq!((*w, *h), chain.level_dims(k));
            for y in 0..*h {
                for x in 0..*w {
                    let t = chain.texel_f64(k, x, y);
                    let i = (y * w + x) as usize;
                    let got = [
                        l1[i][0], l1[i][1], l1[i][2], l1[i][3], l2[i][0], l2[i][1], l2[i][2],
                        l2[i][3],
                    ];
                    for c in 0..8 {
                        let tol = 1e-4 * (1.0 + t[c].abs());
                        assert!(
                            (got[c] as f64 - t[c]).abs() < tol,
                            "y_down {y_down} level {k} ({x},{y}) c{c}: GPU {} vs CPU {}",
                            got[c],
                            t[c]
                        );
                    }
                }
            }
        }
    }
}
