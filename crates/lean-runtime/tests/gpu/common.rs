//! Helpers the GPU tests share: the checker scene, renderers, colour conversion, the view-plane moments a G-buffer must hold.

use glam::{DMat3, DVec2, DVec3, Mat4, Vec3};
use lean_core::eval;
use lean_core::profile::Profile;
use lean_core::screen::{KernelSpace, Surface, SurfaceMetric};
use lean_core::storage::PackedChain;
use lean_runtime::gpu::Gpu;
use lean_runtime::renderer::{BlurSpace, Mode, Renderer, Settings};
use lean_runtime::scene::Scene;

use crate::scenes::{quad, scene};

/// The 8x8 two-colour checker the blur tests render.
pub fn checker() -> image::RgbaImage {
    image::RgbaImage::from_fn(8, 8, |x, y| {
        if (x + y) % 2 == 0 {
            image::Rgba([230, 200, 180, 255])
        } else {
            image::Rgba([40, 60, 90, 255])
        }
    })
}

/// The model matrix of an object 2.5 in front of the camera, turned `angle` radians about
/// y and scaled by `scale`.
pub fn turned(angle: f32, scale: f32) -> Mat4 {
    Mat4::from_translation(Vec3::new(0.0, 0.0, -2.5))
        * Mat4::from_rotation_y(angle)
        * Mat4::from_scale(Vec3::splat(scale))
}

/// The checker on a quad turned by `angle` and scaled by `scale` (see [`turned`]).
pub fn checker_scene(gpu: &Gpu, angle: f32, scale: f32, lean: &PackedChain) -> Scene {
    scene(gpu, quad(), lean, &checker(), turned(angle, scale))
}

/// A renderer whose diffusion profile is the identity: no blur.
pub fn sharp_renderer(gpu: &Gpu, width: u32, height: u32) -> Renderer {
    Renderer::new(
        gpu,
        width,
        height,
        Settings {
            profile: Profile::identity(),
            ..Settings::default()
        },
    )
}

