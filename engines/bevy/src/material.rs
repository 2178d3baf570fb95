//! Bevy materials of leanbake's outputs, compiled (`cargo check --features material`):
//! docs/FORMATS.md's `StandardMaterial` snippet (a roughness-layout bake with an ORM base,
//! loaded as Bevy's standard material takes it) and docs/SHADERS.md's extension of it with
//! the LEAN pair ([`LeanPair`], shaded by assets/shaders/lean_material.wesl, which
//! `tests/wesl.rs` composes with Bevy's own modules and validates).

use bevy_asset::{Asset, AssetServer, Handle};
use bevy_image::Image;
use bevy_math::{Mat3, Vec4};
use bevy_pbr::{ExtendedMaterial, MaterialExtension, StandardMaterial};
use bevy_reflect::Reflect;
use bevy_render::render_resource::{AsBindGroup, ShaderType};
use bevy_shader::ShaderRef;

/// The material of a bake made by
/// `leanbake rock_n.png --layout roughness --orm rock_orm.png -o rock_n.dds rock_orm.dds`.
pub fn lean_rock(asset_server: &AssetServer) -> StandardMaterial {
    StandardMaterial {
        normal_map_texture: Some(asset_server.load("rock_n.dds")),
        // Roughness is read from G and metallic from B of this one texture.
        metallic_roughness_texture: Some(asset_server.load("rock_orm.dds")),
        // The ORM texture's R, filtered like the rest.
        occlusion_texture: Some(asset_server.load("rock_orm.dds")),
        perceptual_roughness: 1.0, // factors multiply the texture
        metallic: 1.0,
        // true only for a map baked with --y-down (DirectX convention, kept in the output)
        flip_normal_map_y: false,
        ..Default::default()
    }
}

/// The sidecar's figures and the light the extension's shader unpacks and shades with;
/// `LeanParams` in assets/shaders/lean_material.wesl, field for field.
#[derive(Clone, Copy, Debug, Default, Reflect, ShaderType)]
pub struct LeanParams {
    pub base_color: Vec4,
    /// Towards the light, world space; `w` its intensity.
    pub light: Vec4,
    /// The camera's position, world space.
    pub camera: Vec4,
    /// The camera's rotation, world to view.
    pub view_from_world: Mat3,
    /// The sidecar's `scale`.
    pub scale: f32,
    /// `1/s` of the base power, or 0 where the sidecar's `base_variance_baked` holds it.
    pub base_variance: f32,
    pub f0: f32,
    /// 1 for a unorm pair (sidecar `format` `rgba8` or `rgba16`).
    pub packed: u32,
}

/// The LEAN pair as an extension of Bevy's `StandardMaterial` (docs/SHADERS.md, "Bevy"):
/// `lean1` and `lean2` of a bake, sampled with one sampler (the sidecar's `wrap`), at the
/// bindings assets/shaders/lean_material.wesl declares.
#[derive(Asset, AsBindGroup, Reflect, Debug, Clone, Default)]
pub struct LeanPair {
    #[texture(100)]
    #[sampler(101)]
    pub lean1: Handle<Image>,
    #[texture(102)]
    pub lean2: Handle<Image>,
    #[uniform(103)]
    pub params: LeanParams,
}

impl MaterialExtension for LeanPair {
    fn fragment_shader() -> ShaderRef {
        "shaders/lean_material.wesl".into()
    }
}

/// `StandardMaterial` (its vertex stage, prepass and shadows) shaded by the LEAN pair.
pub type LeanMaterial = ExtendedMaterial<StandardMaterial, LeanPair>;

/// The material of the README bake (`leanbake water_normals.png -o lean1.dds lean2.dds`:
/// `rgba16f`, `scale` 1, no base variance baked), lit by `light`.
pub fn lean_water(
    asset_server: &AssetServer,
    light: Vec4,
    camera: Vec4,
    view_from_world: Mat3,
) -> LeanMaterial {
    LeanMaterial {
        base: StandardMaterial::default(),
        extension: LeanPair {
            lean1: asset_server.load("lean1.dds"),
            lean2: asset_server.load("lean2.dds"),
            params: LeanParams {
                base_color: Vec4::new(0.02, 0.05, 0.08, 1.0),
                light,
                camera,
                view_from_world,
                scale: 1.0,
                base_variance: 1.0 / 256.0,
                f0: 0.02,
                packed: 0,
            },
        },
    }
}
