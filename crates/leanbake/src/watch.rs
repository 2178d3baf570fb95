//! Watch mode: bake once, then re-bake whenever an input is saved.
//!
//! The parent folder is watched (not the file), and events are matched by path, so every way
//! editors save works: writing in place, writing a temporary and renaming it over the target,
//! and renaming the old file to a backup before writing a new one. Events are debounced, so a
//! burst of writes is one bake. A save that leaves a broken file prints the error and keeps
//! the last good outputs (bakes are atomic); the next good save re-bakes.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::Duration;

use lean_core::{Error, Result};
use notify::RecursiveMode;
use notify_debouncer_full::new_debouncer;

use crate::atomic;
use crate::bake::{self, BakeFailure, BakeOptions, BakeReport, Outputs};
use crate::formats::Container;

/// One input and where it bakes to.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub struct Job {
    pub input: PathBuf,
    pub outputs: Outputs,
}

/// What to watch.
#[derive(Debug, Clone)]
pub enum WatchTarget {
    /// One file with its output pair.
    File(Job),
    /// Every normal map in `dir` (matching `pattern`, if given), baked into `out_dir`.
    Folder {
        dir: PathBuf,
        out_dir: PathBuf,
        container: Container,
        pattern: Option<glob::Pattern>,
    },
}

/// Image extensions a folder watch picks up without a pattern.
const IMAGE_EXTENSIONS: [&str; 7] = ["png", "tga", "tif", "tiff", "jpg", "jpeg", "exr"];

/// Debounce window: editors write in bursts well inside this.
pub const DEBOUNCE: Duration = Duration::from_millis(250);

impl WatchTarget {
    /// The folder to watch.
    fn dir(&self) -> PathBuf {
        match self {
            WatchTarget::File(j) => parent(&j.input),
            WatchTarget::Folder { dir, .. } => dir.clone(),
        }
    }

    /// The job for a changed path, if it is one of ours (and not our own output or a temp).
    fn job_for(&self, path: &Path) -> Option<Job> {
        if atomic::is_temp(path) {
            return None;
        }
        let name = path.file_name()?.to_str()?;
        match self {
            WatchTarget::File(j) => (j.input.file_name()? == path.file_name()?
                && same_dir(&j.input, path))
            .then(|| j.clone()),
            WatchTarget::Folder {
                dir,
                out_dir,
                container,
                pattern,
            } => {
                if !same_dir(&dir.join(name), path)
                    || name.contains(".lean1.")
                    || name.contains(".lean2.")
                    || name.starts_with('.')
                {
                    return None;
                }
                let wanted = match pattern {
                    Some(p) => p.matches(name),
                    None => Path::new(name)
                        .extension()
                        .and_then(|e| e.to_str())
                        .is_some_and(|e| {
                            IMAGE_EXTENSIONS.contains(&e.to_ascii_lowercase().as_str())
                        }),
                };
                wanted.then(|| Job {
                    input: dir.join(name),
                    outputs: Outputs::in_dir(out_dir, Path::new(name), *container),
                })
            }
        }
    }

    /// The jobs that exist now (for the first bake).
    fn initial_jobs(&self) -> Result<Vec<Job>> {
        match self {
            WatchTarget::File(j) => Ok(vec![j.clone()]),
            WatchTarget::Folder { dir, .. } => {
                let mut jobs: Vec<Job> = std::fs::read_dir(dir)
                    .map_err(|e| Error::Io(e).with_path(dir))?
                    .filter_map(|e| e.ok())
                    .filter(|e| e.path().is_file())
                    .filter_map(|e| self.job_for(&e.path()))
                    .collect();
                jobs.sort_by(|a, b| a.input.cmp(&b.input));
                Ok(jobs)
            }
        }
    }
}

fn parent(p: &Path) -> PathBuf {
    match p.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

fn same_dir(a: &Path, b: &Path) -> bool {
    let canon = |p: &Path| std::fs::canonicalize(parent(p)).unwrap_or_else(|_| parent(p));
    canon(a) == canon(b)
}

/// Callback for each finished bake.
pub type OnBake<'a> = dyn FnMut(&PathBuf, &std::result::Result<BakeReport, BakeFailure>) + 'a;

/// Watch until Ctrl-C (SIGINT/SIGTERM). Returns `Ok` on a clean stop.
pub fn watch(
    target: WatchTarget,
    opts: BakeOptions,
    quiet: bool,
    on_bake: &mut OnBake<'_>,
) -> Result<()> {
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        ctrlc::set_handler(move || stop.store(true, Ordering::SeqCst))
            .map_err(|e| Error::Unsupported(format!("cannot install the Ctrl-C handler: {e}")))?;
    }
    let (tx, rx) = mpsc::channel();
    let mut debouncer = new_debouncer(DEBOUNCE, None, tx)
        .map_err(|e| Error::Unsupported(format!("file watcher: {e}")))?;
    let dir = target.dir();
    debouncer
        .watch(&dir, RecursiveMode::NonRecursive)
        .map_err(|e| Error::input("unreadable", format!("cannot watch: {e}")).with_path(&dir))?;

    let mut bake_one = |job: &Job| {
        if !job.input.exists() {
            return; // renamed away mid-save: the new file's event follows
        }
        let r = bake::bake_file(&job.input, &job.outputs, &opts);
        on_bake(&job.input, &r);
    };
    for job in target.initial_jobs()? {
        bake_one(&job);
    }
    if !quiet {
        eprintln!("watching {} (Ctrl-C to stop)", dir.display());
    }
    while !stop.load(Ordering::SeqCst) {
        match rx.recv_timeout(Duration::from_millis(100)) {
            Ok(Ok(events)) => {
                // One bake per job however many events a save produced.
                let jobs: BTreeSet<Job> = events
                    .iter()
                    .filter(|e| !e.kind.is_access())
                    .flat_map(|e| e.paths.iter())
                    .filter_map(|p| target.job_for(p))
                    .collect();
                for job in &jobs {
                    bake_one(job);
                }
            }
            Ok(Err(errors)) => {
                for e in errors {
                    eprintln!("warning[watch]: {}: {e}", dir.display());
                }
            }
            Err(mpsc::RecvTimeoutError::Timeout) => {}
            Err(mpsc::RecvTimeoutError::Disconnected) => break,
        }
    }
    if !quiet {
        eprintln!("stopped watching {}", dir.display());
    }
    Ok(())
}
