//! The difference pass.

use lean_runtime::renderer::{Renderer, Settings};

use crate::common::*;
use crate::support::gpu;

#[test]
fn difference_pass_is_the_scaled_absolute_difference() {
    let Some(gpu) = gpu() else { return };
    let (w, h) = (16u32, 8u32);
    let a = image::RgbaImage::from_fn(w, h, |x, y| {
        image::Rgba([(x * 15) as u8, (y * 30) as u8, 128, 255])
    });
    let b = image::RgbaImage::from_fn(w, h, |x, y| {
        image::Rgba([(y * 20) as u8, (x * 10) as u8, 100, 255])
    });
    let mut r = Renderer::new(&gpu, w, h, Settings::default());
    let d = r.difference(&gpu, &a, &b, 2.0);
    for (i, px) in d.pixels().enumerate() {
        let (pa, pb) = (a.as_raw(), b.as_raw());
        for c in 0..3 {
            // Inputs are sRGB textures: the difference is taken in linear space, then scaled.
            let la = srgb_to_linear(pa[4 * i + c]);
            let lb = srgb_to_linear(pb[4 * i + c]);
            let want = ((la - lb).abs() * 2.0).min(1.0);
            // One step of output rounding plus the hardware sRGB decode (not exact on all GPUs).
            assert!(
                (px[c] as f64 / 255.0 - want).abs() <= 2.0 / 255.0,
                "pixel {i} c{c}: {} vs {want}",
                px[c]
            );
        }
    }
}
