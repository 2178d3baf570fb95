//! The bake pipeline: read, validate, decode, filter, pack, write (atomically), report.

use lean_core::names::Named;
use std::path::{Path, PathBuf};
use std::time::Instant;

use lean_core::input;
use lean_core::layout::Layout;
use lean_core::mip::{EdgeMode, LeanChain, Precision};
use lean_core::normal::{self, DecodeOptions};
use lean_core::pass::{self, PassSink, Streamed};
use lean_core::storage::{PackOptions, StorageFormat, TextureFormat};
use lean_core::validate::{self, CheckOptions, Finding, Remedy, Severity};
use lean_core::{Error, Param};
use serde::Serialize;
use sha2::{Digest, Sha256};

use crate::atomic::{self, Staged};
use crate::identity;
use crate::lock::OutputLock;
use crate::write::Plan;
use lean_format::bake_id::BakeId;
use lean_format::digest::FileDigest;
use lean_format::exr::ExrCompression;
use lean_format::ktx2::Ktx2Options;
use lean_format::sidecar::{
    self, AnySidecar, Counts, InputInfo, Integrity, LayoutSidecar, Sidecar,
};
use lean_format::{Container, Stamp};

/// Everything that decides a bake's output.
#[derive(Debug, Clone)]
pub struct BakeOptions {
    /// Which textures the bake writes.
    pub layout: Layout,
    /// The roughness layout's base roughness (required there, refused by the lean layout).
    pub roughness: Option<RoughnessBase>,
    pub decode: DecodeOptions,
    pub edge: EdgeMode,
    /// The textures' format: uncompressed, or block-compressed (the roughness layout only).
    pub format: TextureFormat,
    pub precision: Precision,
    /// Unorm `sc` override.
    pub scale: Option<f32>,
    /// Bake base variance `1/s` in for this Blinn-Phong exponent `s`.
    pub base_power: Option<f64>,
    /// Convert a height map to normals first, with this height scale.
    pub from_height: Option<f32>,
    pub assume_linear: bool,
    /// Decode the samples through the sRGB curve first (a map whose values were encoded
    /// through it, `srgb-encoded`).
    pub decode_srgb: bool,
    /// Treat warnings as errors (nothing is written).
    pub deny_warnings: bool,
    /// Called (once) when another bake of the same outputs has held them for a second and
    /// this one waits for it ([`crate::lock`]).
    pub on_wait: Option<fn(&Path)>,
    /// The most memory a bake may need, by [`estimated_peak`] (bytes); larger inputs are
    /// refused as `too-large` before anything is allocated for them.
    pub memory_budget: u64,
    /// Leave outputs alone that verify and were baked from the same input bytes with the
    /// same bake id (same output options, same generator).
    pub skip_unchanged: bool,
    /// zstd-supercompress KTX2 outputs at this level (1 to 22).
    pub zstd: Option<i32>,
    /// How EXR outputs are compressed (`None`: the default, ZIP).
    pub exr_compression: Option<ExrCompression>,
}

impl Default for BakeOptions {
    fn default() -> Self {
        Self {
            layout: Layout::Lean,
            roughness: None,
            decode: DecodeOptions::default(),
            edge: EdgeMode::Wrap,
            format: TextureFormat::Plain(StorageFormat::Rgba16F),
            precision: Precision::F32,
            scale: None,
            base_power: None,
            from_height: None,
            assume_linear: false,
            decode_srgb: false,
            deny_warnings: false,
            on_wait: None,
            memory_budget: DEFAULT_MEMORY_BUDGET,
            skip_unchanged: false,
            zstd: None,
            exr_compression: None,
        }
    }
}

impl BakeOptions {
    /// The caller's mistakes, found before any input is read (the CLI exits 2 on them):
    /// the core's own checks of each value, and the base power.
    pub fn check(&self) -> Result<(), Error> {
        self.decode.check()?;
        if let Some(s) = self.base_power.filter(|s| !(s.is_finite() && *s > 0.0)) {
            return Err(Error::invalid(
                Param::BasePower,
                format!("{s} must be a positive number"),
            ));
        }
        self.storage_format().check_scale(self.scale)?;
        if let Some(k) = self.from_height {
            lean_core::height::check_scale(k)?;
        }
        if let Some(level) = self.zstd.filter(|l| !(1..=22).contains(l)) {
            return Err(Error::invalid(
                Param::Zstd,
                format!("{level} is not a zstd level (1 to 22)"),
            ));
        }
        self.check_layout()
    }

