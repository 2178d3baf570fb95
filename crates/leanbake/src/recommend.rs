//! Which bake output a map needs, from `analyze`'s errors: a layout (the LEAN pair, or the
//! roughness layout's normal and roughness textures) in a format.
//!
//! A candidate's error at a level is its layout's model error (LEAN's anisotropic Gaussian
//! per texel, or the roughness layout's isotropic one) plus its storage cost (what its
//! quantisation adds). Judging that sum against an absolute budget fails every real map,
//! because the model error alone reaches 0.4-0.9 at the coarsest levels, where one Gaussian
//! stands for a whole map. So the candidates are judged against each other:
//!
//! * each by its *excess*: at each level, how far its error lies above the best candidate's
//!   there, the largest over the levels. For the LEAN formats this is their storage cost
//!   (`lean-f32` carries the model error); for the roughness layout it adds what an isotropic
//!   lobe loses against LEAN's on anisotropic footprints. The recommendation is the smallest
//!   candidate (bytes per texel) whose excess is at most `max_error`.
//! * the best candidate by its *shortfall*: at each level, how far it lies above the best
//!   method of all (naive and Toksvig included, which are not bake outputs). It is reported,
//!   not used to reject a candidate: every candidate shares it. (Naive filtering wins the L2
//!   metric at the coarsest levels of mostly flat maps; docs/ACCURACY.md.)

use lean_core::accuracy::{LevelReport, Method};
use lean_core::layout::Layout;
use lean_core::names::Named;
use lean_core::storage::{StorageFormat, TextureFormat};
use serde::Serialize;

/// The decision, with its reasons.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Recommendation {
    /// The layout recommended (a `--layout` value); `None` when no candidate is within
    /// `max_error` of the best at every level.
    pub layout: Option<String>,
    /// Its storage format (a `--format` value).
    pub format: Option<String>,
    /// Every candidate judged, smallest first.
    pub judged: Vec<Judged>,
    /// The best candidate's largest shortfall against the best method of all.
    pub model: Shortfall,
}

/// One candidate's worst level against the best candidate there.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Judged {
    pub layout: String,
    pub format: String,
    /// Its method in the level table (`lean-f16`, `roughness-unorm8`, ...).
    pub method: String,
    /// Bytes per texel of its textures together (1.5 for BC5 and BC4).
    pub bytes_per_texel: f64,
    /// The largest amount by which its mean error exceeds the best candidate's, over the
    /// levels.
    pub excess: f64,
    /// The level of that excess.
    pub level: usize,
    /// Whether the excess is within `max_error`.
    pub accepted: bool,
}

/// How far the best candidate lies above the best method at its worst level.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Shortfall {
    pub shortfall: f64,
    pub level: usize,
    /// The best method there (a method name, as in the level table).
    pub best_method: String,
}

/// A bake output: a layout in a format.
#[derive(Debug, Clone, Copy)]
struct Candidate(Layout, TextureFormat);

impl Candidate {
    fn method(self) -> Method {
        match (self.0, self.1) {
            (Layout::Lean, f) => Method::Lean(f.channel_type()),
            (Layout::Roughness, f) => Method::Roughness(f),
            (Layout::Clean, f) => Method::Clean(f),
        }
    }

    /// The pair's two four-channel textures; the roughness layout's
    /// ([`lean_core::roughness::bytes_per_texel`]); CLEAN's one texture
    /// ([`lean_core::clean::bytes_per_texel`]).
    fn bytes_per_texel(self) -> f64 {
        match self.0 {
            Layout::Lean => 2.0 * self.1.channel_type().bytes_per_texel() as f64,
            Layout::Roughness => lean_core::roughness::bytes_per_texel(self.1),
            Layout::Clean => lean_core::clean::bytes_per_texel(self.1),
        }
    }
}

const fn plain(layout: Layout, format: StorageFormat) -> Candidate {
    Candidate(layout, TextureFormat::Plain(format))
}

/// Candidates smallest first; at equal size the roughness layout first (any engine reads
/// it), then float before unorm (exact in floats, no scale), then the pair before CLEAN (the
/// pair's lobe is never the worse model). The pair is never block-compressed, and CLEAN is
/// float or BC6H.
const CANDIDATES: [Candidate; 12] = [
    Candidate(Layout::Clean, TextureFormat::Bc),
    Candidate(Layout::Roughness, TextureFormat::Bc),
    plain(Layout::Roughness, StorageFormat::Rgba8Unorm),
    plain(Layout::Clean, StorageFormat::Rgba16F),
    plain(Layout::Lean, StorageFormat::Rgba8Unorm),
    plain(Layout::Roughness, StorageFormat::Rgba16F),
    plain(Layout::Roughness, StorageFormat::Rgba16Unorm),
    plain(Layout::Lean, StorageFormat::Rgba16F),
    plain(Layout::Clean, StorageFormat::Rgba32F),
    plain(Layout::Lean, StorageFormat::Rgba16Unorm),
    plain(Layout::Roughness, StorageFormat::Rgba32F),
    plain(Layout::Lean, StorageFormat::Rgba32F),
];

