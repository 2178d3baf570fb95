//! The example scene in a window (winit), with an orbit camera and the mode and parameters
//! switchable while it runs:
//!
//! ```sh
//! cargo run --release --example window [-- --scene showcase|thesis] [--mesh PATH] [--frames N]
//!     [--size WxH] [--distance D] [--background R,G,B] [--drift N]
//! ```
//!
//! Keys: 1 / 2 / 3 = C / LCB / LBB, M = thesis or microfacet BRDF, P = correct or thesis
//! projection, + / - = sssStrength, [ / ] = sensitivity, Esc = quit. Drag to orbit, wheel to
//! zoom. Every 60 frames the per-pass GPU times are printed. `--frames N` quits after N
//! frames (how the tests run it under Xvfb). As in the render example: `--scene` the
//! showcase cow (default) or the thesis's teapot and marble, `--size` the window,
//! `--distance` the camera's start, `--background` sRGB 0-1, and `--drift N` moves the
//! camera 1/8 pixel a frame to the right, back every N frames, to watch shimmer.

use std::path::PathBuf;
use std::sync::Arc;

use glam::{Mat4, Vec3};
use lean_runtime::gpu::Gpu;
use lean_runtime::renderer::{Mode, Renderer, Settings};
use lean_runtime::scene::{Scene, Stage};
use winit::application::ApplicationHandler;
use winit::event::{ElementState, KeyEvent, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, EventLoop};
use winit::keyboard::{Key, NamedKey};
use winit::window::{Window, WindowId};

#[path = "common/scenes.rs"]
mod scenes;

struct Args {
    stage: Stage,
    mesh: Option<PathBuf>,
    frames: Option<usize>,
    size: (u32, u32),
    distance: Option<f32>,
    /// Linear.
    background: Option<[f64; 4]>,
    drift: Option<usize>,
}

fn parse_args() -> Args {
    let mut args = Args {
        stage: Stage::Showcase,
        mesh: None,
        frames: None,
        size: (1024, 768),
        distance: None,
        background: None,
        drift: None,
    };
    let mut it = std::env::args().skip(1);
    while let Some(a) = it.next() {
        let mut value = |what: &str| it.next().unwrap_or_else(|| panic!("{a} {what}"));
        match a.as_str() {
            "--scene" => {
                args.stage = match value("showcase|thesis").as_str() {
                    "showcase" => Stage::Showcase,
                    "thesis" => Stage::Thesis,
                    other => panic!("--scene showcase|thesis, not {other}"),
                }
            }
            "--mesh" => args.mesh = Some(value("PATH").into()),
            "--frames" => args.frames = Some(value("N").parse().expect("--frames N")),
            "--size" => {
                let v = value("WxH");
                args.size = v
                    .split_once('x')
                    .and_then(|(w, h)| Some((w.parse().ok()?, h.parse().ok()?)))
                    .expect("--size WxH, e.g. 1024x768");
            }
            "--distance" => args.distance = Some(value("D").parse().expect("--distance D")),
            "--background" => {
                let c: Vec<f64> = value("R,G,B")
                    .split(',')
                    .map(|c| c.trim().parse().expect("--background R,G,B (sRGB 0-1)"))
                    .collect();
                assert!(c.len() == 3, "--background R,G,B (sRGB 0-1)");
                let l = |v: f64| lean_core::srgb::to_linear(v.clamp(0.0, 1.0));
                args.background = Some([l(c[0]), l(c[1]), l(c[2]), 1.0]);
            }
            "--drift" => args.drift = Some(value("N").parse().expect("--drift N")),
            other => panic!("unknown argument {other} (see the example's doc comment)"),
        }
    }
    args
}

struct State {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    gpu: Gpu,
    renderer: Renderer,
    scene: Scene,
    mode: Mode,
    yaw: f32,
    pitch: f32,
    distance: f32,
    /// `--drift N`: frames before the drift starts over.
    drift: Option<usize>,
    frame: usize,
    drag: Option<(f64, f64)>,
    cursor: (f64, f64),
    last_passes: Vec<(String, f64)>,
}