    /// What the textures' files carry beside their texels: the bake id, and for KTX2 the
    /// sidecar's essentials as key-value entries (`leanbake.*`: the layout, each texture's
    /// role, what reading its values needs, `measured` among it: what the bake found in the
    /// data, such as the pair's packing scale) and the supercompression.
    pub fn stamps(&self, id: &BakeId, measured: &[(&'static str, String)]) -> Vec<Stamp> {
        let mut common = vec![
            ("layout", self.layout.name().to_string()),
            ("layoutVersion", lean_core::LAYOUT_VERSION.to_string()),
            ("wrap", self.edge.name().to_string()),
            ("inputYConvention", self.decode.y.name().to_string()),
        ];
        match (self.layout, &self.roughness) {
            (Layout::Lean, _) => {
                if let Some(s) = self.base_power {
                    common.push(("baseVarianceBaked", (1.0 / s).to_string()));
                }
            }
            (Layout::Clean, _) => {
                if let Some(s) = self.base_power {
                    common.push(("baseVarianceBaked", (1.0 / s).to_string()));
                }
            }
            (Layout::Roughness, base) => {
                common.push(("normalYConvention", self.decode.y.name().to_string()));
                if let Some(RoughnessBase::Constant(r)) = base {
                    common.push(("baseRoughness", r.to_string()));
                }
            }
        }
        common.extend(measured.iter().cloned());
        self.roles()
            .iter()
            .map(|role| {
                let mut metadata: Vec<(String, String)> = common
                    .iter()
                    .map(|(k, v)| (format!("leanbake.{k}"), v.clone()))
                    .collect();
                metadata.push(("leanbake.role".into(), role.to_string()));
                Stamp {
                    id: *id,
                    ktx2: Ktx2Options {
                        zstd: self.zstd,
                        metadata,
                        writer: generator(),
                    },
                    exr: self.exr_compression.unwrap_or_default(),
                }
            })
            .collect()
    }

    /// The uncompressed channel type the values are quantised to: the format itself, or
    /// block compression's 8-bit input. The lean layout is never block-compressed (checked),
    /// so there it is the pair's storage format.
    pub fn storage_format(&self) -> StorageFormat {
        self.format.channel_type()
    }

    /// The options each layout takes, and only those.
    fn check_layout(&self) -> Result<(), Error> {
        match (self.layout, &self.roughness) {
            (Layout::Lean, Some(base)) => Err(Error::invalid(
                base.param(),
                "applies to the roughness layout only",
            )),
            (Layout::Lean, None) if self.format == TextureFormat::Bc => Err(Error::invalid(
                Param::Format,
                "bc applies to the roughness and clean layouts only: the pair's M - B^2 cancels in block compression (docs/FORMATS.md, Block compression)",
            )),
            (Layout::Lean, None) => Ok(()),
            (Layout::Clean, Some(base)) => Err(Error::invalid(
                base.param(),
                "applies to the roughness layout only",
            )),
            (Layout::Clean, None) => {
                if self.scale.is_some() {
                    return Err(Error::invalid(
                        Param::Scale,
                        "applies to the lean layout's unorm formats only: the clean texture is half or float",
                    ));
                }
                lean_core::clean::check_format(self.format).map(|_| ())
            }
            (Layout::Roughness, None) => Err(Error::invalid(
                Param::Layout,
                "roughness needs the base roughness: a constant, a roughness map or an ORM texture",
            )),
            (Layout::Roughness, Some(base)) => {
                if let RoughnessBase::Constant(r) = base
                    && !(0.0..=1.0).contains(r)
                {
                    return Err(Error::invalid(
                        Param::BaseRoughness,
                        format!("{r} is not a roughness between 0 and 1"),
                    ));
                }
                let lean_only = |param, why: &str| {
                    Error::invalid(param, format!("applies to the lean layout only: {why}"))
                };
                if self.base_power.is_some() {
                    return Err(lean_only(
                        Param::BasePower,
                        "the roughness layout's base is the base roughness",
                    ));
                }
                if self.scale.is_some() {
                    return Err(lean_only(
                        Param::Scale,
                        "the roughness layout stores normals as 0.5 n + 0.5",
                    ));
                }
                Ok(())
            }
        }
    }

    /// The roles of the bake's textures, in the order they are given (`lean1` and `lean2`;
    /// `normal` and `roughness`, or `normal` and `orm` where the base is an ORM texture;
    /// `clean`: [`Layout::role_sets`]).
    pub fn roles(&self) -> &'static [&'static str] {
        let sets = self.layout.role_sets();
        match (self.layout, &self.roughness) {
            (Layout::Roughness, Some(RoughnessBase::Orm(_))) => sets[1],
            _ => sets[0],
        }
    }

    /// The options that decide the output bytes, as a canonical text (part of the bake id:
    /// options that only decide whether a bake is refused, such as `deny_warnings`, are not).
    /// `roughness_sha256` is the roughness map's hash where the base comes from one. The
    /// lean layout's record has no layout fields: its ids are those of bakes before layouts.
    pub fn output_record(&self, roughness_sha256: Option<&str>) -> String {
        let d = &self.decode;
        let mut record = serde_json::json!({
            "format": self.format.name(),
            "precision": format!("{:?}", self.precision),
            "scale": self.scale,
            "base_power": self.base_power,
            "from_height": self.from_height,
            "y": d.y.name(),
            "z_min": d.z_min,
            "float_encoding": format!("{:?}", d.float_encoding),
            "layout": format!("{:?}", d.layout),
            "edge": self.edge.name(),
            "decode_srgb": self.decode_srgb,
        });
        if let Some(level) = self.zstd {
            record["zstd"] = level.into();
        }
        // The default compression is left out: bake ids stay those of bakes before the
        // option.
        if let Some(c) = self
            .exr_compression
            .filter(|c| *c != ExrCompression::default())
        {
            record["exr_compression"] = c.name().into();
        }
        if self.layout != Layout::Lean {
            record["layout"] = self.layout.name().into();
            let (constant, orm) = match &self.roughness {
                Some(RoughnessBase::Constant(r)) => (Some(*r), false),
                Some(RoughnessBase::Orm(_)) => (None, true),
                _ => (None, false),
            };
            record["base_roughness"] = constant.into();
            record["orm"] = orm.into();
            record["roughness_map_sha256"] = roughness_sha256.into();
        }
        record.to_string()
    }

    /// The id of a bake of an input whose SHA-256 is `input_sha256` with these options (and
    /// the roughness map whose SHA-256 is `roughness_sha256`, if any).
    pub fn bake_id(&self, input_sha256: &str, roughness_sha256: Option<&str>) -> BakeId {
        BakeId::derive(
            input_sha256,
            &self.output_record(roughness_sha256),
            &generator(),
        )
    }
}

/// Where the roughness layout's base roughness comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum RoughnessBase {
    /// One perceptual roughness everywhere, 0 to 1.
    Constant(f32),
    /// A roughness map of the normal map's size: its one channel, or G of three or four.
    Map(PathBuf),
    /// glTF's occlusion-roughness-metallic texture: G is the base, and the bake's second
    /// texture is an ORM texture (its occlusion and metallic box-filtered, G the roughness of
    /// each level) in place of the one-channel roughness texture.
    Orm(PathBuf),
}

