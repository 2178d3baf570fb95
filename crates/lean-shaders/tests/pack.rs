//! Every module parses and validates with naga, has its entry points, matches the Rust
//! uniform mirrors byte for byte, and exports to code that the reference tools accept.

use std::mem::{offset_of, size_of};
use std::path::Path;
use std::process::Command;

use lean_shaders::export::{self, Target};
use lean_shaders::reflect::{self, BindingKind};
use lean_shaders::{Pass, uniforms, validate, validate_source};
use naga::ShaderStage;

fn entry_points(pass: Pass) -> Vec<(&'static str, ShaderStage)> {
    use ShaderStage::*;
    match pass {
        Pass::Projection => vec![("vs_main", Vertex), ("fs_main", Fragment)],
        Pass::Blur => vec![
            ("vs_fullscreen", Vertex),
            ("fs_blur", Fragment),
            ("fs_blur_accumulate", Fragment),
        ],
        Pass::BlurCompute => vec![("cs_blur", Compute)],
        Pass::Brdf => vec![("vs_fullscreen", Vertex), ("fs_brdf", Fragment)],
        Pass::Forward => vec![("vs_forward", Vertex), ("fs_forward", Fragment)],
        Pass::Jimenez => vec![
            ("vs_fullscreen", Vertex),
            ("fs_blur_color", Fragment),
            ("fs_blur_color_accumulate", Fragment),
            ("fs_blur_gbuffer", Fragment),
            ("fs_blur_gbuffer_accumulate", Fragment),
        ],
        Pass::Composite => vec![("vs_fullscreen", Vertex), ("fs_composite", Fragment)],
        Pass::Diff => vec![("vs_fullscreen", Vertex), ("fs_diff", Fragment)],
        Pass::LeanGenerate => vec![("cs_base_level", Compute), ("cs_downsample", Compute)],
        Pass::Evaluate => vec![("cs_evaluate", Compute), ("cs_evaluate_pixel", Compute)],
        Pass::Reference => vec![("vs_reference", Vertex), ("fs_reference", Fragment)],
        Pass::Accumulate => vec![("cs_accumulate", Compute)],
    }
}

#[test]
fn every_module_validates_with_all_checks_and_has_its_entry_points() {
    for pass in Pass::ALL {
        let v = validate(pass).unwrap_or_else(|e| panic!("{e}"));
        let mut want = entry_points(pass);
        let mut got: Vec<(&str, ShaderStage)> = v
            .module
            .entry_points
            .iter()
            .map(|e| (e.name.as_str(), e.stage))
            .collect();
        want.sort_by_key(|e| e.0);
        got.sort_by_key(|e| e.0);
        assert_eq!(got, want, "{}", pass.name());
    }
}

#[test]
fn a_broken_module_is_rejected() {
    // The crate's own entry point refuses what naga's parser and validator refuse: an
    // undefined field, and a type error that parses (f32 * u32) but must not validate.
    let source = Pass::Diff.source();
    assert!(validate_source("diff", &source).is_ok());
    for (from, to, says) in [
        ("params.scale", "params.missing_field", "missing_field"),
        ("* params.scale", "* params.heat", "diff"),
    ] {
        assert!(source.contains(from), "the pass still has {from}");
        let e = validate_source("diff", &source.replace(from, to))
            .err()
            .unwrap_or_else(|| panic!("{to} must not validate"));
        assert!(e.starts_with("diff: ") && e.contains(says), "{e}");
    }
    // And the type error parses: it is the validator that refuses it.
    let type_error = source.replace("* params.scale", "* params.heat");
    assert!(naga::front::wgsl::parse_str(&type_error).is_ok());
}

/// A WGSL struct name, the Rust mirror's size, and its field offsets by member name.
type RustLayout = (&'static str, usize, Vec<(&'static str, usize)>);

