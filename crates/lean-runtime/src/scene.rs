//! A scene: one mesh with one material, a camera that frames it, and one point light.

use glam::{Mat4, Vec3};
use wgpu::util::DeviceExt;

use crate::gpu::Gpu;
use crate::material::Material;
use crate::mesh::Mesh;

/// GPU buffers of a mesh.
pub struct GpuMesh {
    pub vertices: wgpu::Buffer,
    pub indices: wgpu::Buffer,
    pub index_count: u32,
    /// Object-space bounding box (for the screen rectangle the blurs are limited to).
    pub lo: Vec3,
    pub hi: Vec3,
}

/// Everything a frame draws.
pub struct Scene {
    pub mesh: GpuMesh,
    pub material: Material,
    /// Object to world.
    pub model: Mat4,
    /// World to view.
    pub view: Mat4,
    /// Vertical field of view in radians.
    pub fov_y: f32,
    pub near: f32,
    pub far: f32,
    /// Light position in world space.
    pub light_pos: Vec3,
    pub light_color: Vec3,
    pub ambient: Vec3,
    /// Distance from the camera to the object's centre (the reference depth of the C blur).
    pub focus_depth: f32,
}

impl Scene {
    /// Frame `mesh` from the front, slightly above, with the light above and to the left of
    /// the camera (the thesis lights from (-3, 0, -10) toward the object).
    pub fn framing(gpu: &Gpu, mesh: Mesh, material: Material) -> Self {
        let (centre, radius) = mesh.bounds();
        let model =
            Mat4::from_scale(Vec3::splat(1.0 / radius.max(1e-6))) * Mat4::from_translation(-centre);
        let eye = Vec3::new(0.0, 0.6, 2.6);
        let view = Mat4::look_at_rh(eye, Vec3::ZERO, Vec3::Y);
        let light_pos = Vec3::new(-2.0, 2.5, 3.0);
        Self {
            mesh: upload_mesh(gpu, &mesh),
            material,
            model,
            view,
            fov_y: 40f32.to_radians(),
            near: 0.1,
            far: 20.0,
            light_pos,
            light_color: Vec3::splat(40.0),
            ambient: Vec3::splat(0.35),
            focus_depth: eye.length(),
        }
    }
}

impl Scene {
    /// Move the camera to `distance` from the object's centre along its current direction
    /// (the framing's is 2.67; the object's radius is 1), keeping the blur's reference depth
    /// at the object.
    pub fn at_distance(&mut self, distance: f32) {
        let eye = self.view.inverse().transform_point3(Vec3::ZERO);
        let eye = eye.normalize_or(Vec3::Z) * distance;
        self.view = Mat4::look_at_rh(eye, Vec3::ZERO, Vec3::Y);
        self.focus_depth = distance;
        self.far = self.far.max(distance * 4.0);
    }

    /// The usual set-up from files: the LEAN pair whose lean1 is `lean1` (checked against
    /// its sidecar, [`Material::load`]), the mesh and the colour map; the mesh framed. Baking
    /// a normal map first is the baker's job (`leansss::scene_from_normal_map` does both).
    pub fn from_files(
        gpu: &Gpu,
        mesh: &std::path::Path,
        lean1: &std::path::Path,
        color: &std::path::Path,
    ) -> crate::Result<Self> {
        let mesh = Mesh::load_obj(mesh)?;
        let material = Material::load(gpu, lean1, color)?;
        Ok(Self::framing(gpu, mesh, material))
    }
}

pub fn upload_mesh(gpu: &Gpu, mesh: &Mesh) -> GpuMesh {
    let vertices = gpu
        .device
        .create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("vertices"),
            contents: bytemuck::cast_slice(&mesh.vertices),
            usage: wgpu::BufferUsages::VERTEX,
        });
    let indices = gpu
        .device
        .create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("indices"),
            contents: bytemuck::cast_slice(&mesh.indices),
            usage: wgpu::BufferUsages::INDEX,
        });
    let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
    for v in &mesh.vertices {
        lo = lo.min(v.position.into());
        hi = hi.max(v.position.into());
    }
    GpuMesh {
        vertices,
        indices,
        index_count: mesh.indices.len() as u32,
        lo,
        hi,
    }
}
