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

/// How a scene is posed and lit. The object is scaled to radius 1 about the origin.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Stage {
    /// The thesis's experiment: the camera in front and slightly above, the light above and
    /// to the left of it (the thesis lights from (-3, 0, -10) toward the object), a strong
    /// ambient term (0.35) and a light of 40 at about 4.5 units: made for its dark marble.
    #[default]
    Thesis,
    /// A scene that shows what the modes do to a light material: a three-quarter view of the
    /// object's -Z side (spot's face), one key light up and to the left of the camera that
    /// puts a highlight on the body, and little ambient (0.04), so that the terminator, where
    /// the profile's red scattering shows, crosses the object. The light (9 at about 4 units)
    /// keeps a 0.9 albedo's lit diffuse near 0.5, so the highlight (the thesis BRDF's does not
    /// fall off with the light's distance or strength) is not lost to the clamp at 1.
    Showcase,
}

/// Where a stage puts the camera and the light, and how strong the light is.
struct Staging {
    eye: Vec3,
    light_pos: Vec3,
    light: f32,
    ambient: f32,
}

impl Stage {
    fn staging(self) -> Staging {
        match self {
            Stage::Thesis => Staging {
                eye: Vec3::new(0.0, 0.6, 2.6),
                light_pos: Vec3::new(-2.0, 2.5, 3.0),
                light: 40.0,
                ambient: 0.35,
            },
            Stage::Showcase => Staging {
                eye: Vec3::new(-1.7, 0.7, -2.0),
                light_pos: Vec3::new(-3.4, 2.2, -1.2),
                light: 9.0,
                ambient: 0.04,
            },
        }
    }
}

impl Scene {
    /// Frame `mesh` as the thesis does ([`Stage::Thesis`]; [`Scene::stage`] poses it
    /// otherwise).
    pub fn framing(gpu: &Gpu, mesh: Mesh, material: Material) -> Self {
        let (centre, radius) = mesh.bounds();
        let model =
            Mat4::from_scale(Vec3::splat(1.0 / radius.max(1e-6))) * Mat4::from_translation(-centre);
        let mut scene = Self {
            mesh: upload_mesh(gpu, &mesh),
            material,
            model,
            view: Mat4::IDENTITY,
            fov_y: 40f32.to_radians(),
            near: 0.1,
            far: 20.0,
            light_pos: Vec3::ZERO,
            light_color: Vec3::ZERO,
            ambient: Vec3::ZERO,
            focus_depth: 1.0,
        };
        scene.stage(Stage::Thesis);
        scene
    }

    /// Pose the camera and the light as `stage` does (the camera at the stage's distance).
    pub fn stage(&mut self, stage: Stage) {
        let s = stage.staging();
        self.view = Mat4::look_at_rh(s.eye, Vec3::ZERO, Vec3::Y);
        self.focus_depth = s.eye.length();
        self.light_pos = s.light_pos;
        self.light_color = Vec3::splat(s.light);
        self.ambient = Vec3::splat(s.ambient);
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
