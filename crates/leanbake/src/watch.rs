//! Watch mode: bake once, then re-bake whenever an input is saved.
//!
//! The parent folder is watched (not the file), and events are matched by path, so every way
//! editors save works: writing in place, writing a temporary and renaming it over the target,
//! and renaming the old file to a backup before writing a new one. A save is baked once it
//! has settled ([`crate::settle`]): 30 ms after the writer closed the file or renamed it into
//! place, so that a burst of saves is one bake, or 250 ms after the last write where the
//! file says nothing of being finished. A save that leaves a broken file prints the error and keeps
//! the last good outputs (bakes are atomic); the next good save re-bakes.
//!
//! Hostile circumstances: two inputs that would bake to the same outputs (`x.png` and
//! `x.tga`) are reported and neither is baked until one goes; a file that is not a regular
//! file (a FIFO named `*.png`) is refused at once by the bake and the watch goes on; the
//! watched folder renamed away or deleted is reported, and watched again (all of it baked)
//! when a folder of that name is back. Ctrl-C is answered within 100 ms, between bakes.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::Duration;

use lean_core::{Error, Result};
use notify::{RecursiveMode, Watcher};

use crate::bake::{self, BakeFailure, BakeOptions, BakeReport, Outputs};
use crate::settle::Settle;
use crate::{atomic, identity};
use lean_core::layout::Layout;
use lean_format::Container;

/// A file a folder watch does not bake, and why.
type Skipped = (PathBuf, String);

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
    /// Every normal map in `dir` (matching `pattern`, if given), baked into `out_dir`; with
    /// `recursive`, in its subfolders too, baked into the same subfolders of `out_dir`.
    Folder {
        dir: PathBuf,
        out_dir: PathBuf,
        container: Container,
        /// The roles of the outputs: they name them (`<stem>.<role>.<ext>`).
        roles: &'static [&'static str],
        pattern: Option<glob::Pattern>,
        recursive: bool,
    },
}

/// Subfolder depth a recursive watch descends to.
const MAX_DEPTH: usize = 32;

/// Image extensions a folder watch picks up without a pattern.
const IMAGE_EXTENSIONS: [&str; 7] = ["png", "tga", "tif", "tiff", "jpg", "jpeg", "exr"];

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
        match self.pick(path, &[]) {
            Pick::Bake(job) => Some(job),
            Pick::Skip(_) | Pick::Ignore => None,
        }
    }

    /// What a folder watch does with `path`: bake it, skip it with a reason worth saying (a
    /// name of the kind baked that it will not bake), or ignore it (not an input at all).
    /// `deps` are the files every bake reads beside its input (the roughness or ORM map).
    fn pick(&self, path: &Path, deps: &[identity::FileKey]) -> Pick {
        if atomic::is_temp(path) {
            return Pick::Ignore;
        }
        let Some(name) = path.file_name().and_then(|n| n.to_str()) else {
            return Pick::Ignore;
        };
        let Some(job) = self.job_named(path, name) else {
            return Pick::Ignore;
        };
        let WatchTarget::Folder {
            out_dir,
            container,
            roles,
            pattern,
            ..
        } = self
        else {
            return Pick::Bake(job);
        };
        let key = identity::FileKey::of(path);
        if deps.iter().any(|d| d.same(&key)) {
            return Pick::Skip(
                "it is the base roughness every bake reads, not a normal map".into(),
            );
        }
        // What this watch writes is never baked, whatever the pattern (a folder baked into
        // itself would bake forever).
        let ext = container.extension();
        let written = roles.iter().any(|role| {
            name.ends_with(&format!(".{role}.{ext}"))
                || name.ends_with(&format!(".{role}.{ext}.json"))
        });
        if written && inside(path, out_dir) {
            return Pick::Skip(format!(
                "its name is one this watch writes into {}",
                out_dir.display()
            ));
        }
        // Without a pattern, names of any layout's outputs are not taken for normal maps; an
        // explicit pattern says what is one.
        let output_role = Layout::ALL
            .iter()
            .flat_map(|l| l.role_sets().iter().copied().flatten())
            .find(|role| name.contains(&format!(".{role}.")));
        match (pattern, output_role) {
            (None, Some(role)) => Pick::Skip(format!(
                "'.{role}.' in its name marks a baked output (give --pattern to bake such names)"
            )),
            _ => Pick::Bake(job),
        }
    }

    /// The job a path would be, by folder, name and pattern alone.
    fn job_named(&self, path: &Path, name: &str) -> Option<Job> {
        match self {
            WatchTarget::File(j) => (j.input.file_name()? == path.file_name()?
                && same_dir(&j.input, path))
            .then(|| j.clone()),
            WatchTarget::Folder {
                dir,
                out_dir,
                container,
                roles,
                pattern,
                recursive,
            } => {
                let sub = relative_folder(dir, path, *recursive)?;
                if name.starts_with('.') {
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
                    input: dir.join(&sub).join(name),
                    outputs: Outputs::in_dir(
                        &out_dir.join(&sub),
                        Path::new(name),
                        *container,
                        roles,
                    ),
                })
            }
        }
    }

    /// The jobs that exist now (for the first bake, and when the folder comes back), and the
    /// files skipped with their reasons.
    fn initial_jobs(&self, deps: &[identity::FileKey]) -> Result<(Vec<Job>, Vec<Skipped>)> {
        match self {
            WatchTarget::File(j) => Ok((vec![j.clone()], Vec::new())),
            WatchTarget::Folder { dir, recursive, .. } => {
                let mut files = Vec::new();
                list_files(dir, if *recursive { MAX_DEPTH } else { 0 }, &mut files)?;
                let (mut jobs, mut skipped) = (Vec::new(), Vec::new());
                for p in files {
                    match self.pick(&p, deps) {
                        Pick::Bake(job) => jobs.push(job),
                        Pick::Skip(why) => skipped.push((p, why)),
                        Pick::Ignore => {}
                    }
                }
                jobs.sort_by(|a, b| a.input.cmp(&b.input));
                skipped.sort();
                Ok((jobs, skipped))
            }
        }
    }

    /// Other inputs beside `job`'s that bake to the same outputs (`x.png` and `x.tga`).
    fn rivals(&self, job: &Job) -> Vec<PathBuf> {
        if matches!(self, WatchTarget::File(_)) {
            return Vec::new();
        }
        let mut files = Vec::new();
        let _ = list_files(&parent(&job.input), 0, &mut files);
        let mut rivals: Vec<PathBuf> = files
            .into_iter()
            .filter(|p| p.file_name() != job.input.file_name())
            .filter(|p| self.job_for(p).is_some_and(|j| j.outputs == job.outputs))
            .collect();
        rivals.sort();
        rivals
    }
}