impl RoughnessBase {
    /// The file the base is read from, if any.
    pub fn file(&self) -> Option<&Path> {
        match self {
            RoughnessBase::Constant(_) => None,
            RoughnessBase::Map(p) | RoughnessBase::Orm(p) => Some(p),
        }
    }

    /// The parameter an error about it names.
    pub(crate) fn param(&self) -> Param {
        match self {
            RoughnessBase::Constant(_) => Param::BaseRoughness,
            RoughnessBase::Map(_) => Param::RoughnessMap,
            RoughnessBase::Orm(_) => Param::OrmMap,
        }
    }
}

/// The default of [`BakeOptions::memory_budget`]: 4 GiB, over the estimate of a 16384^2
/// 8-bit RGB map baked to DDS (1.5 GiB) and to EXR (2.5 GiB).
pub const DEFAULT_MEMORY_BUDGET: u64 = 4 << 30;

/// An upper estimate of a bake's peak memory for an image of `dims` baked to `containers`:
/// the decoded image, the MIP chain's stored levels (8 moments a texel; level 1 not at all
/// where the pass hands it to a DDS writer, and packed where it hands it to an EXR pair), a
/// height map's normals, and 96 MiB of buffers and allocator slack (a 4096^2 DDS bake
/// peaked at 141-142 MiB against an estimate of 187). Measured peaks stay below it
/// (docs/FORMATS.md).
pub fn estimated_peak(
    dims: input::Dimensions,
    opts: &BakeOptions,
    containers: &[Container],
) -> u64 {
    let texels = dims.width as u64 * dims.height as u64;
    let moment = match opts.precision {
        Precision::F32 => 32,
        Precision::F64 => 64,
    };
    let mut bytes = texels * dims.bytes_per_texel as u64;
    if opts.decode_srgb {
        bytes += texels * 8; // the 16-bit copy
    }
    if opts.from_height.is_some() {
        bytes += texels * 12 * 2; // the normals and their gradients
    }
    // Whether the pass can pack level 1 (`crate::write::Plan`).
    let format = opts.storage_format();
    let early = opts.from_height.is_none() && format.packs_early(opts.scale);
    let level_one = match containers {
        [Container::Dds, Container::Dds] if early => 0,
        [Container::Exr, Container::Exr] | [Container::Ktx2, Container::Ktx2] if early => {
            2 * format.bytes_per_texel() as u64
        }
        _ => moment,
    };
    // Mixed pairs of containers pack the whole chain before writing it, and zstd's output
    // is held beside it; pairs of one container stream.
    let packed = match containers {
        [Container::Dds, Container::Dds]
        | [Container::Exr, Container::Exr]
        | [Container::Ktx2, Container::Ktx2] => 0,
        _ => texels * 4 / 3 * containers.len() as u64 * format.bytes_per_texel() as u64,
    };
    let packed = if opts.zstd.is_some() {
        2 * packed
    } else {
        packed
    };
    let chain = bytes + texels / 4 * level_one + texels / 12 * moment + packed + (96 << 20);
    match opts.layout {
        // The clean texture is the one packed output `chain` counts; level 1 is stored.
        Layout::Lean | Layout::Clean => chain,
        // Level 1 is stored (nothing goes to a sink), then the export's normals and
        // roughness (16 bytes a texel over the chain, 4/3 of level 0's texels), both
        // textures encoded (eight channels at most), and a roughness map's fourth powers
        // (f64) with its decoded samples (at most 4 float channels).
        Layout::Roughness => {
            let level_one = texels / 4 * moment;
            let export = texels * 4 / 3 * 16;
            let encoded = texels * 4 / 3 * 8 * format.channel_bytes() as u64;
            // An ORM texture's occlusion and metallic, every level in f64.
            let map = match &opts.roughness {
                Some(RoughnessBase::Map(_)) => texels * (8 + 16),
                Some(RoughnessBase::Orm(_)) => texels * (8 + 16) + texels * 4 / 3 * 16,
                _ => 0,
            };
            chain + level_one + export + encoded + map
        }
    }
}

