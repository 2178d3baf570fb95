//! The normal filters (naive, Toksvig, LEAN) as defined, and how they part with the footprint and the LOD bias.

use glam::{DMat3, DVec2, DVec3, Mat4, Vec3};
use lean_core::mip::EdgeMode;
use lean_core::profile::Profile;
use lean_core::storage::{PackedChain, StorageFormat};
use lean_runtime::renderer::{Mode, Renderer, Settings};

use crate::common::*;
use crate::scenes::{constant_lean, flat_color, quad, scene};
use crate::support::gpu;

/// The filters LEAN is compared with, against their definitions: a constant texel whose mean
/// normal is shortened to 0.9 and whose moments hold a covariance. Naive MIP mapping keeps
/// the normal's direction and drops the covariance; Toksvig replaces it by (1 - 0.9) / 0.9
/// isotropic; LEAN keeps the moments.
#[test]
fn naive_and_toksvig_filters_shade_the_mean_normal_as_defined() {
    use lean_runtime::renderer::NormalFilter;
    let Some(gpu) = gpu() else { return };
    let (b, cov) = ([0.2f32, -0.1], [0.03f32, 0.01, 0.005]);
    let mut lean = constant_lean(b, cov);
    let len = 0.9f32;
    for level in &mut lean.levels {
        for texel in level.lean1.chunks_exact_mut(16) {
            for c in 0..3 {
                let v = f32::from_le_bytes(texel[4 * c..4 * c + 4].try_into().unwrap());
                texel[4 * c..4 * c + 4].copy_from_slice(&(v * len).to_le_bytes());
            }
        }
    }
    let angle = 0.4f32;
    let model = Mat4::from_translation(Vec3::new(0.0, 0.0, -3.0)) * Mat4::from_rotation_y(angle);
    let rot = DMat3::from_rotation_y(angle as f64);
    let frame = DMat3::from_cols(rot * DVec3::X, rot * DVec3::Y, rot * DVec3::Z);
    let bd = DVec2::new(b[0] as f64, b[1] as f64);
    let toksvig = (1.0 - len as f64) / len as f64;
    for (filter, want_cov) in [
        (
            NormalFilter::Lean,
            [cov[0] as f64, cov[1] as f64, cov[2] as f64],
        ),
        (NormalFilter::Naive, [0.0; 3]),
        (NormalFilter::Toksvig, [toksvig, toksvig, 0.0]),
    ] {
        let s = scene(
            &gpu,
            quad(),
            &lean,
            &flat_color([200, 200, 200, 255]),
            model,
        );
        let settings = Settings {
            profile: Profile::identity(),
            normal_filter: filter,
            ..Settings::default()
        };
        let base = 1.0 / (settings.specular_power as f64 + 2.0);
        let mut r = Renderer::new(&gpu, 64, 48, settings);
        r.render(&gpu, &s, Mode::Lbb).unwrap();
        let want = view_plane_moments(&frame, bd, want_cov, base);
        assert_gbuffer_is(
            &r.gbuffer(&gpu).unwrap(),
            want,
            2e-3,
            &format!("{filter:?}"),
        );
    }
}

/// A 64x64 map's chain, packed to rgba32f. Slopes `amp sin` across with
/// `period` texels (a period of 2 alternates `+amp`, `-amp`).
fn striped_chain(period: f32, amp: f32) -> PackedChain {
    use lean_core::mip::{LeanChain, Precision};
    use lean_core::storage::PackOptions;
    let k = std::f32::consts::TAU / period;
    let map = lean_core::normal::NormalMap::from_fn(64, 64, |x, _| {
        let s = if period == 2.0 {
            if x % 2 == 0 { amp } else { -amp }
        } else {
            amp * (k * (x as f32 + 0.5)).sin()
        };
        Vec3::new(-s, 0.0, 1.0).normalize()
    });
    let chain = LeanChain::from_normals(map, EdgeMode::Wrap, Precision::F64);
    StorageFormat::Rgba32F
        .pack_chain(
            &chain,
            &PackOptions {
                scale: None,
                base_variance: 0.0,
            },
        )
        .unwrap()
}

/// Mean and largest absolute difference, in 8-bit codes, over the pixels both images cover.
fn code_difference(a: &image::RgbaImage, b: &image::RgbaImage, background: [u8; 3]) -> (f64, u8) {
    let (mut sum, mut n, mut max) = (0u64, 0u64, 0u8);
    for (p, q) in a.pixels().zip(b.pixels()) {
        if p.0[..3] == background || q.0[..3] == background {
            continue;
        }
        for c in 0..3 {
            let d = p[c].abs_diff(q[c]);
            sum += d as u64;
            n += 1;
            max = max.max(d);
        }
    }
    assert!(n > 300, "{n} channels covered");
    (sum as f64 / n as f64, max)
}

