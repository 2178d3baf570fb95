//! What a bake is asked for: [`BakeOptions`], the parameters that decide its output, and
//! what derives from them alone (its checks, its textures' roles and stamps, its bake id).
//! Each layout's share of these is in its module under `crate::layout`.

use std::path::{Path, PathBuf};

use lean_core::layout::Layout;
use lean_core::mip::{EdgeMode, Precision};
use lean_core::names::Named;
use lean_core::normal::DecodeOptions;
use lean_core::storage::block::Bc6hQuality;
use lean_core::storage::{StorageFormat, TextureFormat};
use lean_core::{Error, Param};
use lean_format::Stamp;
use lean_format::bake_id::BakeId;
use lean_format::exr::ExrCompression;
use lean_format::ktx2::Ktx2Options;

use crate::estimate::DEFAULT_MEMORY_BUDGET;
use crate::layout;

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
    /// The most memory a bake may need, by [`crate::estimate::estimated_peak`] (bytes); larger inputs are
    /// refused as `too-large` before anything is allocated for them.
    pub memory_budget: u64,
    /// Leave outputs alone that verify and were baked from the same input bytes with the
    /// same bake id (same output options, same generator).
    pub skip_unchanged: bool,
    /// zstd-supercompress KTX2 outputs at this level (1 to 22).
    pub zstd: Option<i32>,
    /// How EXR outputs are compressed (`None`: the default, ZIP).
    pub exr_compression: Option<ExrCompression>,
    /// How hard the BC6H encoder searches (the clean layout in `bc`; `None`: the default).
    pub bc6h_quality: Option<Bc6hQuality>,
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
            bc6h_quality: None,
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
        if self.bc6h_quality.is_some()
            && !(self.layout == Layout::Clean && self.format == TextureFormat::Bc)
        {
            return Err(Error::invalid(
                Param::Bc6hQuality,
                "applies to the clean layout's BC6H only (--layout clean --format bc)",
            ));
        }
        layout::of(self.layout).check(self)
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
        common.extend(layout::of(self.layout).stamp_fields(self));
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

    /// The roles of the bake's textures, in the order they are given (`lean1` and `lean2`;
    /// `normal` and `roughness`, or `normal` and `orm` where the base is an ORM texture;
    /// `clean`: [`Layout::role_sets`]).
    pub fn roles(&self) -> &'static [&'static str] {
        layout::of(self.layout).roles(self)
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
        // Left out at 1: bake ids stay those of bakes before the option.
        if d.xy_scale != 1.0 {
            record["xy_scale"] = d.xy_scale.into();
        }
        // The default compression is left out: bake ids stay those of bakes before the
        // option.
        if let Some(c) = self
            .exr_compression
            .filter(|c| *c != ExrCompression::default())
        {
            record["exr_compression"] = c.name().into();
        }
        layout::of(self.layout).record_fields(self, roughness_sha256, &mut record);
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

/// The generator string of sidecars and bake ids.
pub fn generator() -> String {
    format!("leanbake {}", env!("CARGO_PKG_VERSION"))
}