/// The generator string of sidecars and bake ids.
pub fn generator() -> String {
    format!("leanbake {}", env!("CARGO_PKG_VERSION"))
}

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

/// Milliseconds spent per stage.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct Timings {
    /// Reading the file and decoding the image (PNG, EXR, ...); for an 8-bit PNG, also the
    /// pass over level 0 that overlaps it.
    pub read_decode_ms: f64,
    pub validate_ms: f64,
    /// Decoding the normals (one pass that also filters level 1) and the coarser levels.
    /// Where level 0 is packed early (a DDS pair in a float format, or unorm at a given
    /// scale), the pass also packs and writes level 0: that time is in this stage, or in
    /// `read_decode_ms` for an 8-bit PNG.
    pub mip_ms: f64,
    /// Quantisation; for a DDS pair also the writing of both textures, which overlaps it
    /// (the pair is packed band by band straight into the files); levels 1 and up only where
    /// level 0 was packed early.
    pub pack_ms: f64,
    /// Writing the textures (other containers), the sidecar and the renames.
    pub write_ms: f64,
    pub total_ms: f64,
}

/// What a successful bake did (the per-file part of `--json`).
#[derive(Debug, Clone, Serialize)]
pub struct BakeReport {
    pub input: PathBuf,
    /// Which textures the bake wrote (`lean`: the pair; `roughness`: the normal and the
    /// roughness texture; `clean`: one texture).
    pub layout: Layout,
    /// Every texture, in role order.
    pub textures: Vec<PathBuf>,
    /// The first texture (the sidecar's), as reports named it before layouts.
    pub lean1: PathBuf,
    /// The second texture, where the layout has one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lean2: Option<PathBuf>,
    pub sidecar: PathBuf,
    /// The id every output file carries.
    pub bake_id: String,
    /// Nothing was written: the outputs were up to date (`--skip-unchanged`).
    pub skipped: bool,
    pub width: u32,
    pub height: u32,
    pub levels: u32,
    pub format: TextureFormat,
    pub scale: f32,
    /// The lean and clean layouts' `s_max` and the covariance error it comes from (for clean
    /// the error of its per-axis variance).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_supported_power: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_covariance_error: Option<f64>,
    /// The roughness layout's largest |stored - exact| roughness.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_roughness_error: Option<f64>,
    pub counts: Counts,
    pub findings: Vec<Finding>,
    pub timings: Timings,
}

