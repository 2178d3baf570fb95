//! # lean-shaders
//!
//! The passes of the thesis pipeline as WGSL modules an engine can take as they are: the
//! sources live in the repository's top-level `shaders/lean/` (one file per pass plus the
//! shared `types.wgsl`, `functions.wgsl`, `fullscreen.wgsl`, `geometry.wgsl`, `material.wgsl`,
//! `lighting.wgsl` and `blur_targets.wgsl`), are embedded here, and are composed by plain
//! concatenation (no preprocessor: what naga validates is what ships).
//!
//! * [`Pass`] names each module and gives its composed source and entry points.
//! * [`validate`] parses and validates a module with naga (`ValidationFlags::all()`).
//! * [`reflect`] lists a module's bindings and the layout of its uniform structs.
//! * [`uniforms`] holds the `#[repr(C)]` Rust mirrors of the WGSL uniform structs.
//! * [`export`] writes WGSL, HLSL, GLSL, SPIR-V or MSL for engines.
//! * [`composable`] gives the shared functions as a naga_oil module (`leansss::lean`) and
//!   as a WESL module (`leansss/lean.wesl`, for Bevy 0.20's shader system).

pub mod composable;
pub mod export;
pub mod reflect;
pub mod uniforms;

const TYPES: &str = include_str!("../../../shaders/lean/types.wgsl");
pub(crate) const FUNCTIONS: &str = include_str!("../../../shaders/lean/functions.wgsl");
const FULLSCREEN: &str = include_str!("../../../shaders/lean/fullscreen.wgsl");
const GEOMETRY: &str = include_str!("../../../shaders/lean/geometry.wgsl");
const BLUR_TARGETS: &str = include_str!("../../../shaders/lean/blur_targets.wgsl");
const MATERIAL: &str = include_str!("../../../shaders/lean/material.wgsl");
const LIGHTING: &str = include_str!("../../../shaders/lean/lighting.wgsl");

/// One shader module of the pack.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Pass {
    /// G-buffer pass: LEAN sampling, view-plane moments, lit diffuse.
    Projection,
    /// Separable bilateral blur (fragment), with sum-of-Gaussians accumulation.
    Blur,
    /// The bilateral blur as a compute shader with workgroup-shared tiles.
    BlurCompute,
    /// LEAN specular from the blurred moments plus the blurred diffuse.
    Brdf,
    /// Control version C's lighting: forward Blinn-Phong with the LEAN mean normal.
    Forward,
    /// Jimenez's screen-space blur: C's on the lit colour, LCB's on the G-buffer.
    Jimenez,
    /// Control version C's final image: blurred diffuse plus specular.
    Composite,
    /// Absolute difference of two images.
    Diff,
    /// LEAN map generation and MIP filtering at run time (compute).
    LeanGenerate,
    /// The roughness layout's shading functions (GGX, Tokuyoshi & Kaplanyan's term) at given
    /// inputs (compute): what the tests check against the CPU twins.
    Evaluate,
    /// The supersampled ground truth: one jittered sample of every pixel, each point shaded
    /// from the level-0 normal map with the modes' BRDF.
    Reference,
    /// Adds a sample image to the reference's running sums (compute).
    Accumulate,
}

impl Pass {
    /// Every module, in pipeline order.
    pub const ALL: [Pass; 12] = [
        Pass::LeanGenerate,
        Pass::Projection,
        Pass::Blur,
        Pass::BlurCompute,
        Pass::Brdf,
        Pass::Forward,
        Pass::Jimenez,
        Pass::Composite,
        Pass::Diff,
        Pass::Evaluate,
        Pass::Reference,
        Pass::Accumulate,
    ];

