//! Export of the pack for engines: WGSL, HLSL (shader model 6.0 by default), GLSL 450 (one
//! file per entry point), SPIR-V and MSL, one file per module.

use std::path::{Path, PathBuf};

use naga::back;

use crate::{Pass, Validated, validate};

/// Output language.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Target {
    Wgsl,
    Hlsl,
    Glsl,
    Spirv,
    Msl,
}

impl Target {
    pub const ALL: [Target; 5] = [
        Target::Wgsl,
        Target::Hlsl,
        Target::Glsl,
        Target::Spirv,
        Target::Msl,
    ];

    pub fn from_name(s: &str) -> Option<Self> {
        Some(match s {
            "wgsl" => Target::Wgsl,
            "hlsl" => Target::Hlsl,
            "glsl" => Target::Glsl,
            "spirv" | "spv" => Target::Spirv,
            "msl" | "metal" => Target::Msl,
            _ => return None,
        })
    }
}

/// HLSL shader model `major.minor`, e.g. "6.0".
pub fn shader_model(s: &str) -> Option<back::hlsl::ShaderModel> {
    use back::hlsl::ShaderModel as M;
    Some(match s {
        "5.0" => M::V5_0,
        "5.1" => M::V5_1,
        "6.0" => M::V6_0,
        "6.1" => M::V6_1,
        "6.2" => M::V6_2,
        "6.3" => M::V6_3,
        "6.4" => M::V6_4,
        "6.5" => M::V6_5,
        "6.6" => M::V6_6,
        "6.7" => M::V6_7,
        _ => return None,
    })
}

/// One exported file: its name and bytes.
pub struct Exported {
    pub file_name: String,
    pub bytes: Vec<u8>,
}

fn err(pass: Pass, what: &str, e: impl std::fmt::Display) -> String {
    format!("{}: {what} export failed: {e}", pass.name())
}

/// Translate one module.
pub fn translate(
    pass: Pass,
    target: Target,
    hlsl_model: back::hlsl::ShaderModel,
) -> Result<Vec<Exported>, String> {
    let Validated { module, info } = validate(pass)?;
    let name = pass.name();
    let one = |ext: &str, bytes: Vec<u8>| {
        vec![Exported {
            file_name: format!("{name}.{ext}"),
            bytes,
        }]
    };
    Ok(match target {
        Target::Wgsl => {
            let s = back::wgsl::write_string(&module, &info, back::wgsl::WriterFlags::empty())
                .map_err(|e| err(pass, "WGSL", e))?;
            one("wgsl", s.into_bytes())
        }
        Target::Hlsl => {
            let options = back::hlsl::Options {
                shader_model: hlsl_model,
                // naga zero-fills workgroup arrays with `(T[n])0`, which glslang's HLSL front
                // end rejects; the one pass with workgroup memory (blur_compute) writes every
                // element before the barrier that precedes any read, so nothing is lost.
                zero_initialize_workgroup_memory: false,
                ..Default::default()
            };
            let mut s = String::new();
            back::hlsl::Writer::new(&mut s, &options, &back::hlsl::PipelineOptions::default())
                .write(&module, &info, None)
                .map_err(|e| err(pass, "HLSL", e))?;
            one("hlsl", s.into_bytes())
        }
        Target::Spirv => {
            let options = back::spv::Options {
                lang_version: (1, 3),
                ..Default::default()
            };
            let words = back::spv::write_vec(&module, &info, &options, None)
                .map_err(|e| err(pass, "SPIR-V", e))?;
            one("spv", words.iter().flat_map(|w| w.to_le_bytes()).collect())
        }
        Target::Msl => {
            let options = back::msl::Options {
                lang_version: (2, 1),
                ..Default::default()
            };
            let pipeline = back::msl::PipelineOptions::default();
            let (s, _) = back::msl::write_string(&module, &info, &options, &pipeline)
                .map_err(|e| err(pass, "MSL", e))?;
            one("metal", s.into_bytes())
        }
        Target::Glsl => {
            let mut files = Vec::new();
            for ep in &module.entry_points {
                let ext = match ep.stage {
                    naga::ShaderStage::Vertex => "vert",
                    naga::ShaderStage::Fragment => "frag",
                    naga::ShaderStage::Compute => "comp",
                    _ => continue,
                };
                // Desktop GLSL 450 for OpenGL: clip space and depth range adjusted to GL's.
                let options = back::glsl::Options {
                    version: back::glsl::Version::Desktop(450),
                    writer_flags: back::glsl::WriterFlags::ADJUST_COORDINATE_SPACE,
                    ..Default::default()
                };
                let pipeline = back::glsl::PipelineOptions {
                    shader_stage: ep.stage,
                    entry_point: ep.name.clone(),
                    multiview: None,
                };
                let mut s = String::new();
                back::glsl::Writer::new(
                    &mut s,
                    &module,
                    &info,
                    &options,
                    &pipeline,
                    naga::proc::BoundsCheckPolicies::default(),
                )
                .and_then(|mut w| w.write().map(|_| ()))
                .map_err(|e| err(pass, "GLSL", e))?;
                files.push(Exported {
                    file_name: format!("{name}.{}.{ext}", ep.name),
                    bytes: s.into_bytes(),
                });
            }
            files
        }
    })
}

/// Translate every module and write the files into `dir` (created if needed).
pub fn export_all(
    target: Target,
    dir: &Path,
    hlsl_model: back::hlsl::ShaderModel,
) -> Result<Vec<PathBuf>, String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let mut written = Vec::new();
    for pass in Pass::ALL {
        for f in translate(pass, target, hlsl_model)? {
            let path = dir.join(&f.file_name);
            std::fs::write(&path, &f.bytes).map_err(|e| format!("{}: {e}", path.display()))?;
            written.push(path);
        }
    }
    Ok(written)
}
