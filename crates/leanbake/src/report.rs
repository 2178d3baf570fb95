//! The `--json` reports the command line prints on stdout, as types: a tool that reads them
//! can build against these, and docs/REPORTS.md is their schema (a test reads every report
//! into its own types, built from that schema, refusing unknown fields). The per-file part of
//! a bake is [`BakeReport`] (with its [`Timings`]; a failed one is a [`BakeFailure`]);
//! `analyze` prints [`crate::analyze::AnalyzeReport`].

use std::path::{Path, PathBuf};
use std::time::Instant;

use lean_core::Error;
use lean_core::layout::Layout;
use lean_core::storage::TextureFormat;
use lean_core::validate::{Finding, Remedy};
use lean_format::sidecar::{Counts, Sidecar};
use serde::Serialize;

use crate::outputs::Outputs;

/// The version every report starts with (the baker's).
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// An error: its stable code (docs/VALIDATION.md), the file it concerns where it is not
/// the entry's own, and the message.
#[derive(Debug, Clone, Serialize)]
pub struct ErrorEntry<'a> {
    pub code: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub file: Option<&'a Path>,
    pub message: String,
}

/// `leanbake INPUT... --json`: one entry per input, in the order given.
#[derive(Debug, Clone, Serialize)]
pub struct BatchReport<'a> {
    pub version: &'static str,
    pub ok: usize,
    pub failed: usize,
    /// Of `ok`, how many were up to date and left alone (`--skip-unchanged`).
    pub skipped: usize,
    pub files: Vec<FileEntry<'a>>,
}

/// `leanbake gltf ASSET... --json`: one entry per asset, in the order given.
#[derive(Debug, Serialize)]
pub struct GltfBatchReport<'a> {
    pub version: &'static str,
    pub ok: usize,
    pub failed: usize,
    pub assets: Vec<GltfEntry<'a>>,
}

/// One asset of a [`GltfBatchReport`]: its report where it baked, else its error.
#[derive(Debug, Serialize)]
pub struct GltfEntry<'a> {
    pub input: &'a Path,
    pub ok: bool,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub report: Option<&'a crate::gltf::GltfReport>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<ErrorEntry<'a>>,
}

/// One input of a [`BatchReport`]: its report where it baked, else its error; the findings
/// either way.
#[derive(Debug, Clone, Serialize)]
pub struct FileEntry<'a> {
    pub input: &'a Path,
    pub ok: bool,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub report: Option<&'a BakeReport>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<ErrorEntry<'a>>,
    pub findings: &'a [Finding],
}

/// `leanbake verify LEAN1... --json`.
#[derive(Debug, Clone, Serialize)]
pub struct VerifyReport<'a> {
    pub version: &'static str,
    pub ok: usize,
    pub failed: usize,
    pub pairs: Vec<PairEntry<'a>>,
}

/// One pair of a [`VerifyReport`]: its bake id where it is one bake's, else the error
/// naming the file that does not belong.
#[derive(Debug, Clone, Serialize)]
pub struct PairEntry<'a> {
    pub lean1: &'a Path,
    pub ok: bool,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bake_id: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<ErrorEntry<'a>>,
}

/// `leanbake info FILE... --json`.
#[derive(Debug, Clone, Serialize)]
pub struct InfoReport<'a> {
    pub version: &'static str,
    pub ok: usize,
    pub failed: usize,
    pub files: Vec<InfoEntry<'a>>,
}

/// One file of an [`InfoReport`]: what it is, or why it cannot be described. `ok` is false
/// also where the file is described but its bake is torn or corrupt.
#[derive(Debug, Clone, Serialize)]
pub struct InfoEntry<'a> {
    pub file: &'a Path,
    pub ok: bool,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub info: Option<&'a crate::info::Info>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<ErrorEntry<'a>>,
}

/// `leanbake analyze INPUT --json` when the input cannot be analysed.
#[derive(Debug, Clone, Serialize)]
pub struct AnalyzeFailure<'a> {
    pub version: &'static str,
    /// Always false.
    pub ok: bool,
    pub input: &'a Path,
    pub error: ErrorEntry<'a>,
    pub findings: &'a [Finding],
}

/// Any command with `--json` that stops before it processes a file (a usage error, or a
/// parse error of the command line itself).
#[derive(Debug, Clone, Serialize)]
pub struct StopReport<'a> {
    pub version: &'static str,
    /// Always false.
    pub ok: bool,
    pub exit_code: u8,
    pub error: ErrorEntry<'a>,
}

/// Print a report as the command line does: pretty JSON and a newline on stdout.
pub fn print(report: &impl Serialize) {
    println!(
        "{}",
        serde_json::to_string_pretty(report).expect("reports serialise")
    );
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
    /// that stopped it, or a larger `BakeOptions::memory_budget`).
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

impl BakeReport {
    /// The report of a bake whose sidecar is `side`: its figures are the sidecar's, so the
    /// two always agree (a bake just written, or one skipped as up to date).
    pub(crate) fn of_sidecar(
        input: &Path,
        out: &Outputs,
        side: &Sidecar,
        findings: Vec<Finding>,
        timings: Timings,
    ) -> Self {
        Self {
            input: input.to_path_buf(),
            layout: side.layout,
            textures: out.textures().to_vec(),
            lean1: out.first().to_path_buf(),
            lean2: out.textures().get(1).cloned(),
            sidecar: out.sidecar(),
            bake_id: side.bake_id.clone(),
            skipped: false,
            width: side.width,
            height: side.height,
            levels: side.levels,
            format: side.format,
            scale: side.scale(),
            max_supported_power: side.max_supported_power,
            max_covariance_error: side.max_covariance_error,
            max_roughness_error: side.max_roughness_error,
            counts: side.counts,
            findings,
            timings,
        }
    }

    /// The report of a bake skipped because its outputs are up to date (from their sidecar).
    pub(crate) fn skipped(input: &Path, out: &Outputs, side: &Sidecar, total_ms: f64) -> Self {
        let timings = Timings {
            total_ms,
            ..Timings::default()
        };
        Self {
            skipped: true,
            ..Self::of_sidecar(input, out, side, Vec::new(), timings)
        }
    }
}

/// Milliseconds since `t`.
pub(crate) fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1000.0
}
