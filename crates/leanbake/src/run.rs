//! Dispatch: turn parsed arguments into bake options and jobs, run them, print the results.

use lean_core::names::Named;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

use lean_core::layout::Layout;
use lean_core::mip::Precision;
use lean_core::normal::{DecodeOptions, YConvention};
use lean_core::validate::Severity;
use lean_core::{Error, Result};
use lean_format::Container;
use leanbake::bake::{self, BakeFailure, BakeOptions, BakeReport, Outputs, RoughnessBase};
use leanbake::report;
use leanbake::watch::{self, Job, WatchTarget};
use rayon::prelude::*;

use crate::cli::{
    self, AnalyzeArgs, BakeArgs, Cli, Command, GltfArgs, InfoArgs, InputArgs, VerifyArgs,
};
use lean_format::outputs;

/// The most worker threads `--threads` takes.
pub const MAX_THREADS: i64 = 256;

/// Run the command; the returned code is the process exit code.
pub fn run(cli: Cli) -> Result<u8> {
    match cli.command {
        Some(Command::Analyze(a)) => return analyze(a),
        Some(Command::Verify(v)) => return Ok(verify(&v)),
        Some(Command::Info(i)) => return Ok(info(&i)),
        Some(Command::Gltf(g)) => return gltf(&g),
        None => {}
    }
    let args = cli.bake;
    set_threads(args.threads)?;
    let opts = bake_options(&args)?;
    if args.inputs.is_empty() {
        return Err(Error::Parameter("no input given (try --help)".into()));
    }
    if args.watch {
        if args.depfile.is_some() {
            return Err(Error::Parameter(
                "--depfile is for one-shot bakes, not --watch".into(),
            ));
        }
        return watch_mode(&args, opts);
    }
    let jobs = jobs(&args, &opts)?;
    check_outputs(&jobs, &opts, args.depfile.as_deref())?;
    if let Some(depfile) = &args.depfile {
        leanbake::atomic::check_destination(depfile)?;
    }
    create_out_dir(&args)?;
    let code = run_batch(&jobs, &opts, &args);
    if let Some(depfile) = &args.depfile {
        let edges = bake_edges(&jobs, opts.roughness.as_ref().and_then(|b| b.file()));
        write_depfile(depfile, &edges)?;
    }
    Ok(code)
}

/// `leanbake verify`: 0 when every pair is consistent, 1 otherwise.
fn verify(v: &VerifyArgs) -> u8 {
    let results: Vec<_> = v.lean1.iter().map(|p| (p, outputs::verify(p))).collect();
    let mut failed = 0;
    let mut entries = Vec::new();
    for (path, r) in &results {
        match r {
            Ok(ok) => {
                if !v.json {
                    let files: Vec<String> = ok
                        .textures
                        .iter()
                        .map(|t| t.display().to_string())
                        .collect();
                    eprintln!(
                        "ok: {} and {} are one bake ({}, {} layout)",
                        files.join(", "),
                        ok.sidecar.display(),
                        ok.bake_id,
                        ok.layout.name()
                    );
                }
                entries.push(report::PairEntry {
                    lean1: path,
                    ok: true,
                    bake_id: Some(ok.bake_id.clone()),
                    error: None,
                });
            }
            Err(e) => {
                failed += 1;
                eprintln!("error[{}]: {e}", e.code());
                entries.push(report::PairEntry {
                    lean1: path,
                    ok: false,
                    bake_id: None,
                    error: Some(report::ErrorEntry {
                        code: e.code(),
                        file: e.path(),
                        message: cli::message(e),
                    }),
                });
            }
        }
    }
    if v.json {
        report::print(&report::VerifyReport {
            version: report::VERSION,
            ok: results.len() - failed,
            failed,
            pairs: entries,
        });
    }
    (failed > 0) as u8
}

fn info(args: &InfoArgs) -> u8 {
    let results: Vec<_> = args
        .files
        .iter()
        .map(|p| (p, leanbake::info::info(p)))
        .collect();
    let whole =
        |r: &Result<leanbake::info::Info>| matches!(r, Ok(i) if i.bake == "ok" || i.bake == "none");
    for (path, result) in &results {
        match result {
            Ok(i) if !args.json => println!("{}", info_line(path, i)),
            Err(e) if !args.json => eprintln!("error[{}]: {e}", e.code()),
            _ => {}
        }
    }
    let failed = results.iter().filter(|(_, r)| !whole(r)).count();
    if args.json {
        let files = results
            .iter()
            .map(|(path, result)| report::InfoEntry {
                file: path,
                ok: whole(result),
                info: result.as_ref().ok(),
                error: result.as_ref().err().map(|e| report::ErrorEntry {
                    code: e.code(),
                    file: e.path(),
                    message: cli::message(e),
                }),
            })
            .collect();
        report::print(&report::InfoReport {
            version: report::VERSION,
            ok: results.len() - failed,
            failed,
            files,
        });
    }
    (failed > 0) as u8
}