/// A failed bake: the error and any findings gathered before it.
#[derive(Debug)]
pub struct BakeFailure {
    pub error: Error,
    pub findings: Vec<Finding>,
    /// The option that would let this input bake, where one does (the remedy of the finding
    /// that stopped it, or a larger [`BakeOptions::memory_budget`]).
    pub remedy: Option<Remedy>,
}

impl From<Error> for BakeFailure {
    fn from(error: Error) -> Self {
        Self {
            error,
            findings: Vec::new(),
            remedy: None,
        }
    }
}

/// A decoded, validated input ready to pack (exposed for `analyze` and tests).
pub struct Prepared {
    pub bytes_hash: String,
    /// The chain; for a normal map its level 0 holds the decoded image
    /// (`chain.normals().source()`).
    pub chain: LeanChain,
    pub stats: normal::DecodeStats,
    pub findings: Vec<Finding>,
}

/// Read, check and filter an input, handing level 0 to `sink` as it is decoded (a normal
/// map; a height map's normals are computed whole). Errors among the findings abort with
/// `BakeFailure`.
pub fn prepare(
    input: &Path,
    opts: &BakeOptions,
    timings: &mut Timings,
    sink: Option<&dyn PassSink>,
) -> std::result::Result<Prepared, BakeFailure> {
    let t = Instant::now();
    let bytes = input::read_input(input)?;
    timings.read_decode_ms += ms(t);
    prepare_bytes(input, &bytes, opts, timings, sink)
}

/// The SHA-256 of an input's bytes, hex.
pub fn input_hash(bytes: &[u8]) -> String {
    hex(&Sha256::digest(bytes))
}

/// [`prepare`] of an input already read (`input` names it in errors and for its extension).
pub fn prepare_bytes(
    input: &Path,
    bytes: &[u8],
    opts: &BakeOptions,
    timings: &mut Timings,
    sink: Option<&dyn PassSink>,
) -> std::result::Result<Prepared, BakeFailure> {
    let t = Instant::now();
    // An 8-bit PNG streams: the pass over level 0 (decoding normals, filtering level 1) runs
    // on the rows already decoded while the PNG decoder works on the next ones.
    let (
        hash,
        Streamed {
            image: raw,
            outcome,
        },
    ) = if opts.from_height.is_none() && !opts.decode_srgb {
        let (h, streamed) =
            pass::decode_streaming(bytes, input, input_hash, &opts.decode, opts.precision, sink);
        (h, streamed.map_err(|e| e.with_path(input))?)
    } else {
        let (h, raw) = rayon::join(|| input_hash(bytes), || input::decode(bytes, input));
        let raw = raw.map_err(|e| e.with_path(input))?;
        let image = if opts.decode_srgb {
            lean_core::srgb::decode_curve(raw)
        } else {
            raw
        };
        let outcome = None;
        (h, Streamed { image, outcome })
    };
    timings.read_decode_ms += ms(t);

    let t = Instant::now();
    let check = CheckOptions {
        y: opts.decode.y,
        // Decoding through the curve is the user's answer to the tag too.
        assume_linear: opts.assume_linear || opts.decode_srgb,
    };
    let mut findings = validate::check_raw(&raw, &check);
    if opts.from_height.is_some() {
        // A height map is what the user said this is: the grey checks do not apply.
        findings.retain(|f| f.code != "height-map");
    }
    fail_on_errors(input, &findings, false)?;
    timings.validate_ms += ms(t);

    let t = Instant::now();
    let decoded = match opts.from_height {
        Some(k) => {
            let map = lean_core::height::normals_from_height(&raw, k, opts.edge)
                .map_err(|e| e.with_path(input))?;
            pass::Decoded {
                chain: LeanChain::from_normals(map, opts.edge, opts.precision),
                stats: normal::DecodeStats {
                    texels: raw.texels() as u64,
                    mean_length: 1.0,
                    ..Default::default()
                },
                sums: Default::default(),
            }
        }
        // One pass over the image decodes, counts, filters level 1 and hands level 0 to the
        // sink; the chain keeps the image as level 0, decoded again by whatever reads its
        // rows later (the packer, where level 0 was not packed in the pass).
        None => {
            let outcome = match outcome {
                Some(streamed) => streamed,
                None => pass::over_image(&raw, &opts.decode, opts.precision, sink)
                    .map_err(|e| e.with_path(input))?,
            };
            outcome.into_chain(raw, opts.edge)
        }
    };
    timings.mip_ms += ms(t);

    let t = Instant::now();
    let pass::Decoded { chain, stats, sums } = decoded;
    if let Some(raw) = chain.normals().source() {
        findings.extend(validate::check_normals(raw, &chain, &sums, &stats, &check));
    }
    fail_on_errors(input, &findings, opts.deny_warnings)?;
    timings.validate_ms += ms(t);
    Ok(Prepared {
        bytes_hash: hash,
        chain,
        stats,
        findings,
    })
}

