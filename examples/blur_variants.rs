//! Fragment or compute bilateral blur: which is faster on this adapter?
//!
//! ```sh
//! cargo run --release --example blur_variants
//! ```
//!
//! Renders the example scene's G-buffer at 1024x768, then times one horizontal blur pass of
//! each variant with the same parameters (7 taps; sigma 2, 6 and 12 px, within the compute
//! tile's 48-pixel apron), medians of 10 passes with GPU timestamps. The fragment pass is the
//! renderer's (limited to the object's screen rectangle); the compute pass covers the whole
//! image in 64-pixel line tiles.

use std::path::PathBuf;

use lean_core::profile::Profile;
use lean_runtime::gpu::Gpu;
use lean_runtime::renderer::{Mode, Renderer, Settings};
use lean_shaders::uniforms::BlurParams;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

fn main() {
    // SAFETY: the first statement of main: no other thread exists yet.
    unsafe { lean_runtime::gpu::quiet_headless_device_probe() };
    let assets = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("examples/assets");
    let teapot = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/models/teapot.obj");
    let mesh = if teapot.exists() {
        teapot
    } else {
        assets.join("spot.obj")
    };
    let gpu = Gpu::new().expect("a GPU adapter");
    if !gpu.timestamps {
        eprintln!("this adapter has no timestamp queries: nothing to compare");
        return;
    }
    let bake = std::env::temp_dir().join(format!("leansss-blur-{}", std::process::id()));
    std::fs::create_dir_all(&bake).unwrap();
    let scene = leansss::scene_from_normal_map(
        &gpu,
        &mesh,
        &assets.join("water_normals.png"),
        &assets.join("Marble006_1K-JPG_Color.jpg"),
        &bake,
    )
    .unwrap();
    let (w, h) = (1024u32, 768u32);
    let sss = 31.5f32;
    println!(
        "adapter: {}\n\n| sigma (px) | fragment H pass (ms) | compute H pass (ms) | faster |\n|---|---|---|---|",
        gpu.describe()
    );
    for sigma in [2.0f32, 6.0, 12.0] {
        let v = (sigma / sss) as f64;
        let profile = Profile::single(v * v);
        let mut r = Renderer::new(
            &gpu,
            w,
            h,
            Settings {
                profile,
                sss_strength: sss,
                ..Settings::default()
            },
        );
        let frag: Vec<f64> = (0..11)
            .map(|_| {
                r.render(&gpu, &scene, Mode::Lbb)
                    .unwrap()
                    .passes
                    .iter()
                    .find(|p| p.0 == "blur 1 horizontal")
                    .unwrap()
                    .1
            })
            .skip(1)
            .collect();
        let mut g = Renderer::new(
            &gpu,
            w,
            h,
            Settings {
                profile: Profile::identity(),
                ..Settings::default()
            },
        );
        g.render(&gpu, &scene, Mode::Lbb).unwrap();
        let [pos, lean, diffuse] = g.gbuffer(&gpu).unwrap();
        // The taps the fragment pass uses for this blur (lean_core::screen::BlurTaps).
        let taps = lean_core::screen::BlurTaps::new(sigma, 3);
        let params = BlurParams {
            weights: [0.0; 4],
            direction: [1.0, 0.0],
            sigma_px: taps.weight_sigma_px,
            step_px: taps.step_px,
            sensitivity: 10.0,
            half_taps: taps.half_taps,
            accumulate: 0,
            // The thesis's kernel in pixels: the uniform's taps, no camera needed.
            rays: [0.0; 4],
            kernel: lean_shaders::uniforms::KERNEL_SCREEN,
            blur_sigma_px: 0.0,
            focus: 0.0,
            _pad: [0; 2],
        };
        let comp: Vec<f64> = (0..11)
            .map(|_| {
                lean_runtime::compute_blur::blur_pass(&gpu, w, h, [&lean, &diffuse, &pos], params).2
            })
            .skip(1)
            .collect();
        let (f, c) = (median(frag), median(comp));
        println!(
            "| {sigma} | {f:.3} | {c:.3} | {} |",
            if f <= c { "fragment" } else { "compute" }
        );
    }
}
