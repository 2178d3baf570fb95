//! # leansss
//!
//! LEAN mapping with screen-space subsurface scattering: this facade re-exports the parts
//! and joins the baker to the runtime.
//!
//! * [`core`]: the math (decode, moments, MIP chains, storage, evaluation, validation, profiles).
//! * [`format`](mod@format): the files (DDS and EXR textures, the sidecar, bake ids, pair verification).
//! * [`bake`]: the offline baker's library (pipeline, crash-safe output, watch mode).
//! * [`shaders`]: the WGSL shader pack with validation and export.
//! * [`runtime`]: the wgpu runtime that renders the thesis scene.
//! * [`truth`]: every filtering method's image against the supersampled reference.
//! * [`subsurface`]: the screen-space scattering against a surface-space reference.
//! * [`procedural`]: the generated test assets (a grooved normal map, a torus).

use std::path::Path;

pub use lean_core as core;
pub use lean_format as format;
pub use lean_runtime as runtime;
pub use lean_shaders as shaders;
pub use leanbake as bake;

pub mod procedural;
pub mod subsurface;
pub mod truth;

/// Bake `normal` with the default options to `lean1.dds` and `lean2.dds` in `bake_dir`, then
/// load it with the mesh and the colour map as a framed scene
/// ([`runtime::scene::Scene::from_files`]).
pub fn scene_from_normal_map(
    gpu: &runtime::gpu::Gpu,
    mesh: &Path,
    normal: &Path,
    color: &Path,
    bake_dir: &Path,
) -> runtime::Result<runtime::scene::Scene> {
    scene_from_bake(gpu, mesh, normal, color, bake_dir, &Default::default())
}

/// [`scene_from_normal_map`] with any bake options (a layout among them): the textures are
/// `<role>.dds` in `bake_dir` (`lean1.dds`, `clean.dds`, `normal.dds`, ...).
pub fn scene_from_bake(
    gpu: &runtime::gpu::Gpu,
    mesh: &Path,
    normal: &Path,
    color: &Path,
    bake_dir: &Path,
    opts: &bake::bake::BakeOptions,
) -> runtime::Result<runtime::scene::Scene> {
    let material = material_from_bake(gpu, normal, color, bake_dir, opts)?;
    let mesh = runtime::mesh::Mesh::load_obj(mesh)?;
    Ok(runtime::scene::Scene::framing(gpu, mesh, material))
}

/// Bake `normal` with `opts` into `bake_dir` (`<role>.dds`) and load the bake with the colour
/// map as a material.
pub fn material_from_bake(
    gpu: &runtime::gpu::Gpu,
    normal: &Path,
    color: &Path,
    bake_dir: &Path,
    opts: &bake::bake::BakeOptions,
) -> runtime::Result<runtime::material::Material> {
    let files = opts
        .roles()
        .iter()
        .map(|role| bake_dir.join(format!("{role}.dds")))
        .collect();
    let out = bake::bake::Outputs::new(files);
    bake::bake::bake_file(normal, &out, opts).map_err(|f| runtime::Error::Bake(f.error))?;
    runtime::material::Material::load(gpu, out.first(), color)
}

/// The level-0 normals of `normal` exactly as a bake with `opts` decodes them (Y convention,
/// height conversion, sRGB repair), before any filtering, uploaded for
/// [`runtime::renderer::Renderer::render_reference`].
pub fn reference_level0(
    gpu: &runtime::gpu::Gpu,
    normal: &Path,
    opts: &bake::bake::BakeOptions,
) -> runtime::Result<runtime::reference::LevelZero> {
    let prepared = bake::bake::prepare(normal, opts, &mut Default::default(), None)
        .map_err(|f| runtime::Error::Bake(f.error))?;
    Ok(runtime::reference::LevelZero::new(
        gpu,
        prepared.chain.normals(),
        opts.edge,
    ))
}
