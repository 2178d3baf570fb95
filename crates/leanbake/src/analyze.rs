//! `leanbake analyze`: each filtering method's error against the ground-truth mixture, level by
//! level, with its cost beside it ("speed against error"), and a format recommendation.

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

use glam::{DVec2, DVec3};
use lean_core::accuracy::{self, Bc6hStudy, Bc6hVariant, LevelReport, Method, StoredFormats};
use lean_core::eval::Lobe;
use lean_core::mip::{LeanChain, Precision};
use lean_core::names::Named;
use lean_core::normal::YConvention;
use lean_core::storage::{PackOptions, StorageFormat};
use serde::Serialize;

use crate::bake::{self, BakeFailure, BakeOptions, Timings};
use crate::recommend::{Judged, Recommendation, explain, recommend};

/// Cost of one method.
#[derive(Debug, Clone, Serialize)]
pub struct MethodCost {
    /// Bake time per megapixel of input (MIP chain + packing; naive and Toksvig: chain of
    /// normals only), milliseconds.
    pub bake_ms_per_mpix: f64,
    /// Bytes per texel of what the method stores (both textures for LEAN; 1.5 for the
    /// roughness layout's BC5 and BC4).
    pub bytes_per_texel: f64,
    /// CPU time of one lobe evaluation (micro-benchmark), nanoseconds.
    pub eval_ns: f64,
    /// Largest base specular power the stored data supports (LEAN formats).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_supported_power: Option<f64>,
}

/// The whole report (`--json` prints it).
#[derive(Debug, Clone, Serialize)]
pub struct AnalyzeReport {
    pub input: String,
    pub base_power: f64,
    pub max_error: f64,
    pub levels: Vec<LevelReport>,
    pub timing: BTreeMap<String, MethodCost>,
    /// The smallest format within `max_error` of the best format's shortfall, with the
    /// reasons ([`crate::recommend`]).
    pub recommendation: Option<Recommendation>,
    pub decode: Timings,
}