struct App {
    args: Args,
    state: Option<State>,
    frames: usize,
}

impl State {
    fn new(el: &ActiveEventLoop, args: &Args) -> Self {
        let window = Arc::new(
            el.create_window(
                Window::default_attributes()
                    .with_title("leansss")
                    .with_inner_size(winit::dpi::PhysicalSize::new(args.size.0, args.size.1)),
            )
            .expect("create window"),
        );
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_with_display_handle_from_env(
                Box::new(el.owned_display_handle()),
            ));
        let surface = instance
            .create_surface(window.clone())
            .expect("create surface");
        let gpu = pollster::block_on(Gpu::from_instance(&instance, Some(&surface)))
            .expect("GPU adapter for the window");
        eprintln!("adapter: {}", gpu.describe());
        let size = window.inner_size();
        let mut config = surface
            .get_default_config(&gpu.adapter, size.width.max(1), size.height.max(1))
            .expect("surface supported by the adapter");
        let caps = surface.get_capabilities(&gpu.adapter);
        if let Some(f) = caps.formats.iter().find(|f| {
            matches!(
                f,
                wgpu::TextureFormat::Bgra8UnormSrgb | wgpu::TextureFormat::Rgba8UnormSrgb
            )
        }) {
            config.format = *f;
        }
        surface.configure(&gpu.device, &config);
        let bake = std::env::temp_dir().join(format!("leansss-window-{}", std::process::id()));
        std::fs::create_dir_all(&bake).unwrap();
        let (mesh, color) = scenes::dressing(args.stage);
        let mut scene = leansss::scene_from_normal_map(
            &gpu,
            args.mesh.as_ref().unwrap_or(&mesh),
            &PathBuf::from(scenes::ASSETS).join("water_normals.png"),
            &color,
            &bake,
        )
        .expect("load the scene");
        scene.stage(args.stage);
        // The orbit starts where the stage put the camera.
        let eye = scene.view.inverse().transform_point3(Vec3::ZERO);
        let distance = args.distance.unwrap_or(eye.length());
        let settings = Settings {
            background: args.background.unwrap_or(Settings::default().background),
            ..Settings::default()
        };
        let renderer = Renderer::with_output_format(
            &gpu,
            config.width,
            config.height,
            settings,
            config.format,
        );
        Self {
            window,
            surface,
            config,
            gpu,
            renderer,
            scene,
            mode: Mode::Lbb,
            yaw: eye.x.atan2(eye.z),
            pitch: (eye.y / eye.length()).asin(),
            distance,
            drift: args.drift,
            frame: 0,
            drag: None,
            cursor: (0.0, 0.0),
            last_passes: Vec::new(),
        }
    }

    fn resize(&mut self, w: u32, h: u32) {
        if w == 0 || h == 0 {
            return;
        }
        self.config.width = w;
        self.config.height = h;
        self.surface.configure(&self.gpu.device, &self.config);
        let settings = self.renderer.settings.clone();
        self.renderer = Renderer::with_output_format(&self.gpu, w, h, settings, self.config.format);
    }

    fn key(&mut self, key: &Key, el: &ActiveEventLoop) {
        let s = &mut self.renderer.settings;
        match key {
            Key::Named(NamedKey::Escape) => el.exit(),
            Key::Character(c) => match c.as_str() {
                "1" => self.mode = Mode::C,
                "2" => self.mode = Mode::Lcb,
                "3" => self.mode = Mode::Lbb,
                "m" | "M" => s.brdf_mode ^= 1,
                "p" | "P" => s.projection_mode ^= 1,
                "+" | "=" => s.sss_strength *= 1.25,
                "-" => s.sss_strength /= 1.25,
                "]" => s.sensitivity *= 1.5,
                "[" => s.sensitivity /= 1.5,
                _ => return,
            },
            _ => return,
        }
        eprintln!(
            "mode {} | brdf {} | projection {} | sssStrength {:.1} | sensitivity {:.2}",
            self.mode.name(),
            s.brdf_mode,
            s.projection_mode,
            s.sss_strength,
            s.sensitivity
        );
    }

    fn redraw(&mut self) -> bool {
        let eye = Vec3::new(
            self.yaw.sin() * self.pitch.cos(),
            self.pitch.sin(),
            self.yaw.cos() * self.pitch.cos(),
        ) * self.distance;
        self.scene.view = Mat4::look_at_rh(eye, Vec3::ZERO, Vec3::Y);
        self.scene.focus_depth = self.distance;
        if let Some(n) = self.drift {
            self.renderer.settings.pixel_offset = [(self.frame % n.max(1)) as f32 / 8.0, 0.0];
        }
        self.frame += 1;
        let frame = match self.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(f)
            | wgpu::CurrentSurfaceTexture::Suboptimal(f) => f,
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                self.surface.configure(&self.gpu.device, &self.config);
                return false;
            }
            _ => return false,
        };
        let view = frame.texture.create_view(&Default::default());
        let passes = self
            .renderer
            .render_into(&self.gpu, &self.scene, self.mode, &view);
        self.gpu.queue.present(frame);
        self.last_passes = passes;
        true
    }
}

