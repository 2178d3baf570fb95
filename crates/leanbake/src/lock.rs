//! Bakes of the same outputs take turns: each holds an advisory lock (`flock` on Unix,
//! `LockFileEx` on Windows, through `std::fs::File::lock`) on a small lock file beside each
//! output texture for the whole bake, so two processes (a watcher and a manual bake, two CI
//! jobs) can never interleave their renames. The OS releases the lock when the process dies,
//! however it dies. On Unix a bake removes its lock files before it lets go of them, so
//! nothing stays beside the outputs; a waiting bake that then gets the lock on the removed
//! file sees that the name no longer leads to it and starts again on the name, so only the
//! file the name leads to is ever held. Elsewhere lock files stay (empty, hidden): a file
//! removed while another process has it open keeps its name there until it is closed.

use std::fs::{File, OpenOptions, TryLockError};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use lean_core::{Error, Result};

/// Prefix of every lock file's name.
pub const LOCK_PREFIX: &str = ".leanbake-lock-";

/// How long a bake waits quietly before saying it waits.
pub const QUIET_WAIT: Duration = Duration::from_secs(1);

/// Locks held until dropped.
#[derive(Debug)]
pub struct OutputLock {
    files: Vec<(PathBuf, File)>,
}

/// The lock file of an output: in its folder, named by a hash of its name, so that the name
/// stays short whatever the output's length (file names end at 255 bytes).
pub fn lock_path(output: &Path) -> PathBuf {
    let name = output.file_name().unwrap_or_default();
    let hash = xxhash_rust::xxh3::xxh3_64(name.as_encoded_bytes());
    output.with_file_name(format!("{LOCK_PREFIX}{hash:016x}"))
}

impl OutputLock {
    /// Lock every output in `outputs` (in one global order, so two bakes naming the same
    /// files in another order cannot deadlock). `on_wait` is called once if the locks are not
    /// all had within [`QUIET_WAIT`].
    pub fn acquire(outputs: &[&Path], mut on_wait: impl FnMut(&Path)) -> Result<Self> {
        let mut paths: Vec<PathBuf> = outputs.iter().map(|p| lock_path(p)).collect();
        let canon = |p: &PathBuf| {
            let dir = p.parent().and_then(|d| std::fs::canonicalize(d).ok());
            (dir, p.file_name().map(|n| n.to_os_string()))
        };
        paths.sort_by_key(canon);
        paths.dedup_by(|a, b| canon(a) == canon(b));
        let start = Instant::now();
        let mut warned = false;
        // Held as they come, so a failure part way lets go of (and removes) those had.
        let mut held = Self {
            files: Vec::with_capacity(paths.len()),
        };
        for path in paths {
            let file = loop {
                let file = lock_file(&path, || {
                    if !warned && start.elapsed() >= QUIET_WAIT {
                        warned = true;
                        on_wait(&path);
                    }
                })?;
                // The holder before removed the file just before letting go: this lock is on
                // a file no name leads to, and a third bake may hold the one that does now.
                if names_it(&path, &file) {
                    break file;
                }
            };
            held.files.push((path, file));
        }
        Ok(held)
    }
}

impl Drop for OutputLock {
    fn drop(&mut self) {
        // Removed while still held, so no bake can lock the file under this name after it.
        #[cfg(unix)]
        for (path, _) in &self.files {
            let _ = std::fs::remove_file(path);
        }
        self.files.clear();
    }
}

/// The lock file at `path`, created if need be and locked; `waiting` is called every time
/// the lock is found held.
fn lock_file(path: &Path, mut waiting: impl FnMut()) -> Result<File> {
    let file = OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(path)
        .map_err(|e| {
            Error::input("unwritable", format!("cannot create the lock file: {e}")).with_path(path)
        })?;
    loop {
        match file.try_lock() {
            Ok(()) => return Ok(file),
            Err(TryLockError::WouldBlock) => {
                waiting();
                std::thread::sleep(Duration::from_millis(20));
            }
            Err(TryLockError::Error(e)) => {
                return Err(
                    Error::input("unwritable", format!("cannot lock the outputs: {e}"))
                        .with_path(path),
                );
            }
        }
    }
}

/// Whether `path` still leads to the open `file` (the same device and inode).
#[cfg(unix)]
fn names_it(path: &Path, file: &File) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (std::fs::metadata(path), file.metadata()) {
        (Ok(named), Ok(held)) => (named.dev(), named.ino()) == (held.dev(), held.ino()),
        _ => false,
    }
}

/// Lock files are never removed here, so the name always leads to the file.
#[cfg(not(unix))]
fn names_it(_: &Path, _: &File) -> bool {
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_lock_waits_until_the_first_is_dropped() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a.dds"), dir.path().join("b.dds"));
        let first = OutputLock::acquire(&[&a, &b], |_| panic!("nothing holds it")).unwrap();
        let waited = std::sync::atomic::AtomicBool::new(false);
        std::thread::scope(|s| {
            let h = s.spawn(|| {
                // Named in the other order: the same locks, no deadlock.
                OutputLock::acquire(&[&b, &a], |_| {
                    waited.store(true, std::sync::atomic::Ordering::SeqCst)
                })
                .unwrap()
            });
            std::thread::sleep(QUIET_WAIT + Duration::from_millis(300));
            assert!(
                !h.is_finished(),
                "the second lock was had while the first was held"
            );
            drop(first);
            h.join().unwrap();
        });
        assert!(waited.into_inner(), "the wait was not announced");
        let name = lock_path(&dir.path().join("x".repeat(250)))
            .file_name()
            .unwrap()
            .len();
        assert!(name < 40, "lock file names stay short: {name}");
    }

    /// Lock files removed on release: many holders in turn, never two at once (each lock
    /// is its own open file, as in separate processes), and no file left at the end.
    #[cfg(unix)]
    #[test]
    fn removed_lock_files_are_never_held_twice_and_do_not_stay() {
        use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering::SeqCst};
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("a.dds");
        let (inside, turns) = (AtomicBool::new(false), AtomicUsize::new(0));
        std::thread::scope(|s| {
            for _ in 0..4 {
                s.spawn(|| {
                    for _ in 0..60 {
                        let lock = OutputLock::acquire(&[&out], |_| {}).unwrap();
                        assert!(!inside.swap(true, SeqCst), "two holders at once");
                        std::thread::sleep(Duration::from_millis(1));
                        inside.store(false, SeqCst);
                        turns.fetch_add(1, SeqCst);
                        drop(lock);
                    }
                });
            }
        });
        assert_eq!(turns.into_inner(), 240);
        let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert!(left.is_empty(), "left behind: {left:?}");
    }
}