/// Analyse one input.
pub fn analyze(
    input: &Path,
    opts: &BakeOptions,
    base_power: f64,
    max_error: f64,
    samples: usize,
) -> Result<AnalyzeReport, BakeFailure> {
    let mut timings = Timings::default();
    let prepared = bake::prepare(input, opts, &mut timings, None)?;
    let chain = prepared.chain;
    let (w, h) = chain.level_dims(0);
    let mpix = w as f64 * h as f64 / 1e6;

    // Bake cost: rebuild the chain and pack in each format, timed.
    let t = Instant::now();
    let rebuilt = LeanChain::build(chain.normals(), chain.edge(), Precision::F32);
    let chain_ms = t.elapsed().as_secs_f64() * 1000.0;
    drop(rebuilt);
    let mut timing = BTreeMap::new();
    let mut packs = Vec::new();
    for f in accuracy::STORED {
        let t = Instant::now();
        let p = f
            .pack_chain(&chain, &PackOptions::default())
            .map_err(|e| e.with_path(input))?;
        let pack_ms = t.elapsed().as_secs_f64() * 1000.0;
        timing.insert(
            Method::Lean(f).name().to_string(),
            MethodCost {
                bake_ms_per_mpix: (chain_ms + pack_ms) / mpix,
                bytes_per_texel: 2.0 * f.bytes_per_texel() as f64,
                eval_ns: eval_ns(true),
                max_supported_power: Some(p.max_power),
            },
        );
        packs.push((f, p));
    }
    let plain = MethodCost {
        bake_ms_per_mpix: chain_ms / mpix,
        bytes_per_texel: 4.0,
        eval_ns: eval_ns(false),
        max_supported_power: None,
    };
    timing.insert(Method::Naive.name().into(), plain.clone());
    timing.insert(Method::Toksvig.name().into(), plain);
    let mut clean = Vec::new();
    for f in accuracy::CLEAN_FORMATS {
        let t = Instant::now();
        let texture = lean_core::clean::texture(&chain, f, 0.0).map_err(|e| e.with_path(input))?;
        let clean_ms = t.elapsed().as_secs_f64() * 1000.0;
        timing.insert(
            Method::Clean(f).name().into(),
            MethodCost {
                bake_ms_per_mpix: (chain_ms + clean_ms) / mpix,
                // One RGBA texture, or a BC6H block per 16 texels.
                bytes_per_texel: lean_core::clean::bytes_per_texel(f),
                eval_ns: eval_ns(false),
                max_supported_power: Some(texture.stats.max_power()),
            },
        );
        clean.push((f, texture));
    }
    // The roughness layout: the export once, then each format's two textures.
    let t = Instant::now();
    let exported = lean_core::roughness::export(&chain, &accuracy::base_roughness(base_power))
        .map_err(|e| e.with_path(input))?;
    let export_ms = t.elapsed().as_secs_f64() * 1000.0;
    let mut roughness = Vec::new();
    for f in accuracy::ROUGHNESS_FORMATS {
        let t = Instant::now();
        let textures = lean_core::roughness::textures(&exported, f, YConvention::YUp, None)
            .expect("every format holds a roughness texture");
        roughness.push((Method::Roughness(f), textures));
        let encode_ms = t.elapsed().as_secs_f64() * 1000.0;
        timing.insert(
            Method::Roughness(f).name().into(),
            MethodCost {
                bake_ms_per_mpix: (chain_ms + export_ms + encode_ms) / mpix,
                bytes_per_texel: lean_core::roughness::bytes_per_texel(f),
                eval_ns: eval_ns(false),
                max_supported_power: None,
            },
        );
    }
    let t = Instant::now();
    roughness.push((Method::RoughnessOrmBc, accuracy::orm_bc_textures(&exported)));
    let encode_ms = t.elapsed().as_secs_f64() * 1000.0;
    timing.insert(
        Method::RoughnessOrmBc.name().into(),
        MethodCost {
            bake_ms_per_mpix: (chain_ms + export_ms + encode_ms) / mpix,
            // A BC5 and a BC7 block per 16 texels.
            bytes_per_texel: 2.0,
            eval_ns: eval_ns(false),
            max_supported_power: None,
        },
    );
    drop(exported);
    let mut studies = Vec::new();
    for v in Bc6hVariant::ALL {
        let t = Instant::now();
        let study = Bc6hStudy::encode(&chain, v);
        let study_ms = t.elapsed().as_secs_f64() * 1000.0;
        timing.insert(
            Method::Study(v).name().into(),
            MethodCost {
                bake_ms_per_mpix: (chain_ms + study_ms) / mpix,
                bytes_per_texel: v.bytes_per_texel(),
                eval_ns: eval_ns(v == Bc6hVariant::LeanPair),
                max_supported_power: Some(study.max_power()),
            },
        );
        studies.push(study);
    }
    // The analysis reads these textures rather than making them again.
    let stored = StoredFormats {
        formats: packs,
        clean,
        studies,
        roughness: Some((base_power, roughness)),
    };
    let levels = accuracy::analyze(&chain, &stored, base_power, samples);

    let recommendation = recommend(&levels, max_error);
    Ok(AnalyzeReport {
        input: input.display().to_string(),
        base_power,
        max_error,
        levels,
        timing,
        recommendation,
        decode: timings,
    })
}

/// Nanoseconds per density evaluation: anisotropic (LEAN) or isotropic lobe, fixed inputs.
fn eval_ns(anisotropic: bool) -> f64 {
    let lobe = if anisotropic {
        Lobe::from_moments(DVec2::new(0.1, -0.05), [0.03, 0.02, -0.004], 1.0 / 256.0)
    } else {
        Lobe::from_covariance(DVec2::new(0.1, -0.05), [0.0; 3], 1.0 / 256.0)
    };
    let n = 200_000;
    let t = Instant::now();
    let mut acc = 0.0;
    for i in 0..n {
        let a = i as f64 * 1e-5;
        let h = DVec3::new(a.sin() * 0.2, a.cos() * 0.2, 1.0).normalize();
        acc += lobe.ndf(std::hint::black_box(h));
    }
    std::hint::black_box(acc);
    t.elapsed().as_secs_f64() * 1e9 / n as f64
}

/// Columns the text report keeps within (a terminal's usual width).
const TEXT_WIDTH: usize = 100;

/// Methods per block of the per-level table, so that a block fits [`TEXT_WIDTH`].
const METHODS_PER_BLOCK: usize = 4;

