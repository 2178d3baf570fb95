//! Which storage format a map needs, from `analyze`'s errors.
//!
//! A format's error at a level is the layout's model error (one Gaussian per texel, the same
//! in every format: `lean-f32`'s error) plus its storage cost (what its quantisation adds).
//! Judging that sum against an absolute budget fails every real map, because the model error
//! alone reaches 0.4-0.9 at the coarsest levels, where one Gaussian stands for a whole map. So
//! the two are judged apart:
//!
//! * each format by its *excess*: at each level, how far its error lies above the best format's
//!   there (which is `lean-f32`'s, the model error, up to sampling noise), the largest over the
//!   levels. The recommendation is the smallest format whose excess is at most `max_error`.
//! * the layout by its *shortfall*: at each level, how far the best format lies above the best
//!   method of all (naive and Toksvig included, which are not bake outputs). It is reported,
//!   not used to reject a format: every format shares it. (Naive filtering wins the L2 metric
//!   at the coarsest levels of mostly flat maps; docs/ACCURACY.md.)

use lean_core::accuracy::{LevelReport, Method, STORED};
use lean_core::names::Named;
use lean_core::storage::StorageFormat;
use serde::Serialize;

/// The decision, with its reasons.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Recommendation {
    /// The storage format recommended (a `--format` value); `None` when none is within
    /// `max_error` of the best format at every level.
    pub format: Option<String>,
    /// Every format judged, smallest first.
    pub judged: Vec<Judged>,
    /// The layout's largest shortfall against the best method of all.
    pub model: Shortfall,
}

/// One format's worst level against the best format there.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Judged {
    pub format: String,
    /// Bytes per texel of the pair.
    pub bytes_per_texel: usize,
    /// The largest amount by which its mean error exceeds the best format's, over the levels.
    pub excess: f64,
    /// The level of that excess.
    pub level: usize,
    /// Whether the excess is within `max_error`.
    pub accepted: bool,
}

/// How far the best format lies above the best method at its worst level.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Shortfall {
    pub shortfall: f64,
    pub level: usize,
    /// The best method there (a method name, as in the level table).
    pub best_method: String,
}

/// Formats smallest first; rgba16f before rgba16 at equal size (exact in floats, no scale).
const BY_SIZE: [StorageFormat; 4] = [
    StorageFormat::Rgba8Unorm,
    StorageFormat::Rgba16F,
    StorageFormat::Rgba16Unorm,
    StorageFormat::Rgba32F,
];

/// Judge every stored format on `levels` (`None` without levels).
pub fn recommend(levels: &[LevelReport], max_error: f64) -> Option<Recommendation> {
    debug_assert!(BY_SIZE.iter().all(|f| STORED.contains(f)));
    if levels.is_empty() {
        return None;
    }
    let error = |l: &LevelReport, f: StorageFormat| l.methods[Method::Lean(f).name()].mean;
    let best_format = |l: &LevelReport| {
        BY_SIZE
            .iter()
            .map(|&f| error(l, f))
            .fold(f64::INFINITY, f64::min)
    };
    // The worst level of `gap`, and the gap there (the first level on ties).
    let worst = |gap: &dyn Fn(&LevelReport) -> f64| {
        levels
            .iter()
            .map(|l| (l.level, gap(l)))
            .fold((0, f64::NEG_INFINITY), |a, b| if b.1 > a.1 { b } else { a })
    };
    let judged = BY_SIZE
        .iter()
        .map(|&f| {
            let (level, excess) = worst(&|l| error(l, f) - best_format(l));
            Judged {
                format: f.name().to_string(),
                bytes_per_texel: 2 * f.bytes_per_texel(),
                excess,
                level,
                accepted: excess <= max_error,
            }
        })
        .collect::<Vec<_>>();
    let best_method = |l: &LevelReport| {
        l.methods
            .iter()
            .min_by(|a, b| a.1.mean.total_cmp(&b.1.mean))
            .map(|(name, e)| (name.clone(), e.mean))
            .expect("a level has methods")
    };
    let (level, shortfall) = worst(&|l| best_format(l) - best_method(l).1);
    Some(Recommendation {
        format: judged.iter().find(|j| j.accepted).map(|j| j.format.clone()),
        judged,
        model: Shortfall {
            shortfall,
            level,
            best_method: best_method(&levels[level]).0,
        },
    })
}