/// `leanbake gltf`: every asset baked into `--out-dir`; 0 when all baked, 1 otherwise.
/// `--threads`: the size of the pool every bake's work runs on.
fn set_threads(threads: Option<i64>) -> Result<()> {
    let Some(n) = threads else { return Ok(()) };
    if !(1..=MAX_THREADS).contains(&n) {
        return Err(Error::Parameter(format!(
            "--threads {n} must be 1 to {MAX_THREADS}"
        )));
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(n as usize)
        .build_global()
        .map_err(|e| Error::Parameter(format!("--threads: {e}")))
}

fn gltf(args: &GltfArgs) -> Result<u8> {
    set_threads(args.threads)?;
    let opts = leanbake::gltf::GltfOptions {
        zstd: args.zstd,
        memory_budget: memory_budget(args.max_memory)?,
        deny_warnings: args.deny_warnings,
        on_wait: Some(announce_wait),
        skip_unchanged: args.skip_unchanged,
    };
    if let Some(level) = args.zstd.filter(|l| !(1..=22).contains(l)) {
        return Err(Error::Parameter(format!(
            "--zstd {level} is not a zstd level (1 to 22)"
        )));
    }
    // Usage errors before anything is created: two assets of one name, an asset written
    // over itself.
    let outputs: Vec<PathBuf> = args
        .assets
        .iter()
        .map(|a| args.out_dir.join(a.file_name().unwrap_or_default()))
        .collect();
    for (i, o) in outputs.iter().enumerate() {
        if outputs[..i].contains(o) {
            return Err(Error::Parameter(format!(
                "two assets are named {}: their outputs would collide",
                o.file_name().unwrap_or_default().to_string_lossy()
            )));
        }
    }
    let mut named: Vec<(&str, &Path)> = outputs.iter().map(|o| ("asset", o.as_path())).collect();
    named.extend(args.depfile.as_deref().map(|d| ("depfile", d)));
    let inputs: Vec<&Path> = args.assets.iter().map(PathBuf::as_path).collect();
    leanbake::identity::check_distinct(&inputs, &named)?;
    if let Some(depfile) = &args.depfile {
        leanbake::atomic::check_destination(depfile)?;
    }
    if !args.out_dir.is_dir() {
        std::fs::create_dir_all(&args.out_dir)
            .map_err(|e| Error::Io(e).with_path(&args.out_dir))?;
    }
    let results: Vec<_> = args
        .assets
        .iter()
        .map(|a| leanbake::gltf::bake_asset(a, &args.out_dir, &opts))
        .collect();
    let mut failed = 0;
    for (asset, r) in args.assets.iter().zip(&results) {
        match r {
            Ok(rep) if rep.skipped => {
                if !args.quiet {
                    eprintln!(
                        "skipped {}: {} is up to date (bake {})",
                        asset.display(),
                        rep.output.display(),
                        rep.bake_id
                    );
                }
            }
            Ok(rep) => {
                for n in &rep.notes {
                    eprintln!("note: {}: {n}", asset.display());
                }
                if !args.quiet {
                    let materials: usize = rep.bakes.iter().map(|b| b.materials.len()).sum();
                    eprintln!(
                        "baked {} -> {} ({} normal maps for {materials} materials, {} files beside it)",
                        asset.display(),
                        rep.output.display(),
                        rep.bakes.len(),
                        rep.files.len()
                    );
                }
            }
            Err(e) => {
                failed += 1;
                eprintln!("error[{}]: {}", e.code(), cli::describe(e));
            }
        }
    }
    if let Some(depfile) = &args.depfile {
        // Per asset, what its bake read; an asset that failed before saying lists itself.
        let edges: Vec<(Vec<PathBuf>, Vec<PathBuf>)> = outputs
            .iter()
            .zip(&args.assets)
            .zip(&results)
            .map(|((out, asset), r)| {
                let read = match r {
                    Ok(rep) => rep.read.clone(),
                    Err(_) => vec![asset.clone()],
                };
                (vec![out.clone()], read)
            })
            .collect();
        write_depfile(depfile, &edges)?;
    }
    if args.json {
        let assets = args
            .assets
            .iter()
            .zip(&results)
            .map(|(input, r)| report::GltfEntry {
                input,
                ok: r.is_ok(),
                report: r.as_ref().ok(),
                error: r.as_ref().err().map(|e| report::ErrorEntry {
                    code: e.code(),
                    file: e.path(),
                    message: cli::message(e),
                }),
            })
            .collect();
        report::print(&report::GltfBatchReport {
            version: report::VERSION,
            ok: results.len() - failed,
            failed,
            assets,
        });
    }
    Ok((failed > 0) as u8)
}

/// `--max-memory` in bytes (the default budget when not given).
fn memory_budget(mib: Option<i64>) -> Result<u64> {
    match mib {
        None => Ok(bake::DEFAULT_MEMORY_BUDGET),
        Some(m) if m > 0 => Ok((m as u64) << 20),
        Some(m) => Err(Error::Parameter(format!(
            "--max-memory {m} must be a positive number of MiB"
        ))),
    }
}

/// One line a file: what it is, then which bake it belongs to and whether that is whole.
fn info_line(path: &Path, i: &leanbake::info::Info) -> String {
    let levels = if i.full_chain {
        format!("{} levels (full chain)", i.levels)
    } else {
        format!("{} levels (partial chain)", i.levels)
    };
    let compression = i
        .compression
        .as_deref()
        .filter(|c| *c != "uncompressed")
        .map(|c| format!(", {c}"))
        .unwrap_or_default();
    let bake = match (&i.sidecar, i.layout) {
        (Some(side), Some(layout)) => format!(
            "; {} of a {layout} bake, sidecar {}: {}",
            i.role.as_deref().unwrap_or("texture"),
            side.display(),
            i.bake_error.as_deref().unwrap_or("ok")
        ),
        _ => "; no sidecar lists it".to_string(),
    };
    let id = i
        .bake_id
        .as_deref()
        .map(|id| format!(", bake id {id}"))
        .unwrap_or_default();
    format!(
        "{}: {} {} {}x{}, {levels}{compression}{id}{bake}",
        path.display(),
        i.container,
        i.texel,
        i.width,
        i.height
    )
}

/// A Make/Ninja depfile: per edge, its targets and the files it read as prerequisites.
/// Written atomically; the bakes' failures do not stop it.
fn write_depfile(path: &Path, edges: &[(Vec<PathBuf>, Vec<PathBuf>)]) -> Result<()> {
    // Make's escapes: a space or `#` takes a backslash, `$` doubles.
    let esc = |p: &PathBuf| {
        let mut out = String::new();
        for c in p.to_string_lossy().chars() {
            match c {
                ' ' | '#' | '\\' => {
                    out.push('\\');
                    out.push(c)
                }
                '$' => out.push_str("$$"),
                c => out.push(c),
            }
        }
        out
    };
    let mut text = String::new();
    for (targets, read) in edges {
        let targets: Vec<String> = targets.iter().map(esc).collect();
        let read: Vec<String> = read.iter().map(esc).collect();
        text.push_str(&format!("{}: {}\n", targets.join(" "), read.join(" ")));
    }
    let mut staged = leanbake::atomic::Staged::new();
    staged.stage(path, |w| Ok(std::io::Write::write_all(w, text.as_bytes())?))?;
    staged.commit()
}

/// A bake's depfile edges: per job, its textures as targets (build graphs declare them; Ninja
/// refuses a depfile that names an output the edge does not declare, such as the sidecar) and
/// the files it read (the input, and the roughness map where one is the base).
fn bake_edges(jobs: &[Job], roughness_map: Option<&Path>) -> Vec<(Vec<PathBuf>, Vec<PathBuf>)> {
    jobs.iter()
        .map(|j| {
            let mut read = vec![j.input.clone()];
            read.extend(roughness_map.map(Path::to_path_buf));
            (j.outputs.textures().to_vec(), read)
        })
        .collect()
}

fn input_options(a: &InputArgs) -> DecodeOptions {
    DecodeOptions {
        y: if a.y_down {
            YConvention::YDown
        } else {
            YConvention::YUp
        },
        z_min: a.z_min,
        xy_scale: a.normal_scale,
        ..DecodeOptions::default()
    }
}

fn bake_options(args: &BakeArgs) -> Result<BakeOptions> {
    let decode = input_options(&args.input);
    let opts = BakeOptions {
        layout: args.layout,
        roughness: match (args.base_roughness, &args.roughness, &args.orm) {
            (Some(r), _, _) => Some(RoughnessBase::Constant(r)),
            (None, Some(p), _) => Some(RoughnessBase::Map(p.clone())),
            (None, None, Some(p)) => Some(RoughnessBase::Orm(p.clone())),
            (None, None, None) => None,
        },
        decode,
        on_wait: Some(announce_wait),
        memory_budget: memory_budget(args.max_memory)?,
        skip_unchanged: args.skip_unchanged,
        zstd: args.zstd,
        exr_compression: args.exr_compression,
        bc6h_quality: args.bc6h_quality,
        edge: args.input.wrap,
        format: args.format,
        // The roughness export's fourth root magnifies f32's rounding near roughness 0
        // (lean_core::roughness): that layout filters in f64 unless told otherwise.
        precision: args.precision.unwrap_or(match args.layout {
            Layout::Lean | Layout::Clean => Precision::F32,
            Layout::Roughness => Precision::F64,
        }),
        scale: args.scale,
        base_power: args.base_power,
        from_height: args.input.from_height.then_some(args.input.height_scale),
        assume_linear: args.input.assume_linear,
        decode_srgb: args.input.decode_srgb,
        deny_warnings: args.deny_warnings,
    };
    opts.check()?;
    Ok(opts)
}

/// Said when a bake waits for another bake of the same outputs.
fn announce_wait(lock: &Path) {
    eprintln!(
        "note: waiting for another bake of the same outputs to finish (lock {})",
        lock.display()
    );
}

/// Usage errors in the outputs are found before any bake starts (exit 2, nothing written):
/// containers, and destinations (every job's textures and sidecar, the depfile) that are one
/// file or one of the files read (every job's input, the roughness or ORM map), compared by
/// identity across every job.
fn check_outputs(jobs: &[Job], opts: &BakeOptions, depfile: Option<&Path>) -> Result<()> {
    let mut inputs: Vec<&Path> = jobs.iter().map(|j| j.input.as_path()).collect();
    inputs.extend(opts.roughness.as_ref().and_then(|b| b.file()));
    let files: Vec<Vec<(&'static str, PathBuf)>> = jobs.iter().map(|j| j.outputs.files()).collect();
    let mut outputs: Vec<(&str, &Path)> = files
        .iter()
        .flatten()
        .map(|(r, p)| (*r, p.as_path()))
        .collect();
    outputs.extend(depfile.map(|p| ("depfile", p)));
    leanbake::identity::check_distinct(&inputs, &outputs)?;
    for j in jobs {
        j.outputs.containers_for(opts)?;
    }
    Ok(())
}

fn jobs(args: &BakeArgs, opts: &BakeOptions) -> Result<Vec<Job>> {
    if args.ext.is_some() && args.output.is_some() {
        return Err(Error::Parameter(
            "--ext is for --out-dir; with -o the outputs' extensions choose".into(),
        ));
    }
    match (&args.output, &args.out_dir) {
        (Some(paths), None) => {
            if args.inputs.len() != 1 {
                return Err(Error::Parameter(format!(
                    "-o names one bake's outputs, but {} inputs were given (use --out-dir for batches)",
                    args.inputs.len()
                )));
            }
            Ok(vec![Job {
                input: args.inputs[0].clone(),
                outputs: Outputs::new(paths.clone()),
            }])
        }
        (None, Some(dir)) => {
            let c = args.ext.unwrap_or(Container::Dds);
            let jobs: Vec<Job> = args
                .inputs
                .iter()
                .map(|i| Job {
                    input: i.clone(),
                    outputs: Outputs::in_dir(dir, i, c, opts.roles()),
                })
                .collect();
            let mut seen = std::collections::HashSet::new();
            for j in &jobs {
                if !seen.insert(j.outputs.first().to_path_buf()) {
                    return Err(Error::Parameter(format!(
                        "two inputs share the stem of {}: their outputs would collide",
                        j.input.display()
                    )));
                }
            }
            Ok(jobs)
        }
        _ => Err(Error::Parameter(
            "give either -o OUTPUT... (lean1 lean2; normal roughness; clean) or --out-dir DIR"
                .into(),
        )),
    }
}

/// `--out-dir`, made once every usage check has passed (a refused command creates nothing).
fn create_out_dir(args: &BakeArgs) -> Result<()> {
    match &args.out_dir {
        Some(dir) if !dir.is_dir() => {
            std::fs::create_dir_all(dir).map_err(|e| Error::Io(e).with_path(dir))
        }
        _ => Ok(()),
    }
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
                Ok(rep) => report::FileEntry {
                    input: &j.input,
                    ok: true,
                    report: Some(rep),
                    error: None,
                    findings: &rep.findings,
                },
                Err(f) => report::FileEntry {
                    input: &j.input,
                    ok: false,
                    report: None,
                    error: Some(report::ErrorEntry {
                        code: f.error.code(),
                        file: None,
                        message: cli::failure(f),
                    }),
                    findings: &f.findings,
                },
            })
            .collect();
        let report = report::BatchReport {
            version: report::VERSION,
            ok: jobs.len() - failed,
            failed,
            skipped: results
                .iter()
                .filter(|r| r.as_ref().is_ok_and(|r| r.skipped))
                .count(),
            files,
        };
        report::print(&report);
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
        eprintln!(
            "{label}[{}]: {}: {}",
            f.code,
            input.display(),
            cli::finding(f)
        );
    }
    match r {
        Ok(rep) if rep.skipped && !quiet => eprintln!(
            "skipped {}: {} up to date (bake {})",
            input.display(),
            match rep.textures.len() {
                1 => format!("{} is", shown_paths(&rep.textures)),
                _ => format!("{} are", shown_paths(&rep.textures)),
            },
            rep.bake_id
        ),
        Ok(rep) if !quiet => {
            // What the stored data is good for: the pair's scale and s_max, CLEAN's s_max,
            // the roughness's error.
            let storage = match (rep.layout, rep.max_supported_power, rep.max_roughness_error) {
                (Layout::Lean, Some(s), _) => format!("sc {}, s_max {s:.0}", rep.scale),
                (_, Some(s), _) => format!("s_max {s:.0}"),
                (_, None, Some(e)) => format!("roughness within {e:.2e}"),
                (_, None, None) => String::new(),
            };
            let format = match rep.layout {
                Layout::Lean => rep.format.name().to_string(),
                other => format!("{} layout, {}", other.name(), rep.format.name()),
            };
            eprintln!(
                "baked {} -> {} ({}x{}, {} levels, {format}, {storage}) in {:.1} ms",
                input.display(),
                rep.textures
                    .iter()
                    .map(|p| p.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", "),
                rep.width,
                rep.height,
                rep.levels,
                rep.timings.total_ms
            )
        }
        Ok(_) => {}
        Err(f) => {
            let file = f.error.path().unwrap_or(input);
            let shown = format!("{}: {}", file.display(), cli::failure(f));
            eprintln!("error[{}]: {shown}", f.error.code());
        }
    }
}

