//! Outputs are written to a temporary file in the destination's folder and renamed over the
//! destination only when everything succeeded, so a failed bake never leaves a partial file
//! and never destroys the previous good one.
//!
//! Temporaries are named `.leanbake-tmp-PID-N` (short, whatever the destination's name, so a
//! 250-byte output name still has a temporary name within 255). A process killed mid-bake
//! leaves its temporaries behind; the next bake into the same folder removes those of
//! processes that no longer run ([`remove_stale`]).

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use lean_core::{Error, Result};
use lean_format::io::WRITE_BUFFER;

static COUNTER: AtomicU64 = AtomicU64::new(0);

/// Marker in every temporary file name (the watcher ignores such files).
pub const TEMP_MARKER: &str = ".leanbake-tmp";

/// Refuse a destination that a rename cannot replace with a file: one in a folder that does
/// not exist, an existing folder (or anything but a file or a link). Checked before anything
/// is created (the lock file included), when the temporary is created and again before the
/// first rename, so a bake that cannot commit fails with the previous outputs whole.
pub fn check_destination(dest: &Path) -> Result<()> {
    let dir = folder_of(dest);
    if !dir.is_dir() {
        return Err(Error::input("unwritable", "the output folder does not exist").with_path(dir));
    }
    // A name the file system cannot hold fails its rename, after earlier renames replaced
    // files: refuse it before anything is created.
    let name_len = dest.file_name().map_or(0, |n| n.len());
    let name_max = name_max(dir);
    if name_len > name_max {
        return Err(Error::input(
            "unwritable",
            format!("the file name is {name_len} bytes, over this folder's limit of {name_max}"),
        )
        .with_path(dest));
    }
    if dest.as_os_str().len() >= PATH_MAX {
        return Err(Error::input(
            "unwritable",
            format!("the path is over the system's limit of {PATH_MAX} bytes"),
        )
        .with_path(dest));
    }
    match std::fs::symlink_metadata(dest) {
        Ok(m) if m.is_dir() => Err(Error::input(
            "unwritable",
            "the output is an existing folder, not a file",
        )
        .with_path(dest)),
        Ok(m) if !(m.is_file() || m.file_type().is_symlink()) => Err(Error::input(
            "unwritable",
            "the output exists and is not a regular file",
        )
        .with_path(dest)),
        _ => Ok(()),
    }
}

/// The longest path a system call takes (Linux's `PATH_MAX`, with its terminating zero).
const PATH_MAX: usize = 4096;

/// The longest file name `dir`'s file system holds (255 where it cannot say).
fn name_max(dir: &Path) -> usize {
    #[cfg(unix)]
    {
        use std::os::unix::ffi::OsStrExt;
        if let Ok(c) = std::ffi::CString::new(dir.as_os_str().as_bytes()) {
            // SAFETY: a valid NUL-terminated path; pathconf only reads it.
            let n = unsafe { libc::pathconf(c.as_ptr(), libc::_PC_NAME_MAX) };
            if n > 0 {
                return n as usize;
            }
        }
    }
    255
}

/// The folder `dest` is in (`.` for a bare file name).
pub(crate) fn folder_of(dest: &Path) -> &Path {
    dest.parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
}

/// Remove the temporaries in `dir` left by processes that no longer run (killed mid-bake).
/// Those of running processes, this one included, are left alone. Returns how many went.
pub fn remove_stale(dir: &Path) -> usize {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return 0;
    };
    let mut removed = 0;
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(pid) = name.to_str().and_then(temp_owner) else {
            continue;
        };
        if !process_runs(pid) && std::fs::remove_file(entry.path()).is_ok() {
            removed += 1;
        }
    }
    removed
}

/// The process id in a temporary's name: `.leanbake-tmp-PID-N`, or the older
/// `.NAME.leanbake-tmp-PID-N`.
fn temp_owner(name: &str) -> Option<u32> {
    let (_, rest) = name.split_once(TEMP_MARKER)?;
    let mut parts = rest.strip_prefix('-')?.split('-');
    let pid = parts.next()?.parse().ok()?;
    parts.next()?.parse::<u64>().ok()?;
    parts.next().is_none().then_some(pid)
}

/// Whether a process with this id runs (on this machine).
fn process_runs(pid: u32) -> bool {
    if pid == std::process::id() {
        return true;
    }
    #[cfg(unix)]
    {
        // SAFETY: signal 0 sends nothing; it only asks whether the process exists.
        let rc = unsafe { libc::kill(pid as libc::pid_t, 0) };
        // EPERM: it exists but belongs to someone else.
        rc == 0 || std::io::Error::last_os_error().raw_os_error() == Some(libc::EPERM)
    }
    #[cfg(not(unix))]
    {
        true // no cheap test: keep everything
    }
}

/// True for paths this module creates as temporaries.
pub fn is_temp(path: &Path) -> bool {
    path.file_name()
        .and_then(|n| n.to_str())
        .is_some_and(|n| n.contains(TEMP_MARKER))
}

/// A set of files staged side by side and committed together.
#[derive(Default)]
pub struct Staged {
    files: Vec<(PathBuf, PathBuf)>,
    committed: bool,
}

impl Staged {
    pub fn new() -> Self {
        Self::default()
    }

    /// Stage `dest`: `fill` writes its content into a temporary beside it.
    pub fn stage<T>(
        &mut self,
        dest: &Path,
        fill: impl FnOnce(&mut BufWriter<File>) -> Result<T>,
    ) -> Result<T> {
        let mut w = self.create(dest)?;
        let result = fill(&mut w).and_then(|v| {
            w.flush()?;
            Ok(v)
        });
        result.map_err(|e| e.with_path(dest))
    }

