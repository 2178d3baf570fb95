//! Materials from bakes of every layout: the moments rebuilt as the CPU twins give them, block-compressed bakes, errors with their codes.

use glam::{DMat3, DVec2, DVec3, Mat4, Vec3};
use lean_core::profile::Profile;
use lean_core::storage::StorageFormat;
use lean_runtime::gpu::Gpu;
use lean_runtime::material::Material;
use lean_runtime::renderer::{Mode, Renderer, Settings};

use crate::common::*;
use crate::scenes::{constant_lean, flat_color, quad, scene};
use crate::support::gpu;

#[test]
fn a_missing_or_mismatched_sidecar_is_a_clear_error_with_its_code() {
    let Some(gpu) = gpu() else { return };
    let dir = tempfile::tempdir().unwrap();
    let normal = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/assets/water_normals.png"
    );
    let color = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/assets/Marble006_1K-JPG_Color.jpg"
    );
    let out = leanbake::bake::Outputs::pair(dir.path().join("a.dds"), dir.path().join("b.dds"));
    leanbake::bake::bake_file(normal.as_ref(), &out, &Default::default())
        .map_err(|f| f.error)
        .unwrap();
    assert!(Material::load(&gpu, out.first(), color.as_ref()).is_ok());
    // Mismatch: the sidecar claims another size.
    // Resealed, as a tool that rewrites sidecars would: the loader's own size check is what
    // is tested, not the seal.
    let side = out.sidecar();
    let mut fields: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&side).unwrap()).unwrap();
    fields["width"] = 256.into();
    fields.as_object_mut().unwrap().remove("seal");
    fields["seal"] = lean_format::sidecar::seal(&fields).into();
    std::fs::write(&side, serde_json::to_vec_pretty(&fields).unwrap()).unwrap();
    // The bake's own codes come through (docs/VALIDATION.md: a texture that does not match
    // its sidecar is `torn`, no readable sidecar is `bad-sidecar`), with the file named.
    let e = Material::load(&gpu, out.first(), color.as_ref())
        .err()
        .expect("mismatch is an error");
    assert_eq!(e.code(), "torn", "{e}");
    let message = e.to_string();
    assert!(
        message.contains("a.dds") && message.contains("does not match"),
        "{message}"
    );
    std::fs::remove_file(&side).unwrap();
    let e = Material::load(&gpu, out.first(), color.as_ref())
        .err()
        .expect("missing is an error");
    assert_eq!(e.code(), "bad-sidecar", "{e}");
    assert!(e.to_string().contains("a.dds.json"), "{e}");
}

/// Write a 4x4 16-bit PNG normal map of one normal everywhere (Y flipped for a DirectX map).
fn constant_map(path: &std::path::Path, n: Vec3, y_down: bool) {
    let y = if y_down { -n.y } else { n.y };
    let code = |v: f32| ((0.5 * v + 0.5) * 65535.0).round() as u16;
    image::ImageBuffer::<image::Rgb<u16>, _>::from_pixel(
        4,
        4,
        image::Rgb([code(n.x), code(y), code(n.z)]),
    )
    .save(path)
    .unwrap();
}

/// Bake `input` with `opts` into `dir`, one DDS file a texture (`<name>.<role>.dds`, the
/// baker's batch naming).
fn bake_dds(
    input: &std::path::Path,
    dir: &std::path::Path,
    name: &str,
    opts: &leanbake::bake::BakeOptions,
) -> leanbake::bake::Outputs {
    let out = leanbake::bake::Outputs::in_dir(
        dir,
        std::path::Path::new(name),
        lean_format::Container::Dds,
        opts.roles(),
    );
    leanbake::bake::bake_file(input, &out, opts)
        .map_err(|f| f.error)
        .unwrap();
    out
}

/// The view-plane G-buffer of `material` on the tilted quad of the projection test.
fn gbuffer_of(gpu: &Gpu, material: Material, settings: Settings) -> [Vec<[f32; 4]>; 3] {
    let model = Mat4::from_translation(Vec3::new(0.0, 0.0, -3.0)) * Mat4::from_rotation_y(0.6);
    let mut s = scene(
        gpu,
        quad(),
        &constant_lean([0.0, 0.0], [0.0; 3]),
        &flat_color([200, 200, 200, 255]),
        model,
    );
    s.material = material;
    let mut r = Renderer::new(gpu, 64, 48, settings);
    r.render(gpu, &s, Mode::Lbb).unwrap();
    r.gbuffer(gpu).unwrap()
}

