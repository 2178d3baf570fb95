//! Command-line definition: the flags, and how errors about the library's parameters name
//! them. Parsing only: `main.rs` dispatches.

use std::path::PathBuf;

use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser};
use clap::{Args, Parser, Subcommand};
use lean_core::layout::Layout;
use lean_core::mip::{EdgeMode, Precision};
use lean_core::names::Named;
use lean_core::storage::TextureFormat;
use lean_core::storage::block::Bc6hQuality;
use lean_core::validate::{Finding, Remedy};
use lean_core::{Error, Param};
use lean_format::Container;
use lean_format::exr::ExrCompression;

/// A flag's values from the enum's one name table (`lean_core::names`), with extra
/// spellings the command line also accepts (`aliases`: kept for scripts written before).
fn named<T: Named + Clone + Send + Sync>(
    aliases: &'static [(&'static str, T)],
) -> impl TypedValueParser<Value = T> {
    let values = T::NAMES.iter().map(move |&(v, n)| {
        let extra = aliases
            .iter()
            .filter(move |(_, a)| *a == v)
            .map(|(s, _)| *s);
        PossibleValue::new(n).aliases(extra)
    });
    // The parser hands back the spelling it matched: an alias is looked up here.
    PossibleValuesParser::new(values).map(move |n| {
        T::from_name(&n)
            .or_else(|| aliases.iter().find(|(a, _)| *a == n).map(|&(_, v)| v))
            .expect("a name of the table or an alias")
    })
}
use leanbake::bake::BakeFailure;

/// The flag that sets each parameter the library's errors name.
pub fn flag(param: Param) -> &'static str {
    match param {
        Param::Scale => "--scale",
        Param::HeightScale => "--height-scale",
        Param::ZMin => "--z-min",
        Param::NormalScale => "--normal-scale",
        // The CLI's base variance is 1 / --base-power.
        Param::BasePower | Param::BaseVariance => "--base-power",
        Param::Format => "--format",
        Param::BaseRoughness => "--base-roughness",
        Param::RoughnessMap => "--roughness",
        Param::OrmMap => "--orm",
        Param::Layout => "--layout",
        Param::Precision => "--precision",
        Param::Zstd => "--zstd",
        Param::ExrCompression => "--exr-compression",
        Param::Bc6hQuality => "--bc6h-quality",
    }
}

/// An error's message as the command line says it: a parameter named by its flag.
pub fn message(e: &Error) -> String {
    match e {
        Error::Invalid { param, message } => format!("{} {message}", flag(*param)),
        Error::WithPath { source, .. } => self::message(source),
        other => other.message(),
    }
}

/// What the command line says of a finding's remedy.
pub fn remedy(r: Remedy) -> &'static str {
    match r {
        Remedy::AssumeLinear => "pass --assume-linear to silence this",
        Remedy::DecodeSrgb => "or bake it with --decode-srgb",
        Remedy::FromHeight => "bake it with --from-height [--height-scale K]",
        Remedy::YDown => "bake it with --y-down",
        Remedy::YUp => "bake it without --y-down",
        Remedy::MemoryBudget => "raise the budget with --max-memory MIB",
    }
}

/// A finding's message as the command line says it: with its remedy's flags.
pub fn finding(f: &Finding) -> String {
    match f.remedy {
        Some(r) => format!("{}; {}", f.message, remedy(r)),
        None => f.message.clone(),
    }
}

/// A failed bake's message as the command line says it: [`message`], with its remedy.
pub fn failure(f: &BakeFailure) -> String {
    match f.remedy {
        Some(r) => format!("{}; {}", message(&f.error), self::remedy(r)),
        None => message(&f.error),
    }
}

/// [`message`] after the file the error concerns, if known.
pub fn describe(e: &Error) -> String {
    match e.path() {
        Some(p) => format!("{}: {}", p.display(), message(e)),
        None => message(e),
    }
}