    /// Stage two files filled together (a writer that streams both at once); errors the fill
    /// does not attribute itself are reported against `a`.
    pub fn stage_pair<T>(
        &mut self,
        a: &Path,
        b: &Path,
        fill: impl FnOnce(&mut BufWriter<File>, &mut BufWriter<File>) -> Result<T>,
    ) -> Result<T> {
        let files = [self.create_file(a)?, self.create_file(b)?];
        Self::fill_pair((a, b), files, fill)
    }

    /// [`Staged::stage_pair`] into two temporaries already created ([`Staged::create_file`],
    /// then written in part at offsets).
    pub fn fill_pair<T>(
        (a, b): (&Path, &Path),
        [fa, fb]: [File; 2],
        fill: impl FnOnce(&mut BufWriter<File>, &mut BufWriter<File>) -> Result<T>,
    ) -> Result<T> {
        let mut wa = BufWriter::with_capacity(WRITE_BUFFER, fa);
        let mut wb = BufWriter::with_capacity(WRITE_BUFFER, fb);
        let result = fill(&mut wa, &mut wb).and_then(|v| {
            wa.flush().map_err(|e| Error::Io(e).with_path(a))?;
            wb.flush().map_err(|e| Error::Io(e).with_path(b))?;
            Ok(v)
        });
        result.map_err(|e| e.with_path(a))
    }

    /// Stage two files at once, one thread each (for writers whose cost is the copy into
    /// the page cache): `fill_a` writes `a`, `fill_b` writes `b`. If either fails, neither is
    /// kept (a set dropped uncommitted removes its temporaries).
    pub fn stage_parallel(
        &mut self,
        (a, fill_a): (
            &Path,
            impl FnOnce(&mut BufWriter<File>) -> Result<()> + Send,
        ),
        (b, fill_b): (
            &Path,
            impl FnOnce(&mut BufWriter<File>) -> Result<()> + Send,
        ),
    ) -> Result<()> {
        fn one(
            dest: &Path,
            fill: impl FnOnce(&mut BufWriter<File>) -> Result<()>,
        ) -> Result<Staged> {
            let mut s = Staged::new();
            s.stage(dest, fill)?;
            Ok(s)
        }
        let (first, second) = rayon::join(|| one(a, fill_a), || one(b, fill_b));
        let (first, second) = (first?, second?);
        self.absorb(first);
        self.absorb(second);
        Ok(())
    }

    fn create(&mut self, dest: &Path) -> Result<BufWriter<File>> {
        Ok(BufWriter::with_capacity(
            WRITE_BUFFER,
            self.create_file(dest)?,
        ))
    }

    /// Create the temporary for `dest` and register it (so Drop removes it if anything fails
    /// before the commit). For writers that fill it other than front to back.
    pub fn create_file(&mut self, dest: &Path) -> Result<File> {
        check_destination(dest)?;
        let dir = folder_of(dest);
        let tmp = dir.join(format!(
            "{TEMP_MARKER}-{}-{}",
            std::process::id(),
            COUNTER.fetch_add(1, Ordering::Relaxed)
        ));
        let file = File::create(&tmp).map_err(|e| Error::Io(e).with_path(dest));
        if file.is_ok() {
            self.files.push((tmp, dest.to_path_buf()));
        }
        file
    }

    /// Take over the files another set staged (committed or dropped together with these).
    pub fn absorb(&mut self, mut other: Staged) {
        self.files.append(&mut other.files);
    }

    /// The temporary that holds `dest`'s content until the commit.
    pub fn temporary(&self, dest: &Path) -> Option<&Path> {
        self.files
            .iter()
            .find(|(_, d)| d == dest)
            .map(|(t, _)| t.as_path())
    }

    /// Rename every temporary over its destination, in the order staged. Every destination
    /// is checked first, so what can be known to fail fails before anything is replaced.
    pub fn commit(mut self) -> Result<()> {
        for (_, dest) in &self.files {
            check_destination(dest)?;
        }
        for (tmp, dest) in &self.files {
            std::fs::rename(tmp, dest).map_err(|e| Error::Io(e).with_path(dest))?;
        }
        self.committed = true;
        Ok(())
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        if !self.committed {
            for (tmp, _) in &self.files {
                let _ = std::fs::remove_file(tmp);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn entries(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn a_failed_pair_leaves_the_previous_files_and_no_temporaries() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a.dds"), dir.path().join("b.dds"));
        std::fs::write(&a, b"old a").unwrap();
        std::fs::write(&b, b"old b").unwrap();
        let mut s = Staged::new();
        let r: Result<()> = s.stage_pair(&a, &b, |wa, wb| {
            wa.write_all(b"half of a new")?;
            wb.write_all(b"half of b new")?;
            Err(Error::Io(std::io::Error::other("disk full")).with_path(&b))
        });
        let e = r.unwrap_err();
        assert!(e.to_string().contains("b.dds"), "{e}");
        drop(s);
        assert_eq!(entries(dir.path()), ["a.dds", "b.dds"]);
        assert_eq!(std::fs::read(&a).unwrap(), b"old a");
        assert_eq!(std::fs::read(&b).unwrap(), b"old b");
    }

    #[test]
    fn a_committed_pair_replaces_both_files() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a.dds"), dir.path().join("b.dds"));
        std::fs::write(&a, b"old a").unwrap();
        let mut s = Staged::new();
        let n = s
            .stage_pair(&a, &b, |wa, wb| {
                wa.write_all(b"new a")?;
                wb.write_all(b"new b")?;
                Ok(7)
            })
            .unwrap();
        assert_eq!(n, 7);
        s.commit().unwrap();
        assert_eq!(entries(dir.path()), ["a.dds", "b.dds"]);
        assert_eq!(std::fs::read(&a).unwrap(), b"new a");
        assert_eq!(std::fs::read(&b).unwrap(), b"new b");
    }
}