#[test]
fn every_layout_rebuilds_the_moments_the_cpu_twins_give() {
    use lean_core::layout::Layout;
    use lean_core::storage::TextureFormat;
    use leanbake::bake::{BakeOptions, RoughnessBase};
    let Some(gpu) = gpu() else { return };
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let color = d.join("color.png");
    flat_color([200, 200, 200, 255]).save(&color).unwrap();
    // One tilted normal everywhere: every level's footprint is that normal, so each layout's
    // stored lobe is known in closed form (CLEAN: the baked base power's variance; the
    // roughness layout: r^4 / 2 of its base roughness).
    let normal = Vec3::new(0.3, -0.2, 1.0).normalize();
    let slope = DVec2::new(
        normal.x as f64 / normal.z as f64,
        normal.y as f64 / normal.z as f64,
    );
    let orm = d.join("orm.png");
    image::RgbImage::from_pixel(4, 4, image::Rgb([255, 153, 0]))
        .save(&orm)
        .unwrap();
    let r_orm: f64 = 153.0 / 255.0;
    let settings = Settings {
        profile: Profile::identity(),
        ..Settings::default()
    };
    let renderer_base = 1.0 / (settings.specular_power as f64 + 2.0);
    let plain = |f: StorageFormat| TextureFormat::Plain(f);
    // (name, layout, format, base, --base-power, y-down, expected per-axis variance and base
    // the renderer adds, slope tolerance)
    type Case = (
        &'static str,
        Layout,
        TextureFormat,
        Option<RoughnessBase>,
        Option<f64>,
        bool,
        (f64, f64),
        f64,
    );
    let cases: Vec<Case> = vec![
        (
            "lean",
            Layout::Lean,
            plain(StorageFormat::Rgba16F),
            None,
            None,
            false,
            (0.0, renderer_base),
            2e-3,
        ),
        (
            "clean",
            Layout::Clean,
            plain(StorageFormat::Rgba16F),
            None,
            Some(50.0),
            false,
            (1.0 / 50.0, 0.0),
            2e-3,
        ),
        // BC6H: the offsets come off on load (a constant map's blocks are constant, so
        // within a few half-float steps).
        (
            "clean_bc",
            Layout::Clean,
            TextureFormat::Bc,
            None,
            Some(50.0),
            false,
            (1.0 / 50.0, 0.0),
            5e-3,
        ),
        (
            "clean32",
            Layout::Clean,
            plain(StorageFormat::Rgba32F),
            None,
            None,
            false,
            (0.0, renderer_base),
            2e-3,
        ),
        (
            "rough16f",
            Layout::Roughness,
            plain(StorageFormat::Rgba16F),
            Some(RoughnessBase::Constant(0.5)),
            None,
            false,
            (0.5f64.powi(4) / 2.0, 0.0),
            4e-3,
        ),
        (
            "rough8dx",
            Layout::Roughness,
            plain(StorageFormat::Rgba8Unorm),
            Some(RoughnessBase::Constant(0.4)),
            None,
            true,
            (0.4f64.powi(4) / 2.0, 0.0),
            2e-2,
        ),
        (
            "rough_orm",
            Layout::Roughness,
            plain(StorageFormat::Rgba32F),
            Some(RoughnessBase::Orm(orm.clone())),
            None,
            false,
            (r_orm.powi(4) / 2.0, 0.0),
            2e-3,
        ),
        (
            "rough_bc",
            Layout::Roughness,
            TextureFormat::Bc,
            Some(RoughnessBase::Constant(0.6)),
            None,
            false,
            (0.6f64.powi(4) / 2.0, 0.0),
            2e-2,
        ),
    ];
    let rot = DMat3::from_rotation_y(0.6);
    let frame = DMat3::from_cols(rot * DVec3::X, rot * DVec3::Y, rot * DVec3::Z);
    for (name, layout, format, base, base_power, y_down, (variance, base_added), tol) in cases {
        let input = d.join(format!("{name}.png"));
        constant_map(&input, normal, y_down);
        let opts = BakeOptions {
            layout,
            format,
            roughness: base,
            base_power,
            decode: lean_core::normal::DecodeOptions {
                y: if y_down {
                    lean_core::normal::YConvention::YDown
                } else {
                    lean_core::normal::YConvention::YUp
                },
                ..Default::default()
            },
            ..BakeOptions::default()
        };
        let out = bake_dds(&input, d, name, &opts);
        let material = Material::load(&gpu, out.first(), &color).unwrap();
        assert_eq!(material.layout, layout, "{name}");
        let gbuffer = gbuffer_of(&gpu, material, settings.clone());
        let want = view_plane_moments(&frame, slope, [variance, variance, 0.0], base_added);
        assert_gbuffer_is(&gbuffer, want, tol, name);
    }
}