/// The report as text: a summary of every method (its mean error over the filtered levels,
/// its worst, its cost) and the recommendation; with `levels`, every level's errors too, in
/// blocks of a few methods. Every line fits `TEXT_WIDTH` columns; `--json` has it all.
pub fn to_text(r: &AnalyzeReport, levels: bool) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let filtered: Vec<&LevelReport> = r.levels.iter().filter(|l| l.level > 0).collect();
    // The file's name: its full path (in `--json`) can be wider than the terminal.
    let name = Path::new(&r.input)
        .file_name()
        .map_or(r.input.clone(), |n| n.to_string_lossy().into_owned());
    let _ = writeln!(
        s,
        "{name}: base power {}, relative L2 error of the slope density",
        r.base_power
    );
    let _ = writeln!(
        s,
        "(mean: of each level's mean over levels 1-{}; worst: the largest p99 of any level)\n",
        r.levels.len().saturating_sub(1)
    );
    let _ = writeln!(
        s,
        "{:<20} {:>7} {:>7} {:>13} {:>9} {:>8} {:>8}",
        "method", "mean", "worst", "bake ms/MPix", "bytes/tx", "eval ns", "s_max"
    );
    for m in Method::ALL.map(Method::name) {
        let mean = if filtered.is_empty() {
            0.0
        } else {
            filtered.iter().map(|l| l.methods[m].mean).sum::<f64>() / filtered.len() as f64
        };
        let worst = r
            .levels
            .iter()
            .map(|l| l.methods[m].p99)
            .fold(0.0, f64::max);
        let c = &r.timing[m];
        let smax = c
            .max_supported_power
            .map_or("-".to_string(), |p| format!("{p:.0}"));
        let _ = writeln!(
            s,
            "{:<20} {:>7.4} {:>7.4} {:>13.1} {:>9} {:>8.1} {:>8}",
            m, mean, worst, c.bake_ms_per_mpix, c.bytes_per_texel, c.eval_ns, smax
        );
    }
    if levels {
        for block in Method::ALL.chunks(METHODS_PER_BLOCK) {
            let _ = write!(s, "\n{:>5} {:>11} {:>7}", "level", "size", "texels");
            for m in block.iter().map(|m| m.name()) {
                let _ = write!(s, " {m:>17}");
            }
            let _ = writeln!(s);
            for l in &r.levels {
                let _ = write!(
                    s,
                    "{:>5} {:>11} {:>7}",
                    l.level,
                    format!("{}x{}", l.size[0], l.size[1]),
                    l.sampled
                );
                for m in block.iter().map(|m| m.name()) {
                    let e = l.methods[m];
                    let _ = write!(s, " {:>8.4}/{:<8.4}", e.mean, e.p99);
                }
                let _ = writeln!(s);
            }
        }
        let _ = writeln!(s, "\n(each level: mean / p99 of the sampled texels)");
    } else {
        let _ = writeln!(s, "(every level's errors: --levels; everything: --json)");
    }
    let _ = writeln!(s);
    match &r.recommendation {
        Some(rec) => {
            // A unorm format's packing scale can cap the specular power below the base power:
            // then no level is exact, and that is the reason worth reading.
            let why = |j: &Judged| {
                if j.layout != "lean" {
                    return None;
                }
                let format = StorageFormat::from_name(&j.format)?;
                let s_max = r.timing[Method::Lean(format).name()].max_supported_power?;
                (s_max < r.base_power).then(|| {
                    format!(
                        "its largest supported power s_max = {s_max:.0} is below the base power {}",
                        r.base_power
                    )
                })
            };
            for line in explain(rec, r.max_error, &why).lines() {
                let _ = writeln!(s, "{}", wrap(line, TEXT_WIDTH));
            }
        }
        None => {
            let _ = writeln!(s, "recommended: none (no levels)");
        }
    }
    s
}

/// `line` broken at spaces into lines of at most `width` columns (a word longer than that
/// stays whole), the continuations indented under the line's own indent plus two.
fn wrap(line: &str, width: usize) -> String {
    let indent = line.len() - line.trim_start().len();
    let pad = " ".repeat(indent + 2);
    let mut out = String::new();
    let mut current = String::from(&line[..indent]);
    for word in line.split_whitespace() {
        let fresh = current.trim().is_empty();
        if !fresh && current.len() + 1 + word.len() > width {
            out.push_str(&current);
            out.push('\n');
            current = pad.clone();
        } else if !fresh {
            current.push(' ');
        }
        current.push_str(word);
    }
    out.push_str(&current);
    out
}