fn rust_layouts() -> Vec<RustLayout> {
    use uniforms::*;
    vec![
        (
            "Frame",
            size_of::<Frame>(),
            vec![
                ("view", offset_of!(Frame, view)),
                ("proj", offset_of!(Frame, proj)),
                ("light_pos_view", offset_of!(Frame, light_pos_view)),
                ("light_color", offset_of!(Frame, light_color)),
                ("ambient", offset_of!(Frame, ambient)),
                ("viewport", offset_of!(Frame, viewport)),
                ("background", offset_of!(Frame, background)),
            ],
        ),
        (
            "Object",
            size_of::<Object>(),
            vec![
                ("model_view", offset_of!(Object, model_view)),
                ("normal_view", offset_of!(Object, normal_view)),
            ],
        ),
        (
            "Material",
            size_of::<Material>(),
            vec![
                ("specular_color", offset_of!(Material, specular_color)),
                ("lean_scale", offset_of!(Material, lean_scale)),
                ("lean_unorm", offset_of!(Material, lean_unorm)),
                ("base_variance", offset_of!(Material, base_variance)),
                ("sss_mask", offset_of!(Material, sss_mask)),
                ("projection_mode", offset_of!(Material, projection_mode)),
                ("brdf_mode", offset_of!(Material, brdf_mode)),
                ("f0", offset_of!(Material, f0)),
                ("phong_power", offset_of!(Material, phong_power)),
                ("lod_bias", offset_of!(Material, lod_bias)),
                ("pixel_footprint", offset_of!(Material, pixel_footprint)),
                ("pixel_variance", offset_of!(Material, pixel_variance)),
                ("smooth_clamp", offset_of!(Material, smooth_clamp)),
                ("exact_taps", offset_of!(Material, exact_taps)),
            ],
        ),
        (
            "BlurParams",
            size_of::<BlurParams>(),
            vec![
                ("weights", offset_of!(BlurParams, weights)),
                ("rays", offset_of!(BlurParams, rays)),
                ("direction", offset_of!(BlurParams, direction)),
                ("sigma_px", offset_of!(BlurParams, sigma_px)),
                ("step_px", offset_of!(BlurParams, step_px)),
                ("sensitivity", offset_of!(BlurParams, sensitivity)),
                ("half_taps", offset_of!(BlurParams, half_taps)),
                ("accumulate", offset_of!(BlurParams, accumulate)),
                ("kernel", offset_of!(BlurParams, kernel)),
                ("blur_sigma_px", offset_of!(BlurParams, blur_sigma_px)),
                ("focus", offset_of!(BlurParams, focus)),
                ("_pad0", offset_of!(BlurParams, _pad)),
            ],
        ),
        (
            "ControlBlurParams",
            size_of::<ControlBlurParams>(),
            vec![
                ("weights", offset_of!(ControlBlurParams, weights)),
                ("rays", offset_of!(ControlBlurParams, rays)),
                ("direction", offset_of!(ControlBlurParams, direction)),
                ("width_px", offset_of!(ControlBlurParams, width_px)),
                ("correction", offset_of!(ControlBlurParams, correction)),
                ("accumulate", offset_of!(ControlBlurParams, accumulate)),
                ("kernel", offset_of!(ControlBlurParams, kernel)),
                ("focus", offset_of!(ControlBlurParams, focus)),
            ],
        ),
        (
            "DiffParams",
            size_of::<DiffParams>(),
            vec![
                ("scale", offset_of!(DiffParams, scale)),
                ("heat", offset_of!(DiffParams, heat)),
            ],
        ),
        (
            "GenerateParams",
            size_of::<GenerateParams>(),
            vec![
                ("src_size", offset_of!(GenerateParams, src_size)),
                ("dst_size", offset_of!(GenerateParams, dst_size)),
                ("y_sign", offset_of!(GenerateParams, y_sign)),
                ("z_min", offset_of!(GenerateParams, z_min)),
            ],
        ),
    ]
}

#[test]
fn rust_uniform_structs_match_the_wgsl_layouts() {
    // Every struct is declared in types.wgsl, which every module includes.
    let v = validate(Pass::Projection).unwrap();
    for (name, size, members) in rust_layouts() {
        let layout =
            reflect::struct_layout(&v.module, name).unwrap_or_else(|| panic!("{name} not in WGSL"));
        assert_eq!(layout.size as usize, size, "{name}: size");
        for (member, offset) in members {
            let wgsl = layout
                .members
                .iter()
                .find(|(m, _)| m == member)
                .unwrap_or_else(|| panic!("{name}.{member} not in WGSL"));
            assert_eq!(wgsl.1 as usize, offset, "{name}.{member}: offset");
        }
    }
}

#[test]
fn uniform_bindings_name_the_structs_they_hold() {
    let v = validate(Pass::Blur).unwrap();
    let b = reflect::bindings(&v.module);
    assert_eq!(b[0].kind, BindingKind::Uniform("BlurParams".into()));
    assert!(b[1..].iter().all(|x| x.kind == BindingKind::Texture));
    let g = validate(Pass::LeanGenerate).unwrap();
    assert!(
        reflect::bindings(&g.module)
            .iter()
            .any(|x| x.kind == BindingKind::StorageTexture)
    );
}

fn tool(name: &str) -> bool {
    let found = Command::new(name).arg("--version").output().is_ok();
    if !found {
        let required = std::env::var("CI").is_ok()
            || std::env::var("LEANSSS_REQUIRE_GPU").is_ok_and(|v| v == "1");
        assert!(
            !required,
            "{name} is required here (apt-get install glslang-tools spirv-tools)"
        );
        eprintln!("SKIPPED: {name} not installed: exported code not checked by it");
    }
    found
}

