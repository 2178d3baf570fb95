//! Dispatch: turn parsed arguments into bake options and jobs, run them, print the results.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};

use lean_core::mip::{EdgeMode, Precision};
use lean_core::normal::{DecodeOptions, YConvention};
use lean_core::storage::StorageFormat;
use lean_core::validate::{Finding, Severity};
use lean_core::{Error, Result};
use leanbake::bake::{self, BakeFailure, BakeOptions, BakeReport, Outputs};
use leanbake::formats::Container;
use leanbake::watch::{self, Job, WatchTarget};
use rayon::prelude::*;
use serde::Serialize;

use crate::cli::{AnalyzeArgs, BakeArgs, Cli, Command, Ext, Format, InputArgs, PrecisionArg, Wrap};

/// Run the command; the returned code is the process exit code.
pub fn run(cli: Cli) -> Result<u8> {
    if let Some(Command::Analyze(a)) = cli.command {
        return analyze(a);
    }
    let args = cli.bake;
    if let Some(n) = args.threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n.max(1))
            .build_global()
            .map_err(|e| Error::Parameter(format!("--threads: {e}")))?;
    }
    let opts = bake_options(&args)?;
    if args.inputs.is_empty() {
        return Err(Error::Parameter("no input given (try --help)".into()));
    }
    if args.watch {
        return watch_mode(&args, opts);
    }
    let jobs = jobs(&args)?;
    check_outputs(&jobs, &opts)?;
    Ok(run_batch(&jobs, &opts, &args))
}

fn input_options(a: &InputArgs) -> DecodeOptions {
    DecodeOptions {
        y: if a.y_down {
            YConvention::YDown
        } else {
            YConvention::YUp
        },
        z_min: a.z_min,
        ..DecodeOptions::default()
    }
}

fn edge(a: &InputArgs) -> EdgeMode {
    match a.wrap {
        Wrap::Repeat => EdgeMode::Wrap,
        Wrap::Clamp => EdgeMode::Clamp,
    }
}

fn bake_options(args: &BakeArgs) -> Result<BakeOptions> {
    let decode = input_options(&args.input);
    let format = match args.format {
        Format::Rgba16f => StorageFormat::Rgba16F,
        Format::Rgba32f => StorageFormat::Rgba32F,
        Format::Rgba16 => StorageFormat::Rgba16Unorm,
        Format::Rgba8 => StorageFormat::Rgba8Unorm,
    };
    let opts = BakeOptions {
        decode,
        edge: edge(&args.input),
        format,
        precision: match args.precision {
            PrecisionArg::F32 => Precision::F32,
            PrecisionArg::F64 => Precision::F64,
        },
        scale: args.scale,
        base_power: args.base_power,
        from_height: args.input.from_height.then_some(args.input.height_scale),
        assume_linear: args.input.assume_linear,
        deny_warnings: args.deny_warnings,
    };
    opts.check()?;
    Ok(opts)
}

/// Usage errors in the outputs are found before any bake starts (exit 2, nothing written).
fn check_outputs(jobs: &[Job], opts: &BakeOptions) -> Result<()> {
    for j in jobs {
        j.outputs.containers(opts.format)?;
    }
    Ok(())
}

fn container(ext: Ext) -> Container {
    match ext {
        Ext::Dds => Container::Dds,
        Ext::Exr => Container::Exr,
    }
}

fn jobs(args: &BakeArgs) -> Result<Vec<Job>> {
    match (&args.output, &args.out_dir) {
        (Some(pair), None) => {
            if args.inputs.len() != 1 {
                return Err(Error::Parameter(format!(
                    "-o names one output pair, but {} inputs were given (use --out-dir for batches)",
                    args.inputs.len()
                )));
            }
            Ok(vec![Job {
                input: args.inputs[0].clone(),
                outputs: Outputs {
                    lean1: pair[0].clone(),
                    lean2: pair[1].clone(),
                },
            }])
        }
        (None, Some(dir)) => {
            if !dir.is_dir() {
                std::fs::create_dir_all(dir).map_err(|e| Error::Io(e).with_path(dir))?;
            }
            let c = container(args.ext);
            let jobs: Vec<Job> = args
                .inputs
                .iter()
                .map(|i| Job {
                    input: i.clone(),
                    outputs: Outputs::in_dir(dir, i, c),
                })
                .collect();
            let mut seen = std::collections::HashSet::new();
            for j in &jobs {
                if !seen.insert(j.outputs.lean1.clone()) {
                    return Err(Error::Parameter(format!(
                        "two inputs share the stem of {}: their outputs would collide",
                        j.input.display()
                    )));
                }
            }
            Ok(jobs)
        }
        _ => Err(Error::Parameter(
            "give either -o LEAN1 LEAN2 or --out-dir DIR".into(),
        )),
    }
}

/// One file's entry in the `--json` report.
#[derive(Serialize)]
struct FileEntry<'a> {
    input: &'a Path,
    ok: bool,
    #[serde(skip_serializing_if = "Option::is_none")]
    report: Option<&'a BakeReport>,
    #[serde(skip_serializing_if = "Option::is_none")]
    error: Option<ErrorEntry>,
    findings: &'a [Finding],
}

#[derive(Serialize)]
struct ErrorEntry {
    code: &'static str,
    message: String,
}

#[derive(Serialize)]
struct JsonReport<'a> {
    version: &'static str,
    ok: usize,
    failed: usize,
    files: Vec<FileEntry<'a>>,
}

