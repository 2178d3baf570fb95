//! # lean-runtime
//!
//! A thin wgpu runtime for the leansss passes, small enough to read in one sitting:
//!
//! ```no_run
//! use lean_runtime::{gpu::Gpu, mesh::Mesh, material::Material, renderer::{Mode, Renderer, Settings}, scene::Scene};
//! let gpu = Gpu::new().unwrap();                                   // honours WGPU_BACKEND / WGPU_ADAPTER_NAME
//! let mesh = Mesh::load_obj("teapot.obj".as_ref()).unwrap();       // tangents by mikktspace
//! let material = Material::load(&gpu, "lean1.dds".as_ref(), "color.jpg".as_ref()).unwrap();
//! let scene = Scene::framing(&gpu, mesh, material);
//! let mut r = Renderer::new(&gpu, 1024, 768, Settings::default());
//! let frame = r.render(&gpu, &scene, Mode::Lbb).unwrap();          // image + per-pass GPU times
//! frame.image.save("lbb.png").unwrap();
//! ```
//!
//! [`gpu`] sets up the device, [`mesh`] and [`material`] load assets, [`scene`] holds camera
//! and light, [`generate`] builds LEAN maps on the GPU, [`renderer`] wires the shader pack into the thesis pipeline for the modes C,
//! LCB and LBB, [`reference`](mod@reference) renders the supersampled ground truth, [`timing`] reads GPU timestamps and
//! [`readback`] copies textures to memory.

pub mod gpu;
pub mod material;
pub mod mesh;
mod passes;
pub use passes::{compute_blur, evaluate, generate};
pub mod readback;
pub mod reference;
pub mod renderer;
pub mod scene;
mod targets;
pub mod timing;

/// Errors of the runtime, with what to do about them in the message.
#[derive(Debug)]
pub enum Error {
    /// No GPU adapter (not even a software one) is available.
    NoAdapter(String),
    /// An asset other than a bake (a mesh, a colour texture) could not be loaded.
    Asset(String),
    /// A bake could not be read or baked: the bake's own error, with its stable code
    /// (`torn`, `corrupt`, `bad-sidecar`, ...: docs/VALIDATION.md) and the file it names.
    Bake(lean_core::Error),
    /// The GPU reported an error.
    Gpu(String),
}

impl Error {
    /// The stable code of the error: a bake's own code ([`lean_core::Error::code`]), else
    /// `no-adapter`, `asset` or `gpu`.
    pub fn code(&self) -> &'static str {
        match self {
            Error::NoAdapter(_) => "no-adapter",
            Error::Asset(_) => "asset",
            Error::Bake(e) => e.code(),
            Error::Gpu(_) => "gpu",
        }
    }
}

impl std::fmt::Display for Error {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Error::NoAdapter(m) => write!(f, "no GPU adapter: {m}"),
            Error::Asset(m) => write!(f, "{m}"),
            Error::Bake(e) => write!(f, "{e}"),
            Error::Gpu(m) => write!(f, "GPU error: {m}"),
        }
    }
}

impl std::error::Error for Error {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Error::Bake(e) => Some(e),
            _ => None,
        }
    }
}

impl From<lean_core::Error> for Error {
    fn from(e: lean_core::Error) -> Self {
        Error::Bake(e)
    }
}

pub type Result<T> = std::result::Result<T, Error>;
