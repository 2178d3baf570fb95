//! Where a bake writes: its layout's textures in role order, and the sidecar beside the
//! first; the checks that they are distinct files, none of them an input, in containers
//! that hold the bake's format.

use std::path::{Path, PathBuf};

use lean_core::names::Named;
use lean_core::storage::TextureFormat;
use lean_core::{Error, Param};
use lean_format::{Container, sidecar};

use crate::identity;
use crate::options::BakeOptions;

/// Where one bake writes: its layout's textures in the order of its roles
/// ([`BakeOptions::roles`]: the LEAN pair, the roughness layout's normal and roughness
/// textures, the CLEAN texture), the sidecar beside the first.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub struct Outputs {
    textures: Vec<PathBuf>,
}

impl Outputs {
    /// The textures at these paths, in role order (their count is checked against the
    /// layout by [`Outputs::containers_for`]).
    pub fn new(textures: Vec<PathBuf>) -> Self {
        assert!(!textures.is_empty(), "a bake writes at least one texture");
        Self { textures }
    }

    /// A two-texture bake's outputs (the pair; a normal and a roughness texture).
    pub fn pair(first: impl Into<PathBuf>, second: impl Into<PathBuf>) -> Self {
        Self::new(vec![first.into(), second.into()])
    }

    /// `<dir>/<stem>.<role>.<ext>` for each of the bake's textures, for batch mode.
    pub fn in_dir(dir: &Path, input: &Path, container: Container, roles: &[&str]) -> Self {
        let stem = input.file_stem().and_then(|s| s.to_str()).unwrap_or("out");
        let ext = container.extension();
        Self::new(
            roles
                .iter()
                .map(|role| dir.join(format!("{stem}.{role}.{ext}")))
                .collect(),
        )
    }

    /// Every texture, in role order.
    pub fn textures(&self) -> &[PathBuf] {
        &self.textures
    }

    /// The first texture: the one the sidecar sits beside and `verify` is given.
    pub fn first(&self) -> &Path {
        &self.textures[0]
    }

    /// A two-texture layout's textures (the count was checked by
    /// [`Outputs::containers_for`] before any bake starts).
    pub(crate) fn two(&self) -> (&Path, &Path) {
        match self.textures.as_slice() {
            [a, b] => (a, b),
            _ => unreachable!("checked: the layout has two textures"),
        }
    }

    /// The containers named by the extensions, each able to hold `format`.
    pub fn containers(&self, format: TextureFormat) -> Result<Vec<Container>, Error> {
        self.textures
            .iter()
            .map(|p| {
                let c = Container::from_path(p)?;
                c.check_format(format)?;
                Ok(c)
            })
            .collect()
    }

    /// [`Outputs::containers`] for a bake with `opts`: one output per role of its layout, and
    /// the container options it asks for that they can take (`zstd` needs a KTX2 output).
    pub fn containers_for(&self, opts: &BakeOptions) -> Result<Vec<Container>, Error> {
        let roles = opts.roles();
        if roles.len() != self.textures.len() {
            let count = |n: usize, one: &str, many: &str| match n {
                1 => format!("1 {one}"),
                n => format!("{n} {many}"),
            };
            return Err(Error::invalid(
                Param::Layout,
                format!(
                    "{} writes {} ({}), but {} given",
                    opts.layout.name(),
                    count(roles.len(), "texture", "textures"),
                    roles.join(", "),
                    count(self.textures.len(), "output was", "outputs were"),
                ),
            ));
        }
        let containers = self.containers(opts.format)?;
        if opts.zstd.is_some() && !containers.contains(&Container::Ktx2) {
            return Err(Error::invalid(Param::Zstd, "applies to .ktx2 outputs only"));
        }
        if let Some(c) = opts.exr_compression
            && !containers.contains(&Container::Exr)
        {
            return Err(Error::invalid(
                Param::ExrCompression,
                format!("{} applies to .exr outputs only", c.name()),
            ));
        }
        Ok(containers)
    }

    /// The sidecar beside the first texture.
    pub fn sidecar(&self) -> PathBuf {
        sidecar::path_for(self.first())
    }

    /// Every file the bake replaces, each with what an error calls it (`first`, `second`,
    /// `sidecar`).
    pub fn files(&self) -> Vec<(&'static str, PathBuf)> {
        const ORDINALS: [&str; 3] = ["first", "second", "third"];
        let mut files: Vec<(&'static str, PathBuf)> = self
            .textures
            .iter()
            .enumerate()
            .map(|(i, p)| (ORDINALS.get(i).copied().unwrap_or("another"), p.clone()))
            .collect();
        files.push(("sidecar", self.sidecar()));
        files
    }

    /// Refuse outputs that are one file, or one of `inputs` (compared by identity).
    pub fn check_distinct(&self, inputs: &[&Path]) -> Result<(), Error> {
        let files = self.files();
        let outs: Vec<(&str, &Path)> = files.iter().map(|(r, p)| (*r, p.as_path())).collect();
        identity::check_distinct(inputs, &outs)
    }
}