/// What a folder watch does with a file ([`WatchTarget::pick`]).
enum Pick {
    Bake(Job),
    Skip(String),
    Ignore,
}

/// Whether `path` is in `dir` or below it (links resolved).
fn inside(path: &Path, dir: &Path) -> bool {
    let canon = |p: &Path| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf());
    canon(&parent(path)).starts_with(canon(dir))
}

/// The folder of `path` relative to `dir` (empty for `dir` itself): `None` when `path` is
/// not inside `dir`, or is in a subfolder and the watch is not recursive.
fn relative_folder(dir: &Path, path: &Path, recursive: bool) -> Option<PathBuf> {
    let canon = |p: &Path| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf());
    let (root, folder) = (canon(dir), canon(&parent(path)));
    let sub = folder.strip_prefix(&root).ok()?;
    let hidden = sub
        .components()
        .any(|c| c.as_os_str().to_string_lossy().starts_with('.'));
    let depth = sub.components().count();
    (!hidden && (depth == 0 || (recursive && depth <= MAX_DEPTH))).then(|| sub.to_path_buf())
}

/// The regular files in `dir` (following links to files), and in its subfolders down to
/// `depth` more levels (not following links to folders, so no loop).
fn list_files(dir: &Path, depth: usize, out: &mut Vec<PathBuf>) -> Result<()> {
    for entry in std::fs::read_dir(dir)
        .map_err(|e| Error::Io(e).with_path(dir))?
        .flatten()
    {
        let path = entry.path();
        let is_dir = entry.file_type().is_ok_and(|t| t.is_dir());
        if is_dir {
            let hidden = entry.file_name().to_string_lossy().starts_with('.');
            if depth > 0 && !hidden {
                let _ = list_files(&path, depth - 1, out);
            }
        } else if path.is_file() {
            out.push(path);
        }
    }
    Ok(())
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

/// The identity of a folder: it changes when the folder is renamed away and another takes
/// its name.
fn folder_id(dir: &Path) -> Option<(u64, u64)> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        std::fs::metadata(dir)
            .ok()
            .filter(|m| m.is_dir())
            .map(|m| (m.dev(), m.ino()))
    }
    #[cfg(not(unix))]
    {
        dir.is_dir().then_some((0, 0))
    }
}

