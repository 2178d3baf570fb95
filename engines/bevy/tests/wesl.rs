//! The shader pack in Bevy 0.20's shader system, which composes WESL with the `wesl` crate:
//! the pack's WESL module (`lean-shaders export --target wesl`) imported by a material
//! shader, and the `LeanPair` extension's own shader (assets/shaders/lean_material.wesl)
//! composed with Bevy's `forward_io` module from bevy_pbr's sources, both with the compile
//! options bevy_shader uses, and the results validated by naga with every check on.

use std::path::{Path, PathBuf};

use lean_shaders::reflect::{BindingKind, bindings};
use wesl::resolver::VirtualResolver;
use wesl::syntax::{ModulePath, PathOrigin};
use wesl::{CompileOptions, Feature};

/// A material shader that imports the lobe, the view-plane transform, the roughness
/// layout's GGX with its curvature term and the blur weights: the body lean-shaders' naga_oil
/// test composes, with WESL's import line.
fn material() -> String {
    format!(
        "import package::leansss::lean::{{lean_unpack, lobe_from_moments, lobe_ndf_view, \
         to_view_plane, ggx_ndf, geometric_aa_alpha2, gauss}};\n{}",
        include_str!("../../../crates/lean-shaders/tests/material.wgsl")
    )
}

/// The options bevy_shader 0.20 compiles WESL with, and the mesh's vertex attributes as
/// feature flags (every other flag off), as Bevy sets them for a mesh with UVs and tangents.
fn bevy_options() -> CompileOptions {
    let mut options = CompileOptions {
        imports: true,
        condcomp: true,
        visibility: false,
        ..Default::default()
    };
    options.features.default = Feature::Disable;
    for flag in [
        "VERTEX_POSITIONS",
        "VERTEX_NORMALS",
        "VERTEX_UVS_A",
        "VERTEX_TANGENTS",
    ] {
        options.features.flags.insert(flag.into(), true.into());
    }
    options
}

/// The pack exported as `lean-shaders export --target wesl --out <parent>` writes it, each
/// module added at the path its file has under `parent` (the package root is `root`).
fn add_the_pack(resolver: &mut VirtualResolver, root: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let files = lean_shaders::composable::export_wesl(dir.path()).unwrap();
    assert_eq!(files.len(), 1, "{files:?}");
    for file in files {
        let relative = file.strip_prefix(dir.path()).unwrap().with_extension("");
        let mut components: Vec<String> = root.iter().map(|c| c.to_string()).collect();
        components.extend(relative.iter().map(|c| c.to_string_lossy().into_owned()));
        let source = std::fs::read_to_string(&file).unwrap();
        resolver.add_module(
            ModulePath::new(PathOrigin::Absolute, components),
            source.into(),
        );
    }
}

fn compile(resolver: &VirtualResolver, main: &str) -> String {
    let main: ModulePath = main.parse().unwrap();
    match wesl::compile(&main, &bevy_options(), resolver) {
        Ok(result) => result.syntax.to_string(),
        Err(e) => panic!("{main}: {}", e.diagnostic().render_plain()),
    }
}

#[test]
fn a_material_shader_imports_the_pack_as_a_wesl_module() {
    let mut resolver = VirtualResolver::new();
    add_the_pack(&mut resolver, &[]);
    resolver.add_module("package::material".parse().unwrap(), material().into());
    let wgsl = compile(&resolver, "package::material");
    let v = lean_shaders::validate_source("material", &wgsl).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(v.module.entry_points.len(), 1);
    // Only what the entry point uses comes along, and each import once.
    let functions: Vec<&str> = v
        .module
        .functions
        .iter()
        .filter_map(|(_, f)| f.name.as_deref())
        .collect();
    for imported in [
        "lean_unpack",
        "to_view_plane",
        "lobe_ndf_view",
        "ggx_ndf",
        "gauss",
    ] {
        let found = functions.iter().filter(|f| f.contains(imported)).count();
        assert_eq!(found, 1, "{imported} in {functions:?}");
    }
}

/// bevy_pbr's source folder, from cargo's own resolution of this crate's dependencies.
fn bevy_pbr_src() -> PathBuf {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR")).join("Cargo.toml");
    let out = std::process::Command::new(cargo)
        .args([
            "metadata",
            "--format-version",
            "1",
            "--all-features",
            "--manifest-path",
        ])
        .arg(&manifest)
        .output()
        .expect("run cargo metadata");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let meta: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let pbr = meta["packages"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == "bevy_pbr" && p["version"].as_str().unwrap().starts_with("0.20."))
        .expect("bevy_pbr 0.20 among the dependencies (feature `material`)");
    Path::new(pbr["manifest_path"].as_str().unwrap())
        .parent()
        .unwrap()
        .join("src")
}

#[test]
fn the_bevy_extension_s_shader_composes_with_bevy_s_own_modules() {
    let mut resolver = VirtualResolver::new();
    // As Bevy's asset server registers them: the user's assets under `package::`, bevy_pbr's
    // embedded modules under `bevy_pbr::`, the shader defs as the `constants` package.
    add_the_pack(&mut resolver, &["shaders"]);
    let shader = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/shaders/lean_material.wesl");
    resolver.add_module(
        "package::shaders::lean_material".parse().unwrap(),
        std::fs::read_to_string(shader).unwrap().into(),
    );
    let forward_io = bevy_pbr_src().join("render/forward_io.wesl");
    resolver.add_module(
        "bevy_pbr::render::forward_io".parse().unwrap(),
        std::fs::read_to_string(&forward_io)
            .unwrap_or_else(|e| panic!("{}: {e}", forward_io.display()))
            .into(),
    );
    // bevy_pbr's MATERIAL_BIND_GROUP_INDEX.
    resolver.add_module(
        ModulePath::new(PathOrigin::Package("constants".into()), vec![]),
        "const MATERIAL_BIND_GROUP = 3;\n".into(),
    );
    let wgsl = compile(&resolver, "package::shaders::lean_material");
    let v = lean_shaders::validate_source("lean_material", &wgsl).unwrap_or_else(|e| panic!("{e}"));
    let found: Vec<(u32, u32, BindingKind)> = bindings(&v.module)
        .into_iter()
        .map(|b| (b.group, b.binding, b.kind))
        .collect();
    // The bindings `LeanPair`'s AsBindGroup derive declares: #[texture(100)] #[sampler(101)]
    // lean1, #[texture(102)] lean2, #[uniform(103)] params.
    assert_eq!(
        found,
        [
            (3, 100, BindingKind::Texture),
            (3, 101, BindingKind::Sampler),
            (3, 102, BindingKind::Texture),
            (3, 103, BindingKind::Uniform("LeanParams".into())),
        ]
    );
}
