//! The shader pack's composable module (`lean-shaders export --target naga-oil`) composed by
//! naga_oil, the composer of engines built like Bevy before 0.20: a small material shader
//! imports the LEAN lobe, the view-plane transform, the roughness layout's GGX with its
//! curvature term and the blur weights from `leansss::lean`, and the composed module
//! validates with naga (every check on).

use naga_oil::compose::{
    ComposableModuleDescriptor, Composer, NagaModuleDescriptor, ShaderLanguage, ShaderType,
};

/// The functions the material shader (`material.wgsl`) imports.
const IMPORTED: &str = "lean_unpack, lobe_from_moments, lobe_ndf_view, to_view_plane, ggx_ndf, geometric_aa_alpha2, gauss";

/// The material shader with naga_oil's import line.
fn material() -> String {
    format!(
        "#import leansss::lean::{{{IMPORTED}}}\n{}",
        include_str!("material.wgsl")
    )
}

fn composer_with_the_pack() -> Composer {
    let dir = tempfile::tempdir().unwrap();
    let files = lean_shaders::composable::export(dir.path()).unwrap();
    assert_eq!(files.len(), 1, "{files:?}");
    // The module as an engine gets it: from the exported file.
    let source = std::fs::read_to_string(&files[0]).unwrap();
    assert!(source.starts_with("#define_import_path leansss::lean\n"));
    let mut composer = Composer::default();
    composer
        .add_composable_module(ComposableModuleDescriptor {
            source: &source,
            file_path: "leansss_lean.wgsl",
            language: ShaderLanguage::Wgsl,
            ..Default::default()
        })
        .unwrap_or_else(|e| panic!("naga_oil refuses the module: {e:?}"));
    composer
}

fn compose(composer: &mut Composer, source: &str) -> Result<naga::Module, String> {
    composer
        .make_naga_module(NagaModuleDescriptor {
            source,
            file_path: "material.wgsl",
            shader_type: ShaderType::Wgsl,
            ..Default::default()
        })
        .map_err(|e| format!("{e:?}"))
}

#[test]
fn a_material_shader_imports_the_lean_functions_and_validates() {
    let mut composer = composer_with_the_pack();
    let module = compose(&mut composer, &material()).unwrap_or_else(|e| panic!("{e}"));
    assert!(
        module.entry_points.iter().any(|e| e.name == "fragment"),
        "the material's entry point"
    );
    // The imported functions are in the composed module (under naga_oil's mangled names).
    let names: Vec<&str> = module
        .functions
        .iter()
        .filter_map(|(_, f)| f.name.as_deref())
        .collect();
    for f in [
        "lobe_ndf_view",
        "to_view_plane",
        "geometric_aa_alpha2",
        "gauss",
    ] {
        assert!(names.iter().any(|n| n.contains(f)), "{f} in {names:?}");
    }
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::default(),
    )
    .validate(&module)
    .unwrap_or_else(|e| panic!("the composed material does not validate: {e:?}"));
}

#[test]
fn an_import_the_module_does_not_have_is_refused() {
    let mut composer = composer_with_the_pack();
    let wrong = material().replace("gauss}", "gauss, no_such_function}");
    let wrong = wrong.replace("gauss(1.0, 2.0)", "gauss(1.0, 2.0) + no_such_function(1.0)");
    let e = compose(&mut composer, &wrong).expect_err("a missing import");
    assert!(e.contains("no_such_function"), "{e}");
}
