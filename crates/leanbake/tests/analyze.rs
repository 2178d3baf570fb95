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
    format: Option<String>,
    judged: Vec<Judged>,
    model: Shortfall,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Judged {
    format: String,
    bytes_per_texel: usize,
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
    bytes_per_texel: usize,
    eval_ns: f64,
    #[serde(default)]
    max_supported_power: Option<f64>,
}

const METHODS: [&str; 7] = [
    "naive",
    "toksvig",
    "lean-f32",
    "lean-f16",
    "lean-unorm16",
    "lean-unorm8",
    "clean-f32",
];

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
    }
    for m in METHODS {
        let c = &r.timing[m];
        assert!(c.bake_ms_per_mpix > 0.0 && c.eval_ns > 0.0 && c.bytes_per_texel > 0);
        assert_eq!(c.max_supported_power.is_some(), m.starts_with("lean"));
    }
    assert_eq!(r.timing["lean-unorm8"].bytes_per_texel, 8);
    assert_eq!(r.timing["lean-f32"].bytes_per_texel, 32);
    assert_eq!(r.timing["clean-f32"].bytes_per_texel, 16);
    // The recommendation, recomputed here from the report's own levels: each format's
    // excess over the best format at each level, the smallest format within --max-error.
    let rec = r.recommendation.expect("a recommendation");
    let formats = [
        ("rgba8", "lean-unorm8", 8),
        ("rgba16f", "lean-f16", 16),
        ("rgba16", "lean-unorm16", 16),
        ("rgba32f", "lean-f32", 32),
    ];
    let mut want = None;
    for ((name, method, bytes), j) in formats.iter().zip(&rec.judged) {
        let excess = |l: &Level| {
            let best = formats
                .iter()
                .map(|f| l.methods[f.1].mean)
                .fold(f64::INFINITY, f64::min);
            l.methods[*method].mean - best
        };
        let worst = r
            .levels
            .iter()
            .map(excess)
            .fold(f64::NEG_INFINITY, f64::max);
        assert_eq!((j.format.as_str(), j.bytes_per_texel), (*name, *bytes));
        assert!(
            (j.excess - worst).abs() < 1e-12 && (excess(&r.levels[j.level]) - worst).abs() < 1e-12
        );
        assert_eq!(j.accepted, worst <= 0.1, "{name}");
        if j.accepted && want.is_none() {
            want = Some(name.to_string());
        }
    }
    assert_eq!(rec.format, want);
    // On this real map something is recommended (the absolute budget of earlier versions
    // recommended nothing on every real map), and it is not rgba8 at s = 128 (s_max ~30).
    assert_eq!(rec.format.as_deref(), Some("rgba16f"));
    assert!(rec.model.shortfall >= 0.0 && rec.model.level < r.levels.len());
    assert!(METHODS.contains(&rec.model.best_method.as_str()));
}

#[test]
fn text_report_has_a_row_per_level_and_a_recommendation() {
    let input = shared("normal_maps/r_normal_map.png");
    let out = leanbake(&[
        std::ffi::OsStr::new("analyze"),
        input.as_os_str(),
        "--assume-linear".as_ref(),
    ]);
    assert_eq!(out.code, 0, "{}", out.stderr);
    assert!(
        out.stdout.contains("recommended: rgba16f"),
        "{}",
        out.stdout
    );
    // rgba8's scale caps this map's specular power far below the default base power 256.
    assert!(
        out.stdout.contains("not rgba8") && out.stdout.contains("is below the base power 256"),
        "{}",
        out.stdout
    );
    assert_eq!(
        out.stdout
            .lines()
            .filter(|l| l.trim_start().starts_with(char::is_numeric))
            .count(),
        9,
        "{}",
        out.stdout
    );
    // A bad input is an error naming the file.
    let out = leanbake(&[std::ffi::OsStr::new("analyze"), "missing.png".as_ref()]);
    assert_eq!(out.code, 1);
    assert!(out.stderr.contains("missing.png"));
}