fn fail_on_errors(
    input: &Path,
    findings: &[Finding],
    deny_warnings: bool,
) -> std::result::Result<(), BakeFailure> {
    let limit = if deny_warnings {
        Severity::Warning
    } else {
        Severity::Error
    };
    if let Some(f) = findings.iter().find(|f| f.severity >= limit) {
        let code = f.code;
        let message = if f.severity == Severity::Warning {
            format!(
                "{} (a warning, refused because warnings are denied)",
                f.message
            )
        } else {
            f.message.clone()
        };
        return Err(BakeFailure {
            error: Error::input(code, message).with_path(input),
            findings: findings.to_vec(),
            remedy: f.remedy,
        });
    }
    Ok(())
}

/// Bake one input to its layout's textures plus sidecar. Nothing is written unless
/// everything succeeds; bakes of the same outputs take turns ([`crate::lock`]); every file
/// carries the bake id.
pub fn bake_file(
    input: &Path,
    out: &Outputs,
    opts: &BakeOptions,
) -> std::result::Result<BakeReport, BakeFailure> {
    let start = Instant::now();
    opts.check()?;
    let mut inputs = vec![input];
    inputs.extend(opts.roughness.as_ref().and_then(|b| b.file()));
    out.check_distinct(&inputs)?;
    let containers = out.containers_for(opts)?;
    for (_, dest) in out.files() {
        atomic::check_destination(&dest)?;
    }
    let mut timings = Timings::default();
    let t = Instant::now();
    // Read before anything is created: an unreadable input leaves no trace.
    let bytes = input::read_input(input)?;
    timings.read_decode_ms += ms(t);
    // A header that cannot be read is left to the decoder, whose error says more.
    let dims = input::dimensions(&bytes, input).ok();
    let need = dims.map(|d| estimated_peak(d, opts, &containers));
    if let (Some(dims), Some(need)) = (dims, need.filter(|&n| n > opts.memory_budget)) {
        let error = Error::input(
            "too-large",
            format!(
                "a {}x{} map needs an estimated {} MiB, over the memory budget of {} MiB",
                dims.width,
                dims.height,
                need >> 20,
                opts.memory_budget >> 20
            ),
        );
        return Err(BakeFailure {
            remedy: Some(Remedy::MemoryBudget),
            ..error.with_path(input).into()
        });
    }

    let textures: Vec<&Path> = out.textures().iter().map(PathBuf::as_path).collect();
    let _lock = OutputLock::acquire(&textures, |p| {
        if let Some(on_wait) = opts.on_wait {
            on_wait(p)
        }
    })?;
    // Temporaries of bakes killed before their commit go now that no live bake can own them.
    for dir in textures.iter().map(|p| parent_dir(p)) {
        atomic::remove_stale(&dir);
    }
    let job = Started {
        input,
        out,
        opts,
        containers,
        dims,
        bytes,
        timings,
        start,
    };
    match opts.layout {
        Layout::Lean => bake_pair(job),
        Layout::Roughness => crate::roughness::bake(job),
        Layout::Clean => crate::clean::bake(job),
    }
}

/// A bake past its checks and its lock, its input read: what each layout's bake starts from.
pub(crate) struct Started<'a> {
    pub input: &'a Path,
    pub out: &'a Outputs,
    pub opts: &'a BakeOptions,
    /// One per output, in role order.
    pub containers: Vec<Container>,
    /// The input's dimensions, where its header could be read.
    pub dims: Option<input::Dimensions>,
    pub bytes: Vec<u8>,
    pub timings: Timings,
    pub start: Instant,
}