impl ApplicationHandler for App {
    fn resumed(&mut self, el: &ActiveEventLoop) {
        if self.state.is_none() {
            let s = State::new(el, &self.args);
            s.window.request_redraw();
            self.state = Some(s);
        }
    }

    fn window_event(&mut self, el: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        let Some(s) = self.state.as_mut() else { return };
        match event {
            WindowEvent::CloseRequested => el.exit(),
            WindowEvent::Resized(size) => s.resize(size.width, size.height),
            WindowEvent::KeyboardInput {
                event:
                    KeyEvent {
                        logical_key,
                        state: ElementState::Pressed,
                        ..
                    },
                ..
            } => s.key(&logical_key, el),
            WindowEvent::MouseInput {
                button: MouseButton::Left,
                state,
                ..
            } => s.drag = (state == ElementState::Pressed).then_some(s.cursor),
            WindowEvent::CursorMoved { position, .. } => {
                s.cursor = (position.x, position.y);
                if let Some((x0, y0)) = s.drag {
                    s.yaw -= ((position.x - x0) * 0.01) as f32;
                    s.pitch = (s.pitch + ((position.y - y0) * 0.01) as f32).clamp(-1.4, 1.4);
                    s.drag = Some(s.cursor);
                }
            }
            WindowEvent::MouseWheel { delta, .. } => {
                let d = match delta {
                    MouseScrollDelta::LineDelta(_, y) => y,
                    MouseScrollDelta::PixelDelta(p) => p.y as f32 / 40.0,
                };
                s.distance = (s.distance * (1.0 - 0.1 * d)).clamp(1.2, 10.0);
            }
            WindowEvent::RedrawRequested => {
                if s.redraw() {
                    self.frames += 1;
                    if self.frames % 60 == 1 {
                        let total: f64 = s.last_passes.iter().map(|p| p.1).sum();
                        eprintln!(
                            "frame {} {}: {total:.2} ms on the GPU ({} passes)",
                            self.frames,
                            s.mode.name(),
                            s.last_passes.len()
                        );
                    }
                }
                if self.args.frames.is_some_and(|n| self.frames >= n) {
                    eprintln!("rendered {} frames", self.frames);
                    el.exit();
                    return;
                }
                s.window.request_redraw();
            }
            _ => {}
        }
    }
}

fn main() {
    let event_loop = EventLoop::new().expect("an event loop (is DISPLAY set? try xvfb-run)");
    let mut app = App {
        args: parse_args(),
        state: None,
        frames: 0,
    };
    event_loop.run_app(&mut app).expect("event loop");
}
