//! `leanbake analyze` end to end: the JSON schema of issue 6, read into test-side types, and
//! the text report.

mod common;

use std::collections::BTreeMap;

use common::*;
use serde::Deserialize;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Report {
    input: String,
    base_power: f64,
    max_error: f64,
    levels: Vec<Level>,
    timing: BTreeMap<String, Cost>,
    recommendation: Option<Recommendation>,
    #[allow(dead_code)]
    decode: serde_json::Value,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Recommendation {
    layout: Option<String>,
    format: Option<String>,
    judged: Vec<Judged>,
    model: Shortfall,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Judged {
    layout: String,
    format: String,
    method: String,
    bytes_per_texel: f64,
    excess: f64,
    level: usize,
    accepted: bool,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Shortfall {
    shortfall: f64,
    level: usize,
    best_method: String,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Level {
    level: usize,
    size: [u32; 2],
    sampled: usize,
    methods: BTreeMap<String, Stats>,
    variance_filter_deficit: Stats,
}

#[derive(Deserialize, Clone, Copy)]
#[serde(deny_unknown_fields)]
struct Stats {
    mean: f64,
    p99: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Cost {
    bake_ms_per_mpix: f64,
    bytes_per_texel: f64,
    eval_ns: f64,
    #[serde(default)]
    max_supported_power: Option<f64>,
}

const METHODS: [&str; 18] = [
    "naive",
    "toksvig",
    "lean-f32",
    "lean-f16",
    "lean-unorm16",
    "lean-unorm8",
    "clean-f32",
    "clean-f16",
    "clean-bc",
    "roughness-f32",
    "roughness-f16",
    "roughness-unorm16",
    "roughness-unorm8",
    "roughness-bc",
    "clean-bc6h-signed",
    "clean-bc6h-variance",
    "lean-bc6h",
    "roughness-bc-orm",
];

/// The recommendation's candidates, cheapest first: (layout, format, method, bytes/texel).
const CANDIDATES: [(&str, &str, &str, f64); 12] = [
    ("clean", "bc", "clean-bc", 1.0),
    ("roughness", "bc", "roughness-bc", 1.5),
    ("roughness", "rgba8", "roughness-unorm8", 5.0),
    ("clean", "rgba16f", "clean-f16", 8.0),
    ("lean", "rgba8", "lean-unorm8", 8.0),
    ("roughness", "rgba16f", "roughness-f16", 10.0),
    ("roughness", "rgba16", "roughness-unorm16", 10.0),
    ("lean", "rgba16f", "lean-f16", 16.0),
    ("clean", "rgba32f", "clean-f32", 16.0),
    ("lean", "rgba16", "lean-unorm16", 16.0),
    ("roughness", "rgba32f", "roughness-f32", 20.0),
    ("lean", "rgba32f", "lean-f32", 32.0),
];

/// The recommendation recomputed from a report's levels: the cheapest candidate whose mean
/// error at every level is within `max_error` of the best candidate's there.
fn recomputed(r: &Report) -> Option<(String, String)> {
    CANDIDATES.iter().find_map(|(layout, format, method, _)| {
        let worst = r
            .levels
            .iter()
            .map(|l| {
                let best = CANDIDATES
                    .iter()
                    .map(|c| l.methods[c.2].mean)
                    .fold(f64::INFINITY, f64::min);
                l.methods[*method].mean - best
            })
            .fold(f64::NEG_INFINITY, f64::max);
        (worst <= r.max_error).then(|| (layout.to_string(), format.to_string()))
    })
}

#[test]
fn json_report_follows_the_schema_and_ranks_formats_by_precision() {
    let input = shared("normal_maps/water_normals.png");
    let out = leanbake(&[
        std::ffi::OsStr::new("analyze"),
        input.as_os_str(),
        "--json".as_ref(),
        "--base-power".as_ref(),
        "128".as_ref(),
        "--max-error".as_ref(),
        "0.1".as_ref(),
    ]);
    assert_eq!(out.code, 0, "{}", out.stderr);
    let r: Report = serde_json::from_str(&out.stdout).expect("schema");
    assert!(r.input.ends_with("water_normals.png"));
    assert_eq!((r.base_power, r.max_error), (128.0, 0.1));
    assert_eq!(r.levels.len(), 10);
    for (k, l) in r.levels.iter().enumerate() {
        assert_eq!(l.level, k);
        assert_eq!(l.size, [512 >> k, 512 >> k]);
        assert!(l.sampled >= 1 && l.sampled <= 1024);
        for m in METHODS {
            let s = l.methods[m];
            assert!(s.mean.is_finite() && s.p99 >= 0.0, "{m}");
        }
        // Storage precision orders the LEAN formats (same moments, coarser quantisation).
        assert!(
            l.methods["lean-f32"].mean <= l.methods["lean-unorm8"].mean + 1e-9,
            "level {k}"
        );
        // Half the spread of B over a quad, relative to the quad's variance: in 0..1.
        let d = l.variance_filter_deficit;
        assert!(
            (0.0..=1.0).contains(&d.mean) && d.mean <= d.p99 + 1e-12,
            "level {k}"
        );
    }
    for m in METHODS {
        let c = &r.timing[m];
        assert!(c.bake_ms_per_mpix > 0.0 && c.eval_ns > 0.0 && c.bytes_per_texel > 0.0);
        assert_eq!(
            c.max_supported_power.is_some(),
            m.starts_with("lean") || m.starts_with("clean"),
            "{m}"
        );
    }
    assert_eq!(r.timing["lean-unorm8"].bytes_per_texel, 8.0);
    assert_eq!(r.timing["lean-f32"].bytes_per_texel, 32.0);
    assert_eq!(r.timing["clean-f32"].bytes_per_texel, 16.0);
    assert_eq!(r.timing["clean-f16"].bytes_per_texel, 8.0);
    // The roughness layout: four channels and one; a BC5 block (16 bytes) and a BC4 block
    // (8) for 16 texels.
    assert_eq!(r.timing["roughness-unorm8"].bytes_per_texel, 5.0);
    assert_eq!(r.timing["roughness-f16"].bytes_per_texel, 10.0);
    assert_eq!(r.timing["roughness-f32"].bytes_per_texel, 20.0);
    assert_eq!(r.timing["roughness-bc"].bytes_per_texel, 24.0 / 16.0);
    // BC6H: a 16-byte block for 16 texels, per texture.
    assert_eq!(r.timing["clean-bc"].bytes_per_texel, 1.0);
    assert_eq!(r.timing["lean-bc6h"].bytes_per_texel, 2.0);
    // BC5 and a BC7 ORM block.
    assert_eq!(r.timing["roughness-bc-orm"].bytes_per_texel, 2.0);
    // The recommendation, recomputed here from the report's own levels: each candidate's
    // excess over the best candidate at each level, the smallest within --max-error.
    let expected = recomputed(&r);
    let rec = r.recommendation.expect("a recommendation");
    let candidates = CANDIDATES;
    assert_eq!(rec.judged.len(), candidates.len());
    let mut want = None;
    for ((layout, name, method, bytes), j) in candidates.iter().zip(&rec.judged) {
        let excess = |l: &Level| {
            let best = candidates
                .iter()
                .map(|c| l.methods[c.2].mean)
                .fold(f64::INFINITY, f64::min);
            l.methods[*method].mean - best
        };
        let worst = r
            .levels
            .iter()
            .map(excess)
            .fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(
            (
                j.layout.as_str(),
                j.format.as_str(),
                j.method.as_str(),
                j.bytes_per_texel
            ),
            (*layout, *name, *method, *bytes)
        );
        assert!(
            (j.excess - worst).abs() < 1e-12 && (excess(&r.levels[j.level]) - worst).abs() < 1e-12
        );
        assert_eq!(j.accepted, worst <= 0.1, "{name}");
        if j.accepted && want.is_none() {
            want = Some((layout.to_string(), name.to_string()));
        }
    }
    assert_eq!(rec.layout.zip(rec.format), want);
    assert_eq!(expected, want);
    // On this real map something is recommended (the absolute budget of earlier versions
    // recommended nothing on every real map): the pair in rgba16f, since rgba8 caps the power
    // at s_max ~25 and the roughness layout's isotropic lobe is 0.14 above LEAN's at level 3.
    assert_eq!(want, Some(("lean".to_string(), "rgba16f".to_string())));
    assert!(rec.model.shortfall >= 0.0 && rec.model.level < r.levels.len());
    assert!(METHODS.contains(&rec.model.best_method.as_str()));
}

#[test]
fn text_report_summarises_every_method_within_100_columns_and_recommends() {
    let input = shared("normal_maps/r_normal_map.png");
    let out = leanbake(&[
        std::ffi::OsStr::new("analyze"),
        input.as_os_str(),
        "--assume-linear".as_ref(),
    ]);
    assert_eq!(out.code, 0, "{}", out.stderr);
    // The line names what the report's own numbers call for (recomputed from --json).
    let json = leanbake(&[
        std::ffi::OsStr::new("analyze"),
        input.as_os_str(),
        "--assume-linear".as_ref(),
        "--json".as_ref(),
    ]);
    let report: Report = serde_json::from_str(&json.stdout).expect("schema");
    let (layout, format) = recomputed(&report).expect("something is recommended");
    assert!(
        out.stdout.contains(&format!(
            "recommended: --layout {layout} --format {format} ("
        )),
        "{layout} {format}: {}",
        out.stdout
    );
    // rgba8's scale caps this map's specular power far below the default base power 256.
    assert!(
        out.stdout.contains("not lean rgba8") && out.stdout.contains("is below the base power 256"),
        "{}",
        out.stdout
    );
    // A summary that fits a terminal: no level rows, a row per method whose mean is the
    // mean of the levels' means from level 1 on (recomputed from --json), 100 columns at most.
    let level_rows = |text: &str| {
        text.lines()
            .filter(|l| l.trim_start().starts_with(char::is_numeric))
            .count()
    };
    assert_eq!(level_rows(&out.stdout), 0, "{}", out.stdout);
    let widest = |text: &str| text.lines().map(|l| l.chars().count()).max().unwrap_or(0);
    assert!(widest(&out.stdout) <= 100, "{}", out.stdout);
    for m in METHODS {
        let filtered: Vec<f64> = report.levels[1..]
            .iter()
            .map(|l| l.methods[m].mean)
            .collect();
        let mean = filtered.iter().sum::<f64>() / filtered.len() as f64;
        let row = out
            .stdout
            .lines()
            .find(|l| l.split_whitespace().next() == Some(m))
            .unwrap_or_else(|| panic!("no row for {m}: {}", out.stdout));
        let shown: f64 = row.split_whitespace().nth(1).unwrap().parse().unwrap();
        assert!((shown - mean).abs() <= 5e-5, "{m}: {shown} vs {mean}");
    }
    // --levels adds every level, in blocks of methods that fit the same width.
    let detail = leanbake(&[
        std::ffi::OsStr::new("analyze"),
        input.as_os_str(),
        "--assume-linear".as_ref(),
        "--levels".as_ref(),
    ]);
    assert_eq!(detail.code, 0, "{}", detail.stderr);
    assert_eq!(
        level_rows(&detail.stdout),
        report.levels.len() * METHODS.len().div_ceil(4),
        "{}",
        detail.stdout
    );
    assert!(widest(&detail.stdout) <= 100, "{}", detail.stdout);
    // A bad input is an error naming the file.
    let out = leanbake(&[std::ffi::OsStr::new("analyze"), "missing.png".as_ref()]);
    assert_eq!(out.code, 1);
    assert!(out.stderr.contains("missing.png"));
}