/// Block-compressed bakes sampled as they are (what an engine does: the adapter's own BC
/// decoder, BC5's Z and BC6H's offsets undone in the shader after filtering) against the
/// same files decoded on the CPU (lean-core's decoders, undone per texel): the G-buffer's
/// view-plane moments agree, on a map whose normals vary across every block, for BC5 + BC4,
/// BC5 + a BC7 ORM texture and the CLEAN texture in BC6H.
#[test]
fn block_compressed_bakes_sampled_as_they_are_match_their_cpu_decoding() {
    use lean_core::layout::Layout;
    use lean_core::storage::TextureFormat;
    use lean_runtime::material::BlockUpload;
    use leanbake::bake::{BakeOptions, RoughnessBase};
    let Some(gpu) = gpu() else { return };
    if !gpu.block_compression {
        crate::support::skip(&format!("{} samples no BC textures", gpu.info.name));
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let color = d.join("color.png");
    flat_color([200, 200, 200, 255]).save(&color).unwrap();
    let input = d.join("waves.png");
    image::ImageBuffer::<image::Rgb<u16>, _>::from_fn(32, 32, |x, y| {
        let (u, v) = (x as f32 / 32.0, y as f32 / 32.0);
        let n = Vec3::new(
            0.4 * (std::f32::consts::TAU * 2.0 * u).sin(),
            0.3 * (std::f32::consts::TAU * 3.0 * v).cos(),
            1.0,
        )
        .normalize();
        image::Rgb(
            n.to_array()
                .map(|c| ((0.5 * c + 0.5) * 65535.0).round() as u16),
        )
    })
    .save(&input)
    .unwrap();
    let orm = d.join("orm.png");
    image::RgbImage::from_fn(32, 32, |x, _| image::Rgb([255, (80 + 4 * x) as u8, 0]))
        .save(&orm)
        .unwrap();
    let settings = Settings {
        profile: Profile::identity(),
        ..Settings::default()
    };
    let cases = [
        (
            "bc5_bc4",
            Layout::Roughness,
            Some(RoughnessBase::Constant(0.4)),
        ),
        ("bc5_bc7", Layout::Roughness, Some(RoughnessBase::Orm(orm))),
        ("bc6h", Layout::Clean, None),
    ];
    for (name, layout, base) in cases {
        let opts = BakeOptions {
            layout,
            format: TextureFormat::Bc,
            roughness: base,
            ..BakeOptions::default()
        };
        let out = bake_dds(&input, d, name, &opts);
        let native = Material::load_with(&gpu, out.first(), &color, BlockUpload::Native).unwrap();
        assert_ne!(
            native.blocks,
            Default::default(),
            "{name}: sampled as blocks"
        );
        let decoded = Material::load_with(&gpu, out.first(), &color, BlockUpload::Decoded).unwrap();
        let [pos, a, _] = gbuffer_of(&gpu, native, settings.clone());
        let [_, b, _] = gbuffer_of(&gpu, decoded, settings.clone());
        let (mut worst, mut sum, mut n) = (0.0f32, 0.0f32, 0);
        for i in (0..pos.len()).filter(|&i| pos[i][3] >= 0.5) {
            for c in 0..4 {
                let e = (a[i][c] - b[i][c]).abs() / (1.0 + b[i][c].abs());
                (worst, sum, n) = (worst.max(e), sum + e, n + 1);
            }
        }
        let mean = sum / n as f32;
        eprintln!("{name}: relative difference mean {mean:.2e}, largest {worst:.2e}");
        // BC6H decodes to the same half floats either way. BC4/BC5/BC7 decoders may differ by
        // a code of their 8-bit palette (lavapipe's is integer), and the shader rebuilds
        // BC5's Z after filtering where the CPU path rebuilt it per texel: measured 3.2e-2 at
        // the quad's grazing far edge, 2.5e-3 on average.
        let (mean_tol, worst_tol) = if name == "bc6h" {
            (1e-6, 1e-3)
        } else {
            (5e-3, 5e-2)
        };
        assert!(
            mean < mean_tol && worst < worst_tol,
            "{name}: {mean} {worst}"
        );
    }
}
