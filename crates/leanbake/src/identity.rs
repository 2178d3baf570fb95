//! Files compared by identity, not by spelling: `a.dds`, `./a.dds`, `sub/../a.dds`, a
//! symbolic link to it and a second hard link are all one file. A bake that would write over
//! one of its inputs, or write two of its outputs to one file, is refused before anything is
//! created.

use std::ffi::OsString;
use std::path::{Path, PathBuf};

use lean_core::{Error, Result};

/// What makes two paths the same file.
#[derive(Debug, Clone)]
pub struct FileKey {
    /// The folder (symbolic links and `..` resolved) and the name in it.
    place: (PathBuf, OsString),
    /// Device and inode, where the file exists (links to one file share them).
    inode: Option<(u64, u64)>,
}

impl FileKey {
    /// The key of `path`, which need not exist (an output still to be written).
    pub fn of(path: &Path) -> Self {
        // A path that names an existing file: resolve it whole (its links included), so an
        // input reached through a link has the place of the file it reads.
        let resolved = std::fs::canonicalize(path).ok().filter(|p| p.is_file());
        let place = match resolved.as_deref().and_then(split) {
            Some(place) => place,
            None => {
                let name = path.file_name().map(OsString::from).unwrap_or_default();
                let dir = match path.parent() {
                    Some(d) if !d.as_os_str().is_empty() => d,
                    _ => Path::new("."),
                };
                let dir = std::fs::canonicalize(dir)
                    .or_else(|_| std::path::absolute(dir))
                    .unwrap_or_else(|_| dir.to_path_buf());
                (dir, name)
            }
        };
        Self {
            place,
            inode: inode(path),
        }
    }

    /// True when both keys name one file.
    pub fn same(&self, other: &FileKey) -> bool {
        self.place == other.place || (self.inode.is_some() && self.inode == other.inode)
    }
}

fn split(p: &Path) -> Option<(PathBuf, OsString)> {
    Some((p.parent()?.to_path_buf(), p.file_name()?.to_os_string()))
}

#[cfg(unix)]
fn inode(path: &Path) -> Option<(u64, u64)> {
    use std::os::unix::fs::MetadataExt;
    std::fs::metadata(path).ok().map(|m| (m.dev(), m.ino()))
}

#[cfg(not(unix))]
fn inode(_: &Path) -> Option<(u64, u64)> {
    None
}

/// Refuse (a usage error) output sets in which two outputs are one file, or an output is one
/// of the inputs. `outputs` are (role, path) pairs such as ("lean1", ...), so the message says
/// which outputs collide.
pub fn check_distinct(inputs: &[&Path], outputs: &[(&str, &Path)]) -> Result<()> {
    let ins: Vec<FileKey> = inputs.iter().map(|p| FileKey::of(p)).collect();
    let outs: Vec<FileKey> = outputs.iter().map(|(_, p)| FileKey::of(p)).collect();
    for (i, (role, path)) in outputs.iter().enumerate() {
        if let Some(j) = ins.iter().position(|k| k.same(&outs[i])) {
            return Err(Error::Parameter(format!(
                "the {role} output {} is the input {}: the bake would overwrite its own input",
                path.display(),
                inputs[j].display()
            )));
        }
        if let Some(j) = (0..i).find(|&j| outs[j].same(&outs[i])) {
            return Err(Error::Parameter(format!(
                "the {} output {} and the {role} output {} are one file",
                outputs[j].0,
                outputs[j].1.display(),
                path.display()
            )));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spellings_of_one_file_are_one_file() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        std::fs::create_dir(d.join("sub")).unwrap();
        std::fs::write(d.join("a.dds"), b"x").unwrap();
        let a = FileKey::of(&d.join("a.dds"));
        assert!(a.same(&FileKey::of(&d.join("sub/../a.dds"))));
        assert!(a.same(&FileKey::of(&d.join("./a.dds"))));
        assert!(!a.same(&FileKey::of(&d.join("b.dds"))));
        // Not yet existing: compared by folder and name.
        let b = FileKey::of(&d.join("b.dds"));
        assert!(b.same(&FileKey::of(&d.join("sub/../b.dds"))));
        #[cfg(unix)]
        {
            std::fs::hard_link(d.join("a.dds"), d.join("hard.dds")).unwrap();
            std::os::unix::fs::symlink(d.join("a.dds"), d.join("soft.dds")).unwrap();
            assert!(a.same(&FileKey::of(&d.join("hard.dds"))));
            assert!(a.same(&FileKey::of(&d.join("soft.dds"))));
        }
    }

    #[test]
    fn an_output_over_an_input_or_another_output_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        std::fs::write(d.join("n.exr"), b"x").unwrap();
        let input = d.join("n.exr");
        let e = check_distinct(
            &[&input],
            &[("lean1", &d.join("./n.exr")), ("lean2", &d.join("n2.exr"))],
        )
        .unwrap_err();
        assert!(matches!(e, Error::Parameter(_)));
        assert!(e.to_string().contains("its own input"), "{e}");
        let e = check_distinct(
            &[&input],
            &[
                ("lean1", &d.join("a.dds")),
                ("lean2", &d.join("x/../a.dds")),
            ],
        );
        // x does not exist: its `..` cannot be resolved, so the spellings differ and the
        // outputs are distinct as far as the file system can say.
        assert!(e.is_ok());
        std::fs::create_dir(d.join("x")).unwrap();
        let e = check_distinct(
            &[&input],
            &[
                ("lean1", &d.join("a.dds")),
                ("lean2", &d.join("x/../a.dds")),
            ],
        )
        .unwrap_err();
        assert!(e.to_string().contains("are one file"), "{e}");
        assert!(
            check_distinct(
                &[&input],
                &[("lean1", &d.join("a.dds")), ("lean2", &d.join("b.dds"))]
            )
            .is_ok()
        );
    }
}