const EXAMPLES: &str = "\
Examples:
  leanbake normal.png -o lean1.dds lean2.dds
  leanbake normal_dx.png --y-down --format rgba8 -o lean1.dds lean2.dds
  leanbake textures/*.png --out-dir baked/ --ext exr
  leanbake normal.png --zstd 3 -o lean1.ktx2 lean2.ktx2
  leanbake --watch normal.png -o lean1.dds lean2.dds
  leanbake --watch textures/ --pattern '*_n.png' --out-dir baked/
  leanbake bump.png --from-height --height-scale 4 -o lean1.dds lean2.dds
  leanbake rock_n.png --layout roughness --base-roughness 0.4 -o rock_n.dds rock_r.dds
  leanbake rock_n.png --layout clean -o rock_clean.ktx2
  leanbake analyze normal.png --base-power 256 --json
  leanbake verify lean1.dds
  leanbake gltf scene.gltf --out-dir baked/

Exit codes: 0 success (warnings allowed), 1 a file failed, 2 usage error.";

/// Bake normal maps into LEAN map pairs with full MIP chains.
#[derive(Debug, Parser)]
#[command(name = "leanbake", version, about, after_help = EXAMPLES, args_conflicts_with_subcommands = true)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
    #[command(flatten)]
    pub bake: BakeArgs,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Compare filtering methods (naive, Toksvig, LEAN in each format) with the ground-truth
    /// lobe mixture, level by level, with their costs, and recommend a format.
    Analyze(AnalyzeArgs),
    /// Check that a bake's textures and its sidecar come from one bake and are unchanged
    /// since: exit 0 consistent, 1 torn or corrupt (the message names the file that does not
    /// belong).
    Verify(VerifyArgs),
    /// Describe DDS, KTX2 or EXR files from their headers: container, texel type, size,
    /// levels, compression, bake id, role, and whether the bake they belong to is whole.
    /// Exit 1 when a file cannot be described or its bake is torn or corrupt.
    Info(InfoArgs),
    /// Bake whole glTF assets (.gltf, .glb): every material's normal map into the roughness
    /// layout with its metallic-roughness texture (or roughnessFactor) as the base, written
    /// as a new asset whose textures keep every MIP level (UASTC KTX2 through
    /// KHR_texture_basisu, level 0 as a PNG fallback); everything else passes through.
    Gltf(GltfArgs),
}

/// `leanbake gltf`.
#[derive(Debug, Args)]
pub struct GltfArgs {
    /// The assets (.gltf with its files beside it, or .glb).
    #[arg(value_name = "ASSET", required = true)]
    pub assets: Vec<PathBuf>,
    /// Where the new assets (each under its own file name) and their textures go.
    #[arg(long, value_name = "DIR", required = true)]
    pub out_dir: PathBuf,
    /// Supercompress the KTX2 textures with zstd at this level (1 to 22).
    #[arg(long, value_name = "LEVEL", allow_negative_numbers = true)]
    pub zstd: Option<i32>,
    /// Memory budget of each texture bake in MiB (default 4096).
    #[arg(long, value_name = "MIB", allow_negative_numbers = true)]
    pub max_memory: Option<i64>,
    /// Refuse (and write nothing for) assets whose normal maps have warnings.
    #[arg(long)]
    pub deny_warnings: bool,
    /// Do nothing for an asset whose output this version baked from the same files with the
    /// same options, its files beside it unchanged since (reported as skipped).
    #[arg(long)]
    pub skip_unchanged: bool,
    /// Write a Make/Ninja depfile: each new asset, and every file its bake read.
    #[arg(long, value_name = "FILE")]
    pub depfile: Option<PathBuf>,
    /// Print a machine-readable report on stdout.
    #[arg(long)]
    pub json: bool,
    /// No per-asset lines (notes, warnings and errors still go to stderr).
    #[arg(short, long)]
    pub quiet: bool,
    /// Worker threads, 1 to 256 (default: all cores).
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    pub threads: Option<i64>,
}

/// `leanbake info`.
#[derive(Debug, Args)]
pub struct InfoArgs {
    /// The texture files.
    #[arg(value_name = "FILE", required = true)]
    pub files: Vec<std::path::PathBuf>,
    /// Print one JSON object with an entry per file on stdout.
    #[arg(long)]
    pub json: bool,
}

/// `leanbake verify`.
#[derive(Debug, Args)]
pub struct VerifyArgs {
    /// The first texture of each bake (its sidecar `<LEAN1>.json` names the others).
    #[arg(value_name = "LEAN1", required = true)]
    pub lean1: Vec<std::path::PathBuf>,
    /// Print the result as JSON on stdout.
    #[arg(long)]
    pub json: bool,
}

/// `leanbake analyze`.
#[derive(Debug, Args)]
pub struct AnalyzeArgs {
    /// The normal map to analyse.
    pub input: PathBuf,
    /// Print the report as JSON on stdout.
    #[arg(long)]
    pub json: bool,
    /// Print every level's errors too (mean and p99 per method), not only the summary.
    #[arg(long)]
    pub levels: bool,
    /// Base Blinn-Phong exponent S of the material (base variance 1/S).
    #[arg(
        long,
        value_name = "S",
        default_value_t = 256.0,
        allow_negative_numbers = true
    )]
    pub base_power: f64,
    /// Error budget for the recommendation: how far above the best format's mean relative L2
    /// error a format may lie at any level (its storage cost).
    #[arg(
        long,
        value_name = "E",
        default_value_t = 0.05,
        allow_negative_numbers = true
    )]
    pub max_error: f64,
    /// Texels sampled per level (every texel of smaller levels).
    #[arg(long, value_name = "N", default_value_t = 1024)]
    pub samples: usize,
    #[command(flatten)]
    pub input_args: InputArgs,
}

/// How the input is read.
#[derive(Debug, Args, Clone)]
pub struct InputArgs {
    /// The input is DirectX style (green = -Y); it is converted to Y-up.
    #[arg(long)]
    pub y_down: bool,
    /// Normals are tilted back to at least this z (default cos 85 deg).
    #[arg(long, value_name = "Z", default_value_t = lean_core::normal::DEFAULT_Z_MIN, allow_negative_numbers = true)]
    pub z_min: f32,
    /// Multiply the normals' x and y by S before they are renormalised and filtered (glTF's
    /// normalTexture.scale: above 1 steeper, below 1 flatter).
    #[arg(
        long,
        value_name = "S",
        default_value_t = 1.0,
        allow_negative_numbers = true
    )]
    pub normal_scale: f32,
    /// Silence the warning about a colour tag (values are read as linear whatever the tag).
    #[arg(long)]
    pub assume_linear: bool,
    /// The values were encoded through the sRGB curve: decode them through it first.
    #[arg(long)]
    pub decode_srgb: bool,
    /// The input is a height (bump) map: convert it to normals first.
    #[arg(long)]
    pub from_height: bool,
    /// Height, in texels, of a full-range step in the height map.
    #[arg(
        long,
        value_name = "K",
        default_value_t = 8.0,
        requires = "from_height",
        allow_negative_numbers = true
    )]
    pub height_scale: f32,
    /// Edge behaviour of the texture (recorded for the sampler; used by --from-height).
    #[arg(long, value_parser = named::<EdgeMode>(&[("repeat", EdgeMode::Wrap)]), default_value = "wrap")]
    pub wrap: EdgeMode,
}

/// Baking (the default command).
#[derive(Debug, Args)]
pub struct BakeArgs {
    /// Normal maps (PNG, TGA, TIFF, JPEG: 8/16-bit; EXR: half/float). With --watch, one
    /// file or one folder.
    #[arg(value_name = "INPUT")]
    pub inputs: Vec<PathBuf>,
    /// The outputs of a single input (.dds, .ktx2 or .exr): LEAN1 LEAN2; with --layout
    /// roughness the normal and the roughness texture; with --layout clean its one texture.
    #[arg(short, long, num_args = 1..=2, value_names = ["LEAN1", "LEAN2"], conflicts_with = "out_dir")]
    pub output: Option<Vec<PathBuf>>,
    /// Batch: write <DIR>/<stem>.lean1.<ext> and <stem>.lean2.<ext> for every input
    /// (<stem>.normal.<ext> and <stem>.roughness.<ext> with --layout roughness,
    /// <stem>.clean.<ext> with --layout clean).
    #[arg(long, value_name = "DIR")]
    pub out_dir: Option<PathBuf>,
    /// What the outputs hold: the thesis pair (lean); a normal map and a perceptual
    /// roughness map whose every MIP level carries the normals' variance (roughness: for
    /// glTF-style metallic-roughness materials); or CLEAN's one isotropic texture (clean:
    /// half the pair's bytes, rgba16f or rgba32f).
    #[arg(long, value_parser = named::<Layout>(&[]), default_value = "lean")]
    pub layout: Layout,
    /// With --layout roughness: the surface's perceptual roughness before normal variance,
    /// 0 to 1, everywhere.
    #[arg(
        long,
        value_name = "R",
        allow_negative_numbers = true,
        conflicts_with = "roughness"
    )]
    pub base_roughness: Option<f32>,
    /// With --layout roughness: a roughness map of the normal map's size (one channel, or
    /// roughness in G of three or four) as the base.
    #[arg(long, value_name = "FILE", conflicts_with = "orm")]
    pub roughness: Option<PathBuf>,
    /// With --layout roughness: glTF's occlusion-roughness-metallic texture of the normal
    /// map's size as the base (its G); the second output is then an ORM texture, its
    /// occlusion and metallic filtered and G the roughness of each level.
    #[arg(long, value_name = "FILE", conflicts_with = "base_roughness")]
    pub orm: Option<PathBuf>,
    /// Container for --out-dir (default dds; ktx2 for KTX 2.0).
    #[arg(long, value_parser = named::<Container>(&[]), requires = "out_dir")]
    pub ext: Option<Container>,
    /// Storage format of both textures (with --layout roughness: the normal texture's; the
    /// roughness texture takes its one-channel type: r8, r16, r16f or r32f). bc: block
    /// compression, with --layout roughness (BC5 normals, BC4 roughness; BC7 for the ORM
    /// texture with --orm) or --layout clean (BC6H, slopes offset to be positive).
    #[arg(long, value_parser = named::<TextureFormat>(&[]), default_value = "rgba16f")]
    pub format: TextureFormat,
    /// Unorm packing scale sc (default: the largest slope in the map).
    #[arg(long, value_name = "X", allow_negative_numbers = true)]
    pub scale: Option<f32>,
    /// Bake the base variance 1/S of Blinn-Phong exponent S in (default: pure moments).
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub base_power: Option<f64>,
    /// Supercompress .ktx2 outputs with zstd at this level (1 to 22), each MIP level on its
    /// own.
    #[arg(long, value_name = "LEVEL", allow_negative_numbers = true)]
    pub zstd: Option<i32>,
    /// Compression of .exr outputs' tiles, all lossless: zip (deflate, 16 lines a block;
    /// the default), piz (wavelet and Huffman), rle, or none.
    #[arg(long, value_parser = named::<ExrCompression>(&[]))]
    pub exr_compression: Option<ExrCompression>,
    /// How hard the BC6H encoder searches (--layout clean --format bc): very-fast, fast
    /// (the default: under half of basic's time, 0.5-14% more error on the maps measured),
    /// basic or slow.
    #[arg(long, value_parser = named::<Bc6hQuality>(&[]))]
    pub bc6h_quality: Option<Bc6hQuality>,
    /// Precision the MIP chain is filtered in (default f32; f64 for --layout roughness,
    /// whose fourth root magnifies f32's rounding near roughness 0).
    #[arg(long, value_parser = named::<Precision>(&[]))]
    pub precision: Option<Precision>,
    /// Refuse (and write nothing for) inputs with warnings.
    #[arg(long)]
    pub deny_warnings: bool,
    /// Print a machine-readable report on stdout.
    #[arg(long)]
    pub json: bool,
    /// No progress bar and no per-file lines (warnings and errors still go to stderr).
    #[arg(short, long)]
    pub quiet: bool,
    /// Worker threads, 1 to 256 (default: all cores).
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    pub threads: Option<i64>,
    /// Memory budget in MiB: a map whose bake is estimated to need more is refused
    /// (too-large) before anything is allocated (default 4096).
    #[arg(long, value_name = "MIB", allow_negative_numbers = true)]
    pub max_memory: Option<i64>,
    /// Do nothing where the outputs exist, verify, and were baked from the same input bytes
    /// with the same options by this version (reported as skipped).
    #[arg(long)]
    pub skip_unchanged: bool,
    /// Write a Make/Ninja depfile naming the outputs and every file read.
    #[arg(long, value_name = "FILE")]
    pub depfile: Option<PathBuf>,
    /// Bake, then re-bake every time the input (or a matching file in the folder) is saved.
    #[arg(long)]
    pub watch: bool,
    /// With --watch on a folder: its subfolders too, baked into the same subfolders of
    /// --out-dir.
    #[arg(long, requires = "watch")]
    pub recursive: bool,
    /// With --watch on a folder: which file names to bake (glob).
    #[arg(long, value_name = "GLOB", requires = "watch")]
    pub pattern: Option<String>,
    #[command(flatten)]
    pub input: InputArgs,
}