impl Started<'_> {
    /// With `--skip-unchanged`, the report of a bake skipped because outputs with this
    /// bake's id are there and verify (`roughness_sha256`: the base map's hash, part of the
    /// id where the base is a file).
    pub fn skipped(&self, roughness_sha256: Option<&str>) -> Option<BakeReport> {
        if !self.opts.skip_unchanged {
            return None;
        }
        let id = self
            .opts
            .bake_id(&input_hash(&self.bytes), roughness_sha256);
        let side = up_to_date(self.out, &id)?;
        Some(BakeReport::skipped(
            self.input,
            self.out,
            &side,
            ms(self.start),
        ))
    }
}

/// The digests of every texture's staged temporary as written, read back from the page
/// cache, one thread each.
pub(crate) fn staged_digests(staged: &Staged, out: &Outputs) -> Result<Vec<FileDigest>, Error> {
    use rayon::prelude::*;
    out.textures()
        .par_iter()
        .map(|dest| {
            let tmp = staged.temporary(dest).expect("staged before its digest");
            FileDigest::of_file(tmp).map_err(|e| Error::Io(e).with_path(dest))
        })
        .collect()
}

/// Stage a sidecar (pretty JSON and a newline) at `path`.
pub(crate) fn stage_sidecar(
    staged: &mut Staged,
    path: &Path,
    sidecar: &impl Serialize,
) -> Result<(), Error> {
    let json = serde_json::to_vec_pretty(sidecar).expect("sidecar serialises");
    staged.stage(path, |w| {
        use std::io::Write;
        w.write_all(&json)?;
        w.write_all(b"\n")?;
        Ok(())
    })
}

