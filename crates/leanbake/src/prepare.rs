//! The first half of every layout's bake: the input read, hashed, validated, decoded into
//! normals and filtered into the MIP chain, level 0 handed to the writer as it comes
//! ([`PassSink`]) where the layout can take it.

use std::path::Path;
use std::time::Instant;

use lean_core::Error;
use lean_core::input;
use lean_core::mip::LeanChain;
use lean_core::normal;
use lean_core::pass::{self, PassSink, Streamed};
use lean_core::validate::{self, CheckOptions, Finding, Severity};
use sha2::{Digest, Sha256};

use crate::options::BakeOptions;
use crate::report::{BakeFailure, Timings, ms};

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
    prepare_bytes(input, &bytes, None, opts, timings, sink)
}

/// The SHA-256 of an input's bytes, hex.
pub fn input_hash(bytes: &[u8]) -> String {
    hex(&Sha256::digest(bytes))
}

/// [`prepare`] of an input already read (`input` names it in errors and for its extension).
pub fn prepare_bytes(
    input: &Path,
    bytes: &[u8],
    known_hash: Option<String>,
    opts: &BakeOptions,
    timings: &mut Timings,
    sink: Option<&dyn PassSink>,
) -> std::result::Result<Prepared, BakeFailure> {
    let t = Instant::now();
    // The input's hash beside the decoder, unless the caller needed it before.
    let hash = |b: &[u8]| known_hash.unwrap_or_else(|| input_hash(b));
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
            pass::decode_streaming(bytes, input, hash, &opts.decode, opts.precision, sink);
        (h, streamed.map_err(|e| e.with_path(input))?)
    } else {
        let (h, raw) = rayon::join(|| hash(bytes), || input::decode(bytes, input));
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

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}