/// Judge every candidate on `levels` (`None` without levels).
pub fn recommend(levels: &[LevelReport], max_error: f64) -> Option<Recommendation> {
    debug_assert!(
        CANDIDATES
            .windows(2)
            .all(|w| w[0].bytes_per_texel() <= w[1].bytes_per_texel())
    );
    if levels.is_empty() {
        return None;
    }
    let error = |l: &LevelReport, c: Candidate| l.methods[c.method().name()].mean;
    let best_candidate = |l: &LevelReport| {
        CANDIDATES
            .iter()
            .map(|&c| error(l, c))
            .fold(f64::INFINITY, f64::min)
    };
    // The worst level of `gap`, and the gap there (the first level on ties).
    let worst = |gap: &dyn Fn(&LevelReport) -> f64| {
        levels
            .iter()
            .map(|l| (l.level, gap(l)))
            .fold((0, f64::NEG_INFINITY), |a, b| if b.1 > a.1 { b } else { a })
    };
    let judged = CANDIDATES
        .iter()
        .map(|&c| {
            let (level, excess) = worst(&|l| error(l, c) - best_candidate(l));
            Judged {
                layout: c.0.name().to_string(),
                format: c.1.name().to_string(),
                method: c.method().name().to_string(),
                bytes_per_texel: c.bytes_per_texel(),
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
    let (level, shortfall) = worst(&|l| best_candidate(l) - best_method(l).1);
    let chosen = judged.iter().find(|j| j.accepted);
    Some(Recommendation {
        layout: chosen.map(|j| j.layout.clone()),
        format: chosen.map(|j| j.format.clone()),
        judged: judged.clone(),
        model: Shortfall {
            shortfall,
            level,
            best_method: best_method(levels.iter().find(|l| l.level == level).expect("a level")).0,
        },
    })
}

/// The decision in words: the candidate, why each smaller one was not taken (with `why(j)`
/// appended where it says more), and the best candidate's own shortfall.
pub fn explain(
    r: &Recommendation,
    max_error: f64,
    why: &dyn Fn(&Judged) -> Option<String>,
) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let chosen =
        |j: &&Judged| Some(&j.layout) == r.layout.as_ref() && Some(&j.format) == r.format.as_ref();
    match r.judged.iter().find(chosen) {
        Some(j) => {
            let _ = write!(
                s,
                "recommended: --layout {} --format {} ({} bytes/texel): at most {:.3} above the best candidate at any level (level {}), within {max_error}",
                j.layout, j.format, j.bytes_per_texel, j.excess, j.level
            );
        }
        None => {
            let _ = write!(
                s,
                "recommended: none: no layout and format stays within {max_error} of the best at every level"
            );
        }
    }
    for j in r.judged.iter().take_while(|j| !chosen(j)) {
        let _ = write!(
            s,
            "\n  not {} {} ({} bytes/texel): {:.3} above the best candidate at level {}",
            j.layout, j.format, j.bytes_per_texel, j.excess, j.level
        );
        if let Some(why) = why(j) {
            let _ = write!(s, "; {why}");
        }
    }
    let m = &r.model;
    if m.shortfall > max_error {
        let _ = write!(
            s,
            "\n  the best bake output itself: {:.3} above {} at level {} (one Gaussian per texel; every candidate shares this)",
            m.shortfall, m.best_method, m.level
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use lean_core::accuracy::ErrorStats;

    /// A level whose methods have the mean errors `errors`: naive, toksvig, the LEAN formats
    /// (f32, f16, unorm16, unorm8), clean (f32, f16), the roughness formats in the same
    /// order and bc; clean in bc and the BC6H study's variants far off (1.0).
    fn level(k: usize, errors: [f64; 13]) -> LevelReport {
        level_with_clean_bc(k, errors, 1.0)
    }

    /// [`level`] with clean in bc at `clean_bc`.
    fn level_with_clean_bc(k: usize, errors: [f64; 13], clean_bc: f64) -> LevelReport {
        let mut named: Vec<(&str, f64)> = [
            "naive",
            "toksvig",
            "lean-f32",
            "lean-f16",
            "lean-unorm16",
            "lean-unorm8",
            "clean-f32",
            "clean-f16",
            "roughness-f32",
            "roughness-f16",
            "roughness-unorm16",
            "roughness-unorm8",
            "roughness-bc",
        ]
        .into_iter()
        .zip(errors)
        .collect();
        named.push(("clean-bc", clean_bc));
        let methods: std::collections::BTreeMap<String, ErrorStats> = Method::ALL
            .iter()
            .map(|m| {
                let mean = named.iter().find(|n| n.0 == m.name()).map_or(1.0, |n| n.1);
                (m.name().to_string(), ErrorStats { mean, p99: mean })
            })
            .collect();
        LevelReport {
            level: k,
            size: [1, 1],
            sampled: 1,
            methods,
            variance_filter_deficit: ErrorStats {
                mean: 0.0,
                p99: 0.0,
            },
        }
    }

    #[test]
    fn the_smallest_candidate_within_the_budget_of_the_best_wins() {
        // The roughness layout loses 0.2 at level 1 (an anisotropic footprint): the pair in
        // rgba16f is the smallest within 0.05.
        let levels = [
            level(
                0,
                [
                    0.0, 0.0, 0.0, 0.01, 0.02, 0.30, 0.0, 0.01, 0.0, 0.01, 0.02, 0.3, 0.5,
                ],
            ),
            level(
                1,
                [
                    0.4, 0.2, 0.10, 0.11, 0.12, 0.14, 0.12, 0.3, 0.3, 0.3, 0.3, 0.35, 0.4,
                ],
            ),
        ];
        let r = recommend(&levels, 0.05).unwrap();
        assert_eq!(
            (r.layout.as_deref(), r.format.as_deref()),
            (Some("lean"), Some("rgba16f"))
        );
        let names = |j: &Judged| (j.layout.clone(), j.format.clone(), j.bytes_per_texel);
        assert_eq!(names(&r.judged[0]), ("clean".into(), "bc".into(), 1.0));
        assert_eq!(names(&r.judged[1]), ("roughness".into(), "bc".into(), 1.5));
        let third = &r.judged[2];
        assert_eq!(names(third), ("roughness".into(), "rgba8".into(), 5.0));
        assert!((third.excess - 0.30).abs() < 1e-12 && !third.accepted);
        assert_eq!(r.judged[3].bytes_per_texel, 8.0);
        // A looser budget takes the smallest candidate; the pair is the best method at both
        // levels, so nothing falls short.
        let loose = recommend(&levels, 0.35).unwrap();
        assert_eq!(
            (loose.layout.as_deref(), loose.format.as_deref()),
            (Some("roughness"), Some("rgba8"))
        );
        assert!(r.model.shortfall.abs() < 1e-12);
    }

    #[test]
    fn an_isotropic_map_takes_the_roughness_layout() {
        // Where the roughness layout is as good as the pair, its 5 bytes win.
        let levels = [
            level(
                0,
                [
                    0.0, 0.0, 0.0, 0.0, 0.01, 0.02, 0.0, 0.0, 0.0, 0.0, 0.01, 0.03, 0.1,
                ],
            ),
            level(
                1,
                [
                    0.3, 0.2, 0.10, 0.10, 0.11, 0.12, 0.10, 0.10, 0.10, 0.10, 0.11, 0.13, 0.3,
                ],
            ),
        ];
        let r = recommend(&levels, 0.05).unwrap();
        assert_eq!(
            (r.layout.as_deref(), r.format.as_deref()),
            (Some("roughness"), Some("rgba8"))
        );
        let text = explain(&r, 0.05, &|_| None);
        assert!(
            text.starts_with("recommended: --layout roughness --format rgba8 (5 bytes/texel)"),
            "{text}"
        );
        assert!(
            text.contains(
                "not roughness bc (1.5 bytes/texel): 0.200 above the best candidate at level 1"
            ),
            "{text}"
        );
    }

    #[test]
    fn block_compression_wins_where_it_costs_little() {
        let levels = [
            level(
                0,
                [
                    0.0, 0.0, 0.0, 0.0, 0.01, 0.02, 0.0, 0.0, 0.0, 0.0, 0.01, 0.03, 0.02,
                ],
            ),
            level(
                1,
                [
                    0.3, 0.2, 0.10, 0.10, 0.11, 0.12, 0.10, 0.10, 0.10, 0.10, 0.11, 0.13, 0.12,
                ],
            ),
        ];
        let r = recommend(&levels, 0.05).unwrap();
        assert_eq!(
            (r.layout.as_deref(), r.format.as_deref()),
            (Some("roughness"), Some("bc"))
        );
        let text = explain(&r, 0.05, &|_| None);
        assert!(
            text.starts_with(
                "recommended: --layout roughness --format bc (1.5 bytes/texel): at most 0.020"
            ),
            "{text}"
        );
    }

    #[test]
    fn clean_in_bc6h_wins_where_its_blocks_cost_little() {
        let errors = [
            0.3, 0.2, 0.10, 0.10, 0.11, 0.12, 0.10, 0.10, 0.10, 0.10, 0.11, 0.13, 0.12,
        ];
        let r = recommend(&[level_with_clean_bc(1, errors, 0.13)], 0.05).unwrap();
        assert_eq!(
            (r.layout.as_deref(), r.format.as_deref()),
            (Some("clean"), Some("bc"))
        );
        assert!(
            explain(&r, 0.05, &|_| None)
                .starts_with("recommended: --layout clean --format bc (1 bytes/texel)")
        );
        // 0.06 above the pair: rejected, and the next smallest, roughness in bc, wins.
        let r = recommend(&[level_with_clean_bc(1, errors, 0.16)], 0.05).unwrap();
        assert_eq!(
            (r.layout.as_deref(), r.format.as_deref()),
            (Some("roughness"), Some("bc"))
        );
        assert!(explain(&r, 0.05, &|_| None).contains("not clean bc (1 bytes/texel): 0.060 above"));
    }

    #[test]
    fn clean_in_rgba16f_wins_where_the_roughness_textures_lose_and_the_footprints_are_isotropic() {
        // The roughness layout loses 0.2 at level 1 (its normals' quantisation, say); CLEAN
        // in half is as good as the pair: its 8 bytes beat the pair's 16.
        let levels = [
            level(
                0,
                [
                    0.0, 0.0, 0.0, 0.0, 0.01, 0.02, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                ],
            ),
            level(
                1,
                [
                    0.3, 0.2, 0.10, 0.10, 0.11, 0.12, 0.10, 0.11, 0.3, 0.3, 0.3, 0.3, 0.3,
                ],
            ),
        ];
        let r = recommend(&levels, 0.05).unwrap();
        assert_eq!(
            (r.layout.as_deref(), r.format.as_deref()),
            (Some("clean"), Some("rgba16f"))
        );
        let text = explain(&r, 0.05, &|_| None);
        assert!(
            text.starts_with("recommended: --layout clean --format rgba16f (8 bytes/texel)"),
            "{text}"
        );
        assert!(
            text.contains("not roughness rgba8 (5 bytes/texel): 0.200 above"),
            "{text}"
        );
    }

    #[test]
    fn a_method_better_than_every_candidate_is_reported_and_rejects_none() {
        // Naive filtering wins level 1 by 0.5: no candidate could meet an absolute budget.
        let levels = [
            level(
                0,
                [
                    0.0, 0.0, 0.0, 0.001, 0.02, 0.6, 0.0, 0.1, 0.3, 0.3, 0.3, 0.6, 0.6,
                ],
            ),
            level(
                1,
                [
                    0.3, 0.7, 0.8, 0.8, 0.81, 0.9, 0.8, 0.8, 0.9, 0.9, 0.9, 0.9, 0.9,
                ],
            ),
        ];
        let r = recommend(&levels, 0.05).unwrap();
        assert_eq!(r.format.as_deref(), Some("rgba16f"));
        assert_eq!((r.model.level, r.model.best_method.as_str()), (1, "naive"));
        assert!((r.model.shortfall - 0.5).abs() < 1e-12);
        let text = explain(&r, 0.05, &|j| {
            (j.layout == "lean" && j.format == "rgba8").then(|| "a reason".into())
        });
        assert!(
            text.contains(
                "not lean rgba8 (8 bytes/texel): 0.600 above the best candidate at level 0; a reason"
            ),
            "{text}"
        );
        assert!(
            text.contains("not roughness rgba8 (5 bytes/texel)"),
            "{text}"
        );
        assert!(
            text.contains("recommended: --layout lean --format rgba16f"),
            "{text}"
        );
        assert!(text.contains("above naive at level 1"), "{text}");
    }

    #[test]
    fn no_candidate_within_a_tiny_budget_is_said_so() {
        // lean-f16 best at level 0, lean-f32 at level 1: each is above the other somewhere.
        let levels = [
            level(
                0,
                [
                    0.0, 0.0, 0.02, 0.01, 0.03, 0.3, 0.0, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5,
                ],
            ),
            level(
                1,
                [
                    0.4, 0.2, 0.10, 0.11, 0.12, 0.14, 0.12, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5,
                ],
            ),
        ];
        let r = recommend(&levels, 0.001).unwrap();
        assert_eq!((r.layout.as_ref(), r.format.as_ref()), (None, None));
        assert!(explain(&r, 0.001, &|_| None).starts_with("recommended: none"));
        assert!(recommend(&[], 0.05).is_none());
    }
}