/// A file's name as a sidecar records it (relative to the sidecar).
pub(crate) fn file_name(p: &Path) -> String {
    p.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// The lean layout's bake: the thesis pair.
fn bake_pair(job: Started<'_>) -> std::result::Result<BakeReport, BakeFailure> {
    if let Some(report) = job.skipped(None) {
        return Ok(report);
    }
    let Started {
        input,
        out,
        opts,
        containers,
        bytes,
        mut timings,
        start,
        ..
    } = job;
    let (lean1, lean2) = out.two();
    let [c1, c2] = containers[..] else {
        unreachable!("checked: one container per texture")
    };

    let base_variance = opts.base_power.map(|s| 1.0 / s);
    let pack = PackOptions {
        scale: opts.scale,
        base_variance: base_variance.unwrap_or(0.0),
    };
    let mut staged = Staged::new();
    let plan = Plan::choose(input, out, (c1, c2), opts, &pack, &mut staged)?;
    let prepared = prepare_bytes(input, &bytes, opts, &mut timings, plan.sink())?;
    drop(bytes);
    let id = opts.bake_id(&prepared.bytes_hash, None);

    let packer = opts
        .storage_format()
        .packer(&prepared.chain, &pack)
        .map_err(|e| e.with_path(input))?;
    let chain = packer.chain();
    let stamps = opts.stamps(&id, &[("scale", packer.scale().to_string())]);
    let stats = plan.write(&packer, &stamps, &mut staged, &mut timings)?;

    let t = Instant::now();
    let [d1, d2]: [FileDigest; 2] = staged_digests(&staged, out)?
        .try_into()
        .expect("a digest per texture");
    let (width, height) = chain.level_dims(0);
    let levels = chain.level_count() as u32;
    let counts = Counts::new(&prepared.stats, stats.psd_fixes);
    let sidecar = Sidecar {
        layout_version: lean_core::LAYOUT_VERSION,
        generator: generator(),
        format: opts.storage_format(),
        scale: packer.scale(),
        input_y_convention: opts.decode.y,
        base_variance_baked: base_variance,
        base_power_baked: opts.base_power,
        wrap: opts.edge,
        z_min: opts.decode.z_min,
        width,
        height,
        levels,
        lean1: file_name(lean1),
        lean2: file_name(lean2),
        input: InputInfo {
            file: file_name(input),
            sha256: prepared.bytes_hash.clone(),
        },
        counts,
        max_supported_power: stats.max_power(),
        max_covariance_error: stats.max_cov_error,
        integrity: Some(Integrity {
            bake_id: id.to_hex(),
            lean1: d1,
            lean2: d2,
        }),
        seal: None,
    };
    stage_sidecar(&mut staged, &out.sidecar(), &sidecar.sealed())?;
    staged.commit()?;
    timings.write_ms += ms(t);
    timings.total_ms = ms(start);

    Ok(BakeReport {
        scale: packer.scale(),
        max_supported_power: Some(stats.max_power()),
        max_covariance_error: Some(stats.max_cov_error),
        counts,
        findings: prepared.findings,
        timings,
        ..BakeReport::outline(
            input,
            out,
            Layout::Lean,
            id.to_hex(),
            (width, height, levels),
            opts.format,
        )
    })
}

/// The sidecar of outputs that a bake with id `id` would write again byte for byte: they
/// verify, carry that id, and have the names asked for.
fn up_to_date(out: &Outputs, id: &BakeId) -> Option<AnySidecar> {
    use crate::identity::FileKey;
    let verified = lean_format::outputs::verify(out.first()).ok()?;
    let same_files = verified.textures.len() == out.textures().len()
        && verified
            .textures
            .iter()
            .zip(out.textures())
            .all(|(a, b)| FileKey::of(a).same(&FileKey::of(b)));
    (verified.bake_id == id.to_hex() && same_files).then_some(verified.sidecar_contents)
}

/// What every layout's sidecar says (the layout, format, decode, size, input, counts and
/// id); no textures and no layout-specific figures yet (the callers add theirs).
pub(crate) fn layout_sidecar(
    layout: Layout,
    opts: &BakeOptions,
    (input, bytes_hash): (&Path, &str),
    (width, height, levels): (u32, u32, u32),
    counts: Counts,
    bake_id: &BakeId,
) -> LayoutSidecar {
    LayoutSidecar {
        layout_version: lean_core::LAYOUT_VERSION,
        generator: generator(),
        layout,
        format: opts.format,
        input_y_convention: opts.decode.y,
        normal_y_convention: opts.decode.y,
        wrap: opts.edge,
        z_min: opts.decode.z_min,
        width,
        height,
        levels,
        base_roughness: None,
        roughness_input: None,
        max_roughness_error: None,
        base_variance_baked: None,
        max_supported_power: None,
        max_covariance_error: None,
        slope_offset: None,
        moment_offset: None,
        textures: Vec::new(),
        input: InputInfo {
            file: file_name(input),
            sha256: bytes_hash.to_string(),
        },
        counts,
        bake_id: bake_id.to_hex(),
        seal: None,
    }
}

impl BakeReport {
    /// What every layout's report says: the files, the id, the size and the format; no
    /// storage figures, counts, findings or timings yet.
    pub(crate) fn outline(
        input: &Path,
        out: &Outputs,
        layout: Layout,
        bake_id: String,
        (width, height, levels): (u32, u32, u32),
        format: impl Into<TextureFormat>,
    ) -> Self {
        Self {
            input: input.to_path_buf(),
            layout,
            textures: out.textures().to_vec(),
            lean1: out.first().to_path_buf(),
            lean2: out.textures().get(1).cloned(),
            sidecar: out.sidecar(),
            bake_id,
            skipped: false,
            width,
            height,
            levels,
            format: format.into(),
            scale: 1.0,
            max_supported_power: None,
            max_covariance_error: None,
            max_roughness_error: None,
            counts: Counts::new(&Default::default(), 0),
            findings: Vec::new(),
            timings: Timings::default(),
        }
    }

    /// The report of a bake skipped because its outputs are up to date (from their sidecar).
    fn skipped(input: &Path, out: &Outputs, side: &AnySidecar, total_ms: f64) -> Self {
        let timings = Timings {
            total_ms,
            ..Timings::default()
        };
        match side {
            AnySidecar::Lean(s) => Self {
                skipped: true,
                scale: s.scale,
                max_supported_power: Some(s.max_supported_power),
                max_covariance_error: Some(s.max_covariance_error),
                counts: s.counts,
                timings,
                ..Self::outline(
                    input,
                    out,
                    Layout::Lean,
                    s.integrity
                        .as_ref()
                        .map(|i| i.bake_id.clone())
                        .unwrap_or_default(),
                    (s.width, s.height, s.levels),
                    s.format,
                )
            },
            AnySidecar::Layout(s) => Self {
                skipped: true,
                max_roughness_error: s.max_roughness_error,
                max_supported_power: s.max_supported_power,
                max_covariance_error: s.max_covariance_error,
                counts: s.counts,
                timings,
                ..Self::outline(
                    input,
                    out,
                    s.layout,
                    s.bake_id.clone(),
                    (s.width, s.height, s.levels),
                    s.format,
                )
            },
        }
    }
}

/// The folder a path is in (`.` for a bare name).
fn parent_dir(p: &Path) -> PathBuf {
    match p.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

pub(crate) fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1000.0
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}