/// The decision in words: the format, why each smaller one was not taken (with `why(j)`
/// appended where it says more), and the layout's own shortfall.
pub fn explain(
    r: &Recommendation,
    max_error: f64,
    why: &dyn Fn(&Judged) -> Option<String>,
) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    match r
        .judged
        .iter()
        .find(|j| Some(&j.format) == r.format.as_ref())
    {
        Some(j) => {
            let _ = write!(
                s,
                "recommended: {} ({} bytes/texel): at most {:.3} above the best format at any level (level {}), within {max_error}",
                j.format, j.bytes_per_texel, j.excess, j.level
            );
        }
        None => {
            let _ = write!(
                s,
                "recommended: none: no format stays within {max_error} of the best at every level"
            );
        }
    }
    for j in r
        .judged
        .iter()
        .take_while(|j| Some(&j.format) != r.format.as_ref())
    {
        let _ = write!(
            s,
            "\n  not {} ({} bytes/texel): {:.3} above the best format at level {}",
            j.format, j.bytes_per_texel, j.excess, j.level
        );
        if let Some(why) = why(j) {
            let _ = write!(s, "; {why}");
        }
    }
    let m = &r.model;
    if m.shortfall > max_error {
        let _ = write!(
            s,
            "\n  the LEAN layout itself: {:.3} above {} at level {} (one Gaussian per texel; every format shares this)",
            m.shortfall, m.best_method, m.level
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use lean_core::accuracy::ErrorStats;

    /// A level whose methods have the mean errors `errors` (in [`Method::ALL`] order).
    fn level(k: usize, errors: [f64; 7]) -> LevelReport {
        LevelReport {
            level: k,
            size: [1, 1],
            sampled: 1,
            methods: Method::ALL
                .iter()
                .zip(errors)
                .map(|(m, mean)| (m.name().to_string(), ErrorStats { mean, p99: mean }))
                .collect(),
        }
    }

    // Method::ALL order: naive, toksvig, lean-f32, lean-f16, lean-unorm16, lean-unorm8, clean.

    #[test]
    fn the_smallest_format_within_the_budget_of_the_best_format_wins() {
        let levels = [
            level(0, [0.0, 0.0, 0.0, 0.01, 0.02, 0.30, 0.0]),
            level(1, [0.4, 0.2, 0.10, 0.11, 0.12, 0.14, 0.12]),
        ];
        let r = recommend(&levels, 0.05).unwrap();
        assert_eq!(r.format.as_deref(), Some("rgba16f"));
        let rgba8 = &r.judged[0];
        assert_eq!(
            (rgba8.format.as_str(), rgba8.level, rgba8.accepted),
            ("rgba8", 0, false)
        );
        assert!((rgba8.excess - 0.30).abs() < 1e-12);
        // A looser budget takes rgba8; the layout is the best method at both levels.
        assert_eq!(
            recommend(&levels, 0.35).unwrap().format.as_deref(),
            Some("rgba8")
        );
        assert!(r.model.shortfall.abs() < 1e-12);
    }

    #[test]
    fn a_method_better_than_the_layout_is_reported_and_does_not_reject_the_formats() {
        // Naive filtering wins level 1 by 0.5: no format could meet an absolute budget there.
        let levels = [
            level(0, [0.0, 0.0, 0.0, 0.001, 0.02, 0.6, 0.0]),
            level(1, [0.3, 0.7, 0.8, 0.8, 0.81, 0.9, 0.8]),
        ];
        let r = recommend(&levels, 0.05).unwrap();
        assert_eq!(r.format.as_deref(), Some("rgba16f"));
        assert_eq!((r.model.level, r.model.best_method.as_str()), (1, "naive"));
        assert!((r.model.shortfall - 0.5).abs() < 1e-12);
        let text = explain(&r, 0.05, &|j| {
            (j.format == "rgba8").then(|| "a reason".into())
        });
        assert!(
            text.contains(
                "not rgba8 (8 bytes/texel): 0.600 above the best format at level 0; a reason"
            ),
            "{text}"
        );
        assert!(text.contains("recommended: rgba16f"), "{text}");
        assert!(
            text.contains("not rgba8") && text.contains("above naive at level 1"),
            "{text}"
        );
    }

    #[test]
    fn no_format_within_a_tiny_budget_is_said_so() {
        // rgba16f best at level 0, rgba32f at level 1: each is above the other somewhere.
        let levels = [
            level(0, [0.0, 0.0, 0.02, 0.01, 0.03, 0.3, 0.0]),
            level(1, [0.4, 0.2, 0.10, 0.11, 0.12, 0.14, 0.12]),
        ];
        let r = recommend(&levels, 0.001).unwrap();
        assert_eq!(r.format, None);
        assert!(explain(&r, 0.001, &|_| None).starts_with("recommended: none"));
        assert!(recommend(&[], 0.05).is_none());
    }
}