/// How often the watched folder's identity is looked at.
const FOLDER_CHECK: Duration = Duration::from_millis(500);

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
    let mut watcher = notify::recommended_watcher(move |event| {
        let _ = tx.send(event);
    })
    .map_err(|e| Error::Unsupported(format!("file watcher: {e}")))?;
    let dir = target.dir();
    let mode = match target {
        WatchTarget::Folder {
            recursive: true, ..
        } => RecursiveMode::Recursive,
        _ => RecursiveMode::NonRecursive,
    };
    watcher
        .watch(&dir, mode)
        .map_err(|e| Error::input("unreadable", format!("cannot watch: {e}")).with_path(&dir))?;
    // Every file a bake reads is watched: the roughness or ORM map may live elsewhere.
    let deps: Vec<PathBuf> = opts
        .roughness
        .as_ref()
        .and_then(|b| b.file())
        .map(Path::to_path_buf)
        .into_iter()
        .collect();
    let dep_keys: Vec<identity::FileKey> = deps.iter().map(|d| identity::FileKey::of(d)).collect();
    for dep in &deps {
        let folder = parent(dep);
        let covered = match mode {
            RecursiveMode::Recursive => inside(dep, &dir),
            RecursiveMode::NonRecursive => same_dir(dep, &dir.join("x")),
        };
        if !covered {
            watcher
                .watch(&folder, RecursiveMode::NonRecursive)
                .map_err(|e| {
                    Error::input("unreadable", format!("cannot watch: {e}")).with_path(&folder)
                })?;
        }
    }
    let is_dep = |p: &Path| {
        let key = identity::FileKey::of(p);
        dep_keys.iter().any(|d| d.same(&key))
    };
    let mut said = BTreeSet::new();
    let mut say_skipped = |skipped: Vec<Skipped>| {
        for (path, why) in skipped {
            if !quiet && said.insert(path.clone()) {
                eprintln!("note: skipping {}: {why}", path.display());
            }
        }
    };

    let mut bake_one = |job: &Job| {
        if !job.input.exists() {
            return; // renamed away mid-save: the new file's event follows
        }
        let rivals = target.rivals(job);
        if !rivals.is_empty() {
            let names: Vec<String> = rivals.iter().map(|p| p.display().to_string()).collect();
            eprintln!(
                "error[collision]: {}: {} would bake to the same outputs ({}); neither is baked until one is renamed or removed",
                job.input.display(),
                names.join(", "),
                job.outputs.first().display()
            );
            return;
        }
        if let Some(out_dir) = job.outputs.first().parent() {
            let _ = std::fs::create_dir_all(out_dir);
        }
        let r = bake::bake_file(&job.input, &job.outputs, &opts);
        on_bake(&job.input, &r);
    };
    let (jobs, skipped) = target.initial_jobs(&dep_keys)?;
    say_skipped(skipped);
    for job in jobs {
        bake_one(&job);
    }
    if !quiet {
        eprintln!("watching {} (Ctrl-C to stop)", dir.display());
    }
    let mut attached = folder_id(&dir);
    let mut last_check = std::time::Instant::now();
    let mut settle = Settle::default();
    while !stop.load(Ordering::SeqCst) {
        // Ctrl-C is looked at every 100 ms at most; a settling save wakes the loop sooner.
        let now = std::time::Instant::now();
        let wait = settle.next_in(now).map_or(Duration::from_millis(100), |d| {
            d.min(Duration::from_millis(100))
        });
        match rx.recv_timeout(wait) {
            Ok(Ok(event)) if attached.is_some() => {
                settle.note(&event, std::time::Instant::now());
                // Take every event already queued before looking for settled saves.
                while let Ok(more) = rx.try_recv() {
                    match more {
                        Ok(event) => settle.note(&event, std::time::Instant::now()),
                        Err(e) => eprintln!("warning[watch]: {}: {e}", dir.display()),
                    }
                }
            }
            Ok(Ok(_)) => {}
            Ok(Err(e)) => eprintln!("warning[watch]: {}: {e}", dir.display()),
            Err(mpsc::RecvTimeoutError::Timeout) => {}
            Err(mpsc::RecvTimeoutError::Disconnected) => break,
        }
        let settled = settle.take_settled(std::time::Instant::now());
        if !settled.is_empty() && attached.is_some() {
            // One bake per job however many events a save produced; a saved dependency
            // re-bakes every job.
            let mut jobs = BTreeSet::new();
            if settled.iter().any(|p| is_dep(p)) {
                let (all, _) = target.initial_jobs(&dep_keys).unwrap_or_default();
                jobs.extend(all);
            }
            for p in &settled {
                match target.pick(p, &dep_keys) {
                    Pick::Bake(job) => {
                        jobs.insert(job);
                    }
                    Pick::Skip(why) => say_skipped(vec![(p.clone(), why)]),
                    Pick::Ignore => {}
                }
            }
            for job in &jobs {
                if stop.load(Ordering::SeqCst) {
                    break;
                }
                bake_one(job);
            }
        }
        if last_check.elapsed() < FOLDER_CHECK {
            continue;
        }
        last_check = std::time::Instant::now();
        let now = folder_id(&dir);
        if now == attached {
            continue;
        }
        // The folder went (renamed away, deleted) or another took its name: the old watch
        // follows the old folder, so it is dropped, and a folder of that name is watched anew.
        let _ = watcher.unwatch(&dir);
        if attached.is_some() {
            eprintln!(
                "warning[watch]: {}: the watched folder is gone; waiting for it to come back",
                dir.display()
            );
        }
        attached = None;
        if now.is_some() && watcher.watch(&dir, mode).is_ok() {
            attached = now;
            eprintln!("note: {} is back; watching it again", dir.display());
            let (jobs, skipped) = target.initial_jobs(&dep_keys).unwrap_or_default();
            say_skipped(skipped);
            for job in jobs {
                bake_one(&job);
            }
        }
    }
    if !quiet {
        eprintln!("stopped watching {}", dir.display());
    }
    Ok(())
}