#[test]
fn every_target_exports_with_pass_names_and_glsl_spirv_pass_the_reference_validators() {
    let dir = tempfile::tempdir().unwrap();
    for target in Target::ALL {
        let out = dir.path().join(format!("{target:?}"));
        let files = export::export_all(target, &out, export::shader_model("6.0").unwrap()).unwrap();
        for pass in Pass::ALL {
            assert!(
                files.iter().any(|f| f
                    .file_name()
                    .unwrap()
                    .to_string_lossy()
                    .starts_with(pass.name())),
                "{target:?} lacks {}",
                pass.name()
            );
        }
        match target {
            Target::Glsl if tool("glslangValidator") => {
                assert_eq!(
                    files.len(),
                    Pass::ALL
                        .iter()
                        .map(|p| entry_points(*p).len())
                        .sum::<usize>()
                );
                for f in &files {
                    let out = Command::new("glslangValidator").arg(f).output().unwrap();
                    assert!(
                        out.status.success(),
                        "{}: {}",
                        f.display(),
                        String::from_utf8_lossy(&out.stdout)
                    );
                }
            }
            Target::Spirv if tool("spirv-val") => {
                for f in &files {
                    let out = Command::new("spirv-val").arg(f).output().unwrap();
                    assert!(
                        out.status.success(),
                        "{}: {}",
                        f.display(),
                        String::from_utf8_lossy(&out.stderr)
                    );
                }
            }
            Target::Hlsl => {
                // Every entry point keeps its WGSL name, and compiles with glslang's HLSL
                // front end (the HLSL compiler these machines have).
                let check = tool("glslangValidator");
                for pass in Pass::ALL {
                    let file = out.join(format!("{}.hlsl", pass.name()));
                    let text = std::fs::read_to_string(&file).unwrap();
                    for (entry, stage) in entry_points(pass) {
                        assert!(
                            text.contains(&format!(" {entry}(")),
                            "{}: no entry point named {entry}",
                            file.display()
                        );
                        if !check {
                            continue;
                        }
                        let stage = match stage {
                            ShaderStage::Vertex => "vert",
                            ShaderStage::Fragment => "frag",
                            _ => "comp",
                        };
                        let out = Command::new("glslangValidator")
                            .args(["-D", "-V", "-S", stage, "-e", entry, "-o"])
                            .arg(dir.path().join("out.spv"))
                            .arg(&file)
                            .output()
                            .unwrap();
                        assert!(
                            out.status.success(),
                            "{} {entry}: {}",
                            file.display(),
                            String::from_utf8_lossy(&out.stdout)
                        );
                    }
                }
            }
            _ => {}
        }
    }
}

#[test]
fn the_binary_exports_and_refuses_a_bad_shader_model() {
    let dir = tempfile::tempdir().unwrap();
    let bin = env!("CARGO_BIN_EXE_lean-shaders");
    let ok = Command::new(bin)
        .args([
            "export",
            "--target",
            "hlsl",
            "--shader-model",
            "6.2",
            "--out",
        ])
        .arg(dir.path())
        .status()
        .unwrap();
    assert!(ok.success());
    assert!(Path::new(&dir.path().join("brdf.hlsl")).is_file());
    let bad = Command::new(bin)
        .args([
            "export",
            "--target",
            "hlsl",
            "--shader-model",
            "9.9",
            "--out",
        ])
        .arg(dir.path())
        .status()
        .unwrap();
    assert_eq!(bad.code(), Some(2));
}

/// The module targets write the shared functions where an engine's composer looks: naga_oil's
/// file with its import path first, WESL's as `leansss/lean.wesl` (its module path is its
/// file's), both with `functions.wgsl`'s text after that.
#[test]
fn the_binary_exports_the_modules_engines_import() {
    let functions = include_str!("../../../shaders/lean/functions.wgsl");
    for (target, file, head) in [
        (
            "naga-oil",
            "leansss_lean.wgsl",
            "#define_import_path leansss::lean\n\n",
        ),
        ("wesl", "leansss/lean.wesl", ""),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let ok = Command::new(env!("CARGO_BIN_EXE_lean-shaders"))
            .args(["export", "--target", target, "--out"])
            .arg(dir.path())
            .status()
            .unwrap();
        assert!(ok.success(), "{target}");
        let written = std::fs::read_to_string(dir.path().join(file)).unwrap();
        assert_eq!(written, format!("{head}{functions}"), "{target}");
    }
}
