//! Errors, grouped by who has to act: the input's author, the caller, or the environment.

use std::fmt;
use std::path::PathBuf;

/// Result alias for this crate.
pub type Result<T> = std::result::Result<T, Error>;

/// What went wrong, and whose move it is.
#[derive(Debug)]
pub enum Error {
    /// The input is broken or is not what it claims (truncated file, not a normal map, ...).
    /// `code` is a stable machine-readable name (see docs/VALIDATION.md).
    Input { code: &'static str, message: String },
    /// A format or feature this crate does not handle.
    Unsupported(String),
    /// The caller asked for something impossible (bad option combination).
    Parameter(String),
    /// A parameter's value is out of its range: `message` says how, starting with the
    /// value (`0 must be a positive number`). Front ends name the parameter their own way
    /// (the CLI by its flag); [`Param::name`] is the API's name.
    Invalid { param: Param, message: String },
    /// Reading or writing failed.
    Io(std::io::Error),
    /// An error with the file it concerns.
    WithPath { path: PathBuf, source: Box<Error> },
}

/// A parameter of the core's and the baker's options, as errors about its value name it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Param {
    /// The unorm formats' slope scale `sc` (`storage::PackOptions::scale`).
    Scale,
    /// A height map's slope scale (`height::normals_from_height`).
    HeightScale,
    /// The smallest z a decoded normal keeps (`normal::DecodeOptions::z_min`).
    ZMin,
    /// The factor on decoded x and y (`normal::DecodeOptions::xy_scale`, glTF's
    /// `normalTexture.scale`).
    NormalScale,
    /// The base specular power a bake adds as variance `1 / s`.
    BasePower,
    /// The variance added to `M.xx`, `M.yy` (`storage::PackOptions::base_variance`).
    BaseVariance,
    /// The storage format (`storage::StorageFormat`).
    Format,
    /// The perceptual roughness before normal variance (`roughness::BaseRoughness`).
    BaseRoughness,
    /// A roughness map as the base roughness (`roughness::RoughnessMap`).
    RoughnessMap,
    /// An occlusion-roughness-metallic texture as the base roughness (`roughness::Orm`).
    OrmMap,
    /// Which textures a bake writes (`layout::Layout`).
    Layout,
    /// The filtering precision of the chain (`mip::Precision`).
    Precision,
    /// The zstd supercompression level of KTX2 files.
    Zstd,
    /// The compression of EXR files.
    ExrCompression,
    /// The BC6H encoder's search (`storage::block::Bc6hQuality`).
    Bc6hQuality,
}

impl Param {
    /// The name in the API (the options field's name).
    pub fn name(self) -> &'static str {
        match self {
            Param::Scale => "scale",
            Param::HeightScale => "height_scale",
            Param::ZMin => "z_min",
            Param::NormalScale => "xy_scale",
            Param::BasePower => "base_power",
            Param::BaseVariance => "base_variance",
            Param::Format => "format",
            Param::BaseRoughness => "base_roughness",
            Param::RoughnessMap => "roughness_map",
            Param::OrmMap => "orm_map",
            Param::Layout => "layout",
            Param::Precision => "precision",
            Param::Zstd => "zstd",
            Param::ExrCompression => "exr_compression",
            Param::Bc6hQuality => "bc6h_quality",
        }
    }
}

impl Error {
    /// An out-of-range value of `param`; `message` starts with the value.
    pub fn invalid(param: Param, message: impl Into<String>) -> Self {
        Error::Invalid {
            param,
            message: message.into(),
        }
    }

    /// An input error with a stable code.
    pub fn input(code: &'static str, message: impl Into<String>) -> Self {
        Error::Input {
            code,
            message: message.into(),
        }
    }

    /// Attach the file this error concerns (only once: the innermost path wins).
    pub fn with_path(self, path: impl Into<PathBuf>) -> Self {
        match self {
            e @ Error::WithPath { .. } => e,
            e => Error::WithPath {
                path: path.into(),
                source: Box::new(e),
            },
        }
    }

    /// The stable code of this error, as used in `error[CODE]: FILE: message`.
    pub fn code(&self) -> &'static str {
        match self {
            Error::Input { code, .. } => code,
            Error::Unsupported(_) => "unsupported",
            Error::Parameter(_) | Error::Invalid { .. } => "parameter",
            Error::Io(_) => "io",
            Error::WithPath { source, .. } => source.code(),
        }
    }

    /// The message without the path.
    pub fn message(&self) -> String {
        match self {
            Error::Input { message, .. } => message.clone(),
            Error::Unsupported(m) | Error::Parameter(m) => m.clone(),
            Error::Invalid { param, message } => format!("{} {message}", param.name()),
            Error::Io(e) => e.to_string(),
            Error::WithPath { source, .. } => source.message(),
        }
    }

    /// The file this error concerns, if known.
    pub fn path(&self) -> Option<&std::path::Path> {
        match self {
            Error::WithPath { path, .. } => Some(path),
            _ => None,
        }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::WithPath { path, source } => write!(f, "{}: {}", path.display(), source),
            other => f.write_str(&other.message()),
        }
    }
}

impl std::error::Error for Error {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Error::Io(e) => Some(e),
            Error::WithPath { source, .. } => Some(source.as_ref()),
            _ => None,
        }
    }
}

impl From<std::io::Error> for Error {
    fn from(e: std::io::Error) -> Self {
        Error::Io(e)
    }
}
