//! Bakes of the same outputs take turns: each holds an advisory lock (`flock` on Unix,
//! `LockFileEx` on Windows, through `std::fs::File::lock`) on a small lock file beside each
//! output texture for the whole bake, so two processes (a watcher and a manual bake, two CI
//! jobs) can never interleave their renames. The OS releases the lock when the process dies,
//! however it dies. Lock files stay (empty, hidden): removing one while another process waits
//! on it would let a third lock a new file of the same name.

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
    _files: Vec<File>,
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
        let mut files = Vec::with_capacity(paths.len());
        for path in &paths {
            let file = OpenOptions::new()
                .create(true)
                .truncate(false)
                .write(true)
                .open(path)
                .map_err(|e| {
                    Error::input("unwritable", format!("cannot create the lock file: {e}"))
                        .with_path(path)
                })?;
            loop {
                match file.try_lock() {
                    Ok(()) => break,
                    Err(TryLockError::WouldBlock) => {
                        if !warned && start.elapsed() >= QUIET_WAIT {
                            warned = true;
                            on_wait(path);
                        }
                        std::thread::sleep(Duration::from_millis(20));
                    }
                    Err(TryLockError::Error(e)) => {
                        return Err(Error::input(
                            "unwritable",
                            format!("cannot lock the outputs: {e}"),
                        )
                        .with_path(path));
                    }
                }
            }
            files.push(file);
        }
        Ok(Self { _files: files })
    }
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
}
