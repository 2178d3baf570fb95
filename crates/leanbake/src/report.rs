//! The `--json` reports the command line prints on stdout, as types: a tool that reads them
//! can build against these, and docs/REPORTS.md is their schema (a test reads every report
//! into its own types, built from that schema, refusing unknown fields). The per-file part of
//! a bake is [`crate::bake::BakeReport`]; `analyze` prints [`crate::analyze::AnalyzeReport`].

use std::path::Path;

use lean_core::validate::Finding;
use serde::Serialize;

use crate::bake::BakeReport;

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
