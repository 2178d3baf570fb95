//! docs/FORMATS.md's `StandardMaterial` snippet, compiled (`cargo check --features material`):
//! a roughness-layout bake with an ORM base, loaded as Bevy's standard material takes it.

use bevy_asset::AssetServer;
use bevy_pbr::StandardMaterial;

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