fn run_batch(jobs: &[Job], opts: &BakeOptions, args: &BakeArgs) -> u8 {
    let show_bar = !args.quiet && !args.json && jobs.len() > 1 && std::io::stderr().is_terminal();
    let bar = show_bar.then(|| {
        let b = indicatif::ProgressBar::new(jobs.len() as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} {wide_msg}")
                .expect("valid template"),
        );
        b
    });
    let results: Vec<std::result::Result<BakeReport, BakeFailure>> = jobs
        .par_iter()
        .map(|j| {
            let r = bake::bake_file(&j.input, &j.outputs, opts);
            if let Some(b) = &bar {
                b.set_message(j.input.display().to_string());
                b.inc(1);
            }
            r
        })
        .collect();
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let mut failed = 0;
    for (job, r) in jobs.iter().zip(&results) {
        print_result(&job.input, r, args.quiet);
        failed += r.is_err() as usize;
    }
    if args.json {
        let files = jobs
            .iter()
            .zip(&results)
            .map(|(j, r)| match r {
                Ok(rep) => FileEntry {
                    input: &j.input,
                    ok: true,
                    report: Some(rep),
                    error: None,
                    findings: &rep.findings,
                },
                Err(f) => FileEntry {
                    input: &j.input,
                    ok: false,
                    report: None,
                    error: Some(ErrorEntry {
                        code: f.error.code(),
                        message: f.error.message(),
                    }),
                    findings: &f.findings,
                },
            })
            .collect();
        let report = JsonReport {
            version: env!("CARGO_PKG_VERSION"),
            ok: jobs.len() - failed,
            failed,
            files,
        };
        println!(
            "{}",
            serde_json::to_string_pretty(&report).expect("report serialises")
        );
    }
    if failed > 0 { 1 } else { 0 }
}

/// Findings and errors go to stderr as `warning[CODE]: FILE: message`.
pub fn print_result(input: &Path, r: &std::result::Result<BakeReport, BakeFailure>, quiet: bool) {
    let findings = match r {
        Ok(rep) => &rep.findings,
        Err(f) => &f.findings,
    };
    for f in findings {
        let label = match f.severity {
            Severity::Note => {
                if quiet {
                    continue;
                }
                "note"
            }
            Severity::Warning => "warning",
            Severity::Error => continue, // printed once below as the failure
        };
        eprintln!("{label}[{}]: {}: {}", f.code, input.display(), f.message);
    }
    match r {
        Ok(rep) if !quiet => eprintln!(
            "baked {} -> {}, {} ({}x{}, {} levels, {}, sc {}, s_max {:.0}) in {:.1} ms",
            input.display(),
            rep.lean1.display(),
            rep.lean2.display(),
            rep.width,
            rep.height,
            rep.levels,
            rep.format,
            rep.scale,
            rep.max_supported_power,
            rep.timings.total_ms
        ),
        Ok(_) => {}
        Err(f) => {
            let shown = match f.error.path() {
                Some(_) => f.error.to_string(),
                None => format!("{}: {}", input.display(), f.error),
            };
            eprintln!("error[{}]: {shown}", f.error.code());
        }
    }
}

fn watch_mode(args: &BakeArgs, opts: BakeOptions) -> Result<u8> {
    if args.inputs.len() != 1 {
        return Err(Error::Parameter(
            "--watch takes one file or one folder".into(),
        ));
    }
    let input = &args.inputs[0];
    let target = if input.is_dir() {
        let out_dir = args
            .out_dir
            .clone()
            .ok_or_else(|| Error::Parameter("--watch on a folder needs --out-dir".into()))?;
        std::fs::create_dir_all(&out_dir).map_err(|e| Error::Io(e).with_path(&out_dir))?;
        let pattern = match &args.pattern {
            Some(p) => Some(
                glob::Pattern::new(p)
                    .map_err(|e| Error::Parameter(format!("--pattern {p}: {e}")))?,
            ),
            None => None,
        };
        WatchTarget::Folder {
            dir: input.clone(),
            out_dir,
            container: container(args.ext),
            pattern,
        }
    } else {
        let job = jobs(args)?.remove(0);
        check_outputs(std::slice::from_ref(&job), &opts)?;
        WatchTarget::File(job)
    };
    let quiet = args.quiet;
    watch::watch(target, opts, &mut |input: &PathBuf, r| {
        print_result(input, r, quiet)
    })?;
    Ok(0)
}

fn analyze(a: AnalyzeArgs) -> Result<u8> {
    if !(a.base_power.is_finite() && a.base_power > 0.0) {
        return Err(Error::Parameter(format!(
            "--base-power {} must be a positive number",
            a.base_power
        )));
    }
    let opts = BakeOptions {
        decode: input_options(&a.input_args),
        edge: edge(&a.input_args),
        from_height: a
            .input_args
            .from_height
            .then_some(a.input_args.height_scale),
        assume_linear: a.input_args.assume_linear,
        ..BakeOptions::default()
    };
    match leanbake::analyze::analyze(&a.input, &opts, a.base_power, a.max_error, a.samples) {
        Ok(report) => {
            if a.json {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&report).expect("report serialises")
                );
            } else {
                print!("{}", leanbake::analyze::to_text(&report));
            }
            Ok(0)
        }
        Err(f) => {
            print_result(&a.input, &Err(f), false);
            Ok(1)
        }
    }
}