/// `a and b`, `a`: the textures a message names.
fn shown_paths(paths: &[PathBuf]) -> String {
    let shown: Vec<String> = paths.iter().map(|p| p.display().to_string()).collect();
    match shown.split_last() {
        Some((last, [])) => last.clone(),
        Some((last, rest)) => format!("{} and {last}", rest.join(", ")),
        None => String::new(),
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
            container: args.ext.unwrap_or(Container::Dds),
            roles: opts.roles(),
            pattern,
            recursive: args.recursive,
        }
    } else {
        let job = jobs(args, &opts)?.remove(0);
        check_outputs(std::slice::from_ref(&job), &opts, None)?;
        create_out_dir(args)?;
        WatchTarget::File(job)
    };
    let quiet = args.quiet;
    watch::watch(target, opts, quiet, &mut |input: &PathBuf, r| {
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
        edge: a.input_args.wrap,
        from_height: a
            .input_args
            .from_height
            .then_some(a.input_args.height_scale),
        assume_linear: a.input_args.assume_linear,
        decode_srgb: a.input_args.decode_srgb,
        ..BakeOptions::default()
    };
    opts.check()?;
    if !(a.max_error.is_finite() && a.max_error > 0.0) {
        return Err(Error::Parameter(format!(
            "--max-error {} must be a positive number",
            a.max_error
        )));
    }
    if a.samples == 0 {
        return Err(Error::Parameter("--samples must be at least 1".into()));
    }
    match leanbake::analyze::analyze(&a.input, &opts, a.base_power, a.max_error, a.samples) {
        Ok(report) => {
            if a.json {
                report::print(&report);
            } else {
                print!("{}", leanbake::analyze::to_text(&report, a.levels));
            }
            Ok(0)
        }
        Err(f) => {
            if a.json {
                report::print(&report::AnalyzeFailure {
                    version: report::VERSION,
                    ok: false,
                    input: &a.input,
                    error: report::ErrorEntry {
                        code: f.error.code(),
                        file: None,
                        message: cli::failure(&f),
                    },
                    findings: &f.findings,
                });
            }
            print_result(&a.input, &Err(f), false);
            Ok(1)
        }
    }
}