pub fn srgb_to_linear(c: u8) -> f64 {
    let c = c as f64 / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// The view-plane `(mu.x, mu.y, M.xx, M.yy, M.xy)` of a tangent-space lobe (mean slope `b`,
/// covariance `cov`, base variance `base`) on a surface of tangent frame `frame`.
pub fn view_plane_moments(frame: &DMat3, b: DVec2, cov: [f64; 3], base: f64) -> [f64; 5] {
    let (mu, sv) = eval::to_view_plane(frame, b, cov, base);
    [
        mu.x,
        mu.y,
        sv[0] + mu.x * mu.x,
        sv[1] + mu.y * mu.y,
        sv[2] + mu.x * mu.y,
    ]
}

/// Every covered pixel of a G-buffer holds the view-plane moments `want` (relative `tol`),
/// and the quad covers enough of them to mean something.
pub fn assert_gbuffer_is(gbuffer: &[Vec<[f32; 4]>; 3], want: [f64; 5], tol: f64, what: &str) {
    let [pos, lean, diffuse] = gbuffer;
    let mut covered = 0;
    for i in 0..pos.len() {
        if pos[i][3] < 0.5 {
            continue;
        }
        covered += 1;
        let got = [
            lean[i][0],
            lean[i][1],
            lean[i][2],
            lean[i][3],
            diffuse[i][3],
        ];
        for k in 0..5 {
            assert!(
                (got[k] as f64 - want[k]).abs() < tol * (1.0 + want[k].abs()),
                "{what} pixel {i} channel {k}: GPU {} vs CPU {}",
                got[k],
                want[k]
            );
        }
    }
    assert!(covered > 300, "{what}: quad covers {covered} pixels");
}

/// The linear depth of `s`'s object plane (z = 0 in object space; the view is the identity)
/// along the ray through pixel position `(x, y)` of a `size` frame (pixel centres at +0.5).
pub fn plane_depth(s: &Scene, size: (u32, u32), (x, y): (f64, f64)) -> f64 {
    let model = s.model.as_dmat4();
    let n = model.transform_vector3(DVec3::Z);
    let c = model.transform_point3(DVec3::ZERO);
    n.dot(c) / n.dot(view_dir(s, size, (x, y)))
}

/// The view-space ray through pixel position `(x, y)` at linear depth 1.
fn view_dir(s: &Scene, size: (u32, u32), (x, y): (f64, f64)) -> DVec3 {
    let tan = (s.fov_y as f64 / 2.0).tan();
    let (w, h) = (size.0 as f64, size.1 as f64);
    DVec3::new(
        (2.0 * x / w - 1.0) * tan * w / h,
        (1.0 - 2.0 * y / h) * tan,
        -1.0,
    )
}

/// Where the ray through the centre of pixel `(x, y)` meets `s`'s object plane, in view space.
pub fn plane_point(s: &Scene, size: (u32, u32), (x, y): (usize, usize)) -> DVec3 {
    let p = (x as f64 + 0.5, y as f64 + 0.5);
    view_dir(s, size, p) * plane_depth(s, size, p)
}

/// The blurs' view of a LEAN G-buffer's surface target (linear depth, its gradient, flags).
pub fn surfaces(surface: &[[f32; 4]]) -> Vec<Surface> {
    surface
        .iter()
        .map(|p| Surface {
            depth: p[0],
            gradient: [p[1], p[2]],
            scatters: p[3] > 1.5,
        })
        .collect()
}

/// The same of the control's depth target (depth, gradient; drawn where the depth is > 0).
pub fn control_surfaces(depth: &[[f32; 4]]) -> Vec<Surface> {
    depth
        .iter()
        .map(|p| Surface {
            depth: p[0],
            gradient: [p[1], p[2]],
            scatters: p[0] > 0.0,
        })
        .collect()
}

/// The CPU twin's kernel space for `space` in `s`'s camera at `size` (the rays of a centred
/// perspective, from the field of view: not the renderer's projection matrix).
pub fn kernel_space(space: BlurSpace, s: &Scene, size: (u32, u32)) -> KernelSpace {
    match space {
        BlurSpace::Screen => KernelSpace::Screen,
        BlurSpace::Surface => {
            KernelSpace::Surface(SurfaceMetric::centred(s.fov_y, size, s.focus_depth))
        }
    }
}

/// Render with `settings` and return the G-buffer's surface target and the diffuse
/// accumulator.
pub fn blurred_diffuse(
    gpu: &Gpu,
    s: &Scene,
    size: (u32, u32),
    settings: Settings,
) -> (Vec<[f32; 4]>, Vec<[f32; 4]>) {
    let mut r = Renderer::new(gpu, size.0, size.1, settings);
    r.render(gpu, s, Mode::Lbb).unwrap();
    let [pos, _, diffuse] = r.gbuffer(gpu).unwrap();
    (pos, diffuse)
}

/// The wrapping bilinear lookup of `map` at `uv` (texel centres at half-integers), renormalised.
pub fn bilinear(map: &lean_core::normal::NormalMap, uv: DVec2) -> DVec3 {
    let (w, h) = (map.width() as i64, map.height() as i64);
    let (tx, ty) = (uv.x * w as f64 - 0.5, uv.y * h as f64 - 0.5);
    let (x0, y0) = (tx.floor(), ty.floor());
    let (fx, fy) = (tx - x0, ty - y0);
    let at = |x: i64, y: i64| {
        map.get(x.rem_euclid(w) as u32, y.rem_euclid(h) as u32)
            .as_dvec3()
    };
    let (x0, y0) = (x0 as i64, y0 as i64);
    let top = at(x0, y0) * (1.0 - fx) + at(x0 + 1, y0) * fx;
    let bottom = at(x0, y0 + 1) * (1.0 - fx) + at(x0 + 1, y0 + 1) * fx;
    (top * (1.0 - fy) + bottom * fy).normalize()
}