    /// Module name (file stem in `shaders/lean/` and in exports).
    pub fn name(self) -> &'static str {
        match self {
            Pass::Projection => "projection",
            Pass::Blur => "blur",
            Pass::BlurCompute => "blur_compute",
            Pass::Brdf => "brdf",
            Pass::Forward => "forward",
            Pass::Jimenez => "jimenez",
            Pass::Composite => "composite",
            Pass::Diff => "diff",
            Pass::LeanGenerate => "lean_generate",
            Pass::Evaluate => "evaluate",
            Pass::Reference => "reference",
            Pass::Accumulate => "accumulate",
        }
    }

    fn body(self) -> &'static str {
        match self {
            Pass::Projection => include_str!("../../../shaders/lean/projection.wgsl"),
            Pass::Blur => include_str!("../../../shaders/lean/blur.wgsl"),
            Pass::BlurCompute => include_str!("../../../shaders/lean/blur_compute.wgsl"),
            Pass::Brdf => include_str!("../../../shaders/lean/brdf.wgsl"),
            Pass::Forward => include_str!("../../../shaders/lean/forward.wgsl"),
            Pass::Jimenez => include_str!("../../../shaders/lean/jimenez.wgsl"),
            Pass::Composite => include_str!("../../../shaders/lean/composite.wgsl"),
            Pass::Diff => include_str!("../../../shaders/lean/diff.wgsl"),
            Pass::LeanGenerate => include_str!("../../../shaders/lean/lean_generate.wgsl"),
            Pass::Evaluate => include_str!("../../../shaders/lean/evaluate.wgsl"),
            Pass::Reference => include_str!("../../../shaders/lean/reference.wgsl"),
            Pass::Accumulate => include_str!("../../../shaders/lean/accumulate.wgsl"),
        }
    }

    /// Screen-space passes draw a fullscreen triangle (`vs_fullscreen`).
    pub fn uses_fullscreen(self) -> bool {
        matches!(
            self,
            Pass::Blur | Pass::Brdf | Pass::Jimenez | Pass::Composite | Pass::Diff
        )
    }

    /// Geometry passes share the vertex stage and tangent frame (`geometry.wgsl`).
    pub fn uses_geometry(self) -> bool {
        matches!(self, Pass::Projection | Pass::Forward | Pass::Reference)
    }

    /// The two mesh passes of the modes share the material's bindings (`material.wgsl`); the
    /// reference binds the level-0 normal map instead.
    pub fn uses_material(self) -> bool {
        matches!(self, Pass::Projection | Pass::Forward)
    }

    /// Passes that light with the modes' diffuse and specular terms (`lighting.wgsl`).
    pub fn uses_lighting(self) -> bool {
        matches!(self, Pass::Projection | Pass::Brdf | Pass::Reference)
    }

    /// G-buffer blurs share their output targets (`blur_targets.wgsl`).
    pub fn uses_blur_targets(self) -> bool {
        matches!(self, Pass::Blur | Pass::Jimenez)
    }

    /// The composed WGSL source: shared types and functions, then the pass.
    pub fn source(self) -> String {
        let mut s = String::with_capacity(16 * 1024);
        s.push_str(TYPES);
        s.push('\n');
        s.push_str(FUNCTIONS);
        s.push('\n');
        if self.uses_fullscreen() {
            s.push_str(FULLSCREEN);
            s.push('\n');
        }
        if self.uses_geometry() {
            s.push_str(GEOMETRY);
            s.push('\n');
        }
        if self.uses_material() {
            s.push_str(MATERIAL);
            s.push('\n');
        }
        if self.uses_lighting() {
            s.push_str(LIGHTING);
            s.push('\n');
        }
        if self.uses_blur_targets() {
            s.push_str(BLUR_TARGETS);
            s.push('\n');
        }
        s.push_str(self.body());
        s
    }

    /// From a [`Pass::name`].
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|p| p.name() == name)
    }
}

/// A parsed and validated module.
pub struct Validated {
    pub module: naga::Module,
    pub info: naga::valid::ModuleInfo,
}

/// Parse and validate a pass with every naga check enabled.
pub fn validate(pass: Pass) -> Result<Validated, String> {
    validate_source(pass.name(), &pass.source())
}

/// [`validate`] of any WGSL source (a pass edited or composed by an engine): parsed, then
/// validated with every check; errors start with `name` and quote the source.
pub fn validate_source(name: &str, source: &str) -> Result<Validated, String> {
    let module = naga::front::wgsl::parse_str(source)
        .map_err(|e| format!("{name}: {}", e.emit_to_string(source)))?;
    let info = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::default(),
    )
    .validate(&module)
    .map_err(|e| format!("{name}: {}", e.emit_to_string(source)))?;
    Ok(Validated { module, info })
}