/// Where a pixel spans less than a texel of a smooth map, naive MIP mapping, Toksvig and
/// LEAN give one image (no level past 0 is read, and bilinear blending adds no variance
/// worth a code); where it spans many texels of alternating slopes, they part: naive
/// shades the flat mean with the sharp base lobe, LEAN the slopes' spread, Toksvig in
/// between. The reference's "methods agree at magnification" premise, and the filters doing
/// something at all.
#[test]
fn the_filters_agree_under_a_texel_and_part_over_many() {
    use lean_runtime::renderer::NormalFilter;
    let Some(gpu) = gpu() else { return };
    let background = [0.02f64, 0.02, 0.025];
    let bg8 = background.map(|c| (lean_core::srgb::from_linear(c) * 255.0).round() as u8);
    let render = |lean: &PackedChain, size: (u32, u32), filter: NormalFilter| {
        let s = scene(
            &gpu,
            quad(),
            lean,
            &flat_color([90, 90, 90, 255]),
            turned(0.3, 1.0),
        );
        let settings = Settings {
            profile: Profile::identity(),
            normal_filter: filter,
            ..Settings::default()
        };
        let mut r = Renderer::new(&gpu, size.0, size.1, settings);
        r.render(&gpu, &s, Mode::Lbb).unwrap().image
    };
    // 64 texels over about 190 pixels: a third of a texel a pixel.
    let smooth = striped_chain(32.0, 0.25);
    let lean = render(&smooth, (256, 192), NormalFilter::Lean);
    for filter in [NormalFilter::Naive, NormalFilter::Toksvig] {
        let (mean, max) = code_difference(&render(&smooth, (256, 192), filter), &lean, bg8);
        assert!(
            mean < 0.3 && max <= 3,
            "{filter:?} under a texel: mean {mean}, max {max}"
        );
    }
    // 64 texels over about 24 pixels: the pixels read level 1 and 2, whose mean normal is flat.
    let stripes = striped_chain(2.0, 0.4);
    let lean = render(&stripes, (32, 24), NormalFilter::Lean);
    let naive = code_difference(&render(&stripes, (32, 24), NormalFilter::Naive), &lean, bg8);
    let toksvig = code_difference(
        &render(&stripes, (32, 24), NormalFilter::Toksvig),
        &lean,
        bg8,
    );
    eprintln!("over many texels: naive {naive:?}, toksvig {toksvig:?} from LEAN");
    assert!(naive.0 > 3.0, "naive and LEAN should differ: {naive:?}");
    assert!(
        toksvig.0 < naive.0,
        "Toksvig sits between: {toksvig:?} vs {naive:?}"
    );
}

/// The LOD bias moves the fetch to another MIP level: period-2 stripes seen at about 2.7
/// texels a pixel read levels whose mean normal is flat; a bias of -4 reads level 0, whose
/// normals are tilted, so the naive filter's image changes, and a bias of 0 is the default.
#[test]
fn a_negative_lod_bias_reads_the_finer_levels() {
    use lean_runtime::renderer::NormalFilter;
    let Some(gpu) = gpu() else { return };
    let bg8 =
        [0.02f64, 0.02, 0.025].map(|c| (lean_core::srgb::from_linear(c) * 255.0).round() as u8);
    let stripes = striped_chain(2.0, 0.4);
    let render_chain = |chain: &PackedChain, settings: Settings| {
        let s = scene(
            &gpu,
            quad(),
            chain,
            &flat_color([90, 90, 90, 255]),
            turned(0.3, 1.0),
        );
        let mut r = Renderer::new(&gpu, 32, 24, settings);
        r.render(&gpu, &s, Mode::Lbb).unwrap().image
    };
    let render = |settings: Settings| render_chain(&stripes, settings);
    let naive = Settings {
        profile: Profile::identity(),
        normal_filter: NormalFilter::Naive,
        ..Settings::default()
    };
    let biased = |lod_bias: f32| {
        render(Settings {
            lod_bias,
            ..naive.clone()
        })
    };
    let default = render(naive.clone());
    let unbiased = biased(0.0);
    assert_eq!(code_difference(&default, &unbiased, bg8).1, 0);
    let finer = code_difference(&biased(-4.0), &unbiased, bg8);
    eprintln!("bias -4 against 0: {finer:?}");
    assert!(finer.0 > 3.0, "a -4 bias should read level 0: {finer:?}");
    // A bias past the chain reads level 0 alone: the image of the chain cut to level 0.
    let mut level0 = stripes.clone();
    level0.levels.truncate(1);
    let cut = render_chain(&level0, naive.clone());
    let (_, max) = code_difference(&biased(-16.0), &cut, bg8);
    assert_eq!(max, 0, "a -16 bias differs from the chain cut to level 0");
}

