//! `lean-shaders`: export the shader pack for an engine.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};
use lean_shaders::export::{self, Target};

/// The leansss shader pack.
#[derive(Parser)]
#[command(name = "lean-shaders", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Write every module in one language: <module>.wgsl|hlsl|spv|metal, or for GLSL one
    /// file per entry point, <module>.<entry>.vert|frag|comp (desktop GLSL 450); naga-oil:
    /// the shared functions as one composable module (leansss_lean.wgsl, import path
    /// leansss::lean); wesl: the same as a WESL module (leansss/lean.wesl, for Bevy 0.20).
    Export {
        #[arg(long, value_enum)]
        target: TargetArg,
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// HLSL shader model.
        #[arg(long, default_value = "6.0")]
        shader_model: String,
    },
    /// Validate every module with naga and list its bindings.
    Check,
}

#[derive(Clone, Copy, ValueEnum)]
enum TargetArg {
    Wgsl,
    Hlsl,
    Glsl,
    Spirv,
    Msl,
    NagaOil,
    Wesl,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Export {
            target,
            out,
            shader_model,
        } => {
            let Some(model) = export::shader_model(&shader_model) else {
                eprintln!("error: --shader-model {shader_model}: expected 5.0, 5.1 or 6.0 to 6.7");
                return ExitCode::from(2);
            };
            let target = match target {
                TargetArg::NagaOil => return written(lean_shaders::composable::export(&out)),
                TargetArg::Wesl => return written(lean_shaders::composable::export_wesl(&out)),
                TargetArg::Wgsl => Target::Wgsl,
                TargetArg::Hlsl => Target::Hlsl,
                TargetArg::Glsl => Target::Glsl,
                TargetArg::Spirv => Target::Spirv,
                TargetArg::Msl => Target::Msl,
            };
            written(export::export_all(target, &out, model))
        }
        Command::Check => {
            let mut failed = false;
            for pass in lean_shaders::Pass::ALL {
                match lean_shaders::validate(pass) {
                    Ok(v) => {
                        println!("{}: ok", pass.name());
                        for b in lean_shaders::reflect::bindings(&v.module) {
                            println!(
                                "  @group({}) @binding({}) {} {:?}",
                                b.group, b.binding, b.name, b.kind
                            );
                        }
                    }
                    Err(e) => {
                        eprintln!("error: {e}");
                        failed = true;
                    }
                }
            }
            if failed {
                ExitCode::from(1)
            } else {
                ExitCode::SUCCESS
            }
        }
    }
}

/// List the files an export wrote (exit 0), or say why it failed (exit 1).
fn written(result: Result<Vec<PathBuf>, String>) -> ExitCode {
    match result {
        Ok(files) => {
            for f in files {
                println!("{}", f.display());
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(1)
        }
    }
}