/// Period-2 stripes (`+a`, `-a` alternating): the box chain's texels hold slope variance
/// `a^2` from level 1 on, but the surface the reference samples, the slopes bilinearly
/// interpolated, is a triangle wave between them. At about 3 texels a pixel the exact bound
/// (a fine grid of level-0 taps, each the interpolated mean slope) finds that surface's
/// variance over its footprint, `a^2 / 3` (uniform over `[-a, a]`), where the thesis's
/// trilinear fetch finds the texels' `a^2`. At 1.4 texels a pixel, where the default fetch is
/// all level 0, its 2 x 2 grid and the smooth term find what sampling the interpolated
/// surface over the pixel's box does, averaged over the pixels' phases.
#[test]
fn the_level0_grid_sees_the_interpolated_surface_not_the_chains_texels() {
    use lean_runtime::renderer::PixelTerms;
    let Some(gpu) = gpu() else { return };
    let a = 0.4f64;
    let stripes = striped_chain(2.0, a as f32);
    let s = scene(
        &gpu,
        quad(),
        &stripes,
        &flat_color([90, 90, 90, 255]),
        turned(0.0, 1.0),
    );
    let variance = |pixel: PixelTerms, size: (u32, u32)| {
        let settings = Settings {
            profile: Profile::identity(),
            pixel,
            ..Settings::default()
        };
        let base = 1.0 / (settings.specular_power as f64 + 2.0);
        let mut r = Renderer::new(&gpu, size.0, size.1, settings);
        r.render(&gpu, &s, Mode::Lbb).unwrap();
        let [pos, lean, _] = r.gbuffer(&gpu).unwrap();
        let (mut sum, mut n) = (0.0, 0);
        for (p, l) in pos.iter().zip(&lean) {
            if p[3] >= 0.5 {
                // The stripes' slope is along the quad's x, the view's x: M.xx - mu.x^2.
                sum += l[2] as f64 - (l[0] as f64).powi(2) - base;
                n += 1;
            }
        }
        assert!(n > 300, "{n} pixels covered");
        sum / n as f64
    };
    // The quad (2 units, 64 texels, facing the camera 2.5 away) over `h` rows.
    let texels_per_pixel = |h: u32| 32.0 * 2.0 * (s.fov_y as f64 / 2.0).tan() * 2.5 / h as f64;
    let (interpolated, texels) = (a * a / 3.0, a * a);
    let exact = variance(PixelTerms::exact(16), (32, 24));
    let thesis = variance(PixelTerms::THESIS, (32, 24));
    eprintln!(
        "{:.2} texels a pixel: exact {exact:.4}, thesis {thesis:.4}; interpolated {interpolated:.4}, texels {texels:.4}",
        texels_per_pixel(24)
    );
    assert!(
        (exact / interpolated - 1.0).abs() < 0.08,
        "exact {exact} vs {interpolated}"
    );
    assert!(
        thesis > 0.6 * texels,
        "thesis {thesis} vs the texels' {texels}"
    );

    // The triangle wave's variance over a box of p texels, averaged over its phase.
    let p = texels_per_pixel(54);
    let wave = |x: f64| {
        let t = (x - 0.5).rem_euclid(2.0);
        a * (1.0 - 2.0 * t.min(2.0 - t))
    };
    let (phases, m) = (400, 400);
    let mut want = 0.0;
    for k in 0..phases {
        let c = 2.0 * k as f64 / phases as f64;
        let v: Vec<f64> = (0..m)
            .map(|i| wave(c + p * ((i as f64 + 0.5) / m as f64 - 0.5)))
            .collect();
        let mean = v.iter().sum::<f64>() / m as f64;
        want += v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / m as f64 / phases as f64;
    }
    let default = variance(PixelTerms::default(), (72, 54));
    eprintln!(
        "{p:.2} texels a pixel: default {default:.4}, the box over the interpolated surface {want:.4}"
    );
    assert!(
        (default / want - 1.0).abs() < 0.15,
        "default {default} vs {want}"
    );
}
