//! Checks for the mistakes art pipelines make with normal maps. Every finding has a stable
//! code (listed in docs/VALIDATION.md) and a message that says how to fix it.
//!
//! [`check_raw`] runs on the decoded file before it is read as normals (errors there stop the
//! bake); [`check_normals`] runs on the decoded normals and the MIP chain.

use rayon::prelude::*;
use serde::Serialize;

use crate::input::RawImage;
use crate::mip::{LeanChain, LevelRow};
use crate::normal::{DecodeStats, YConvention};

pub(crate) mod sums;
use sums::{CURL_BAND, slope_of, spread_sum};
pub use sums::{CurlSums, PassSums};

/// How serious a finding is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, PartialOrd, Ord)]
#[serde(rename_all = "lowercase")]
pub enum Severity {
    /// Worth knowing, nothing wrong (palette, interlace, alpha ignored).
    Note,
    /// The bake goes on, but the result is probably not what the artist meant.
    Warning,
    /// The input cannot be baked as it is.
    Error,
}

/// One finding about one input.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Finding {
    pub code: &'static str,
    pub severity: Severity,
    /// What was found (naming no front end's flags: see `remedy`).
    pub message: String,
    /// The option that answers it, where one does; front ends say it their own way.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub remedy: Option<Remedy>,
}

/// The option that answers a finding.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Remedy {
    /// Read the values as linear without the warning ([`CheckOptions::assume_linear`]).
    AssumeLinear,
    /// Decode the values through the sRGB curve first ([`crate::srgb::decode_curve`]).
    DecodeSrgb,
    /// Convert the map as a height map ([`crate::height::normals_from_height`]).
    FromHeight,
    /// Decode as Y-down ([`YConvention::YDown`]).
    YDown,
    /// Decode as Y-up ([`YConvention::YUp`]).
    YUp,
    /// Allow the bake more memory than its estimate of the input's peak (a baker's budget:
    /// nothing in this crate limits memory).
    MemoryBudget,
}

impl Finding {
    fn new(code: &'static str, severity: Severity, message: impl Into<String>) -> Self {
        Self {
            code,
            severity,
            message: message.into(),
            remedy: None,
        }
    }

    fn answered_by(self, remedy: Remedy) -> Self {
        Self {
            remedy: Some(remedy),
            ..self
        }
    }
}

/// Options that change what counts as a problem.
#[derive(Debug, Clone, Copy, Default)]
pub struct CheckOptions {
    /// The Y convention being baked (`--y-down` or not).
    pub y: YConvention,
    /// The user said the data is linear despite a colour tag (silences `srgb-tagged`).
    pub assume_linear: bool,
}

/// Correlation below which the Y convention is called wrong (the measured real maps give
/// about +-0.75 to +-0.99 when the convention is clear, and near 0 when it is not).
pub const Y_CORRELATION_THRESHOLD: f64 = -0.3;

/// [`Softness::fine_slope`] at or above which the finest octave counts as smooth.
pub const FINE_SLOPE_THRESHOLD: f64 = 2.3;

/// [`Softness::kink`] at or above which the fine end is smoother than the map's own spectrum.
pub const KINK_THRESHOLD: f64 = 1.7;

/// Checks on the file itself. Errors here mean the file is not a bakeable normal map.
pub fn check_raw(raw: &RawImage, opts: &CheckOptions) -> Vec<Finding> {
    let mut out = Vec::new();
    // A tag is not evidence (SPEC section 1): the values are read as linear either way.
    if let Some(tag) = raw.info.srgb_tag.as_ref().filter(|_| !opts.assume_linear) {
        out.push(Finding::new(
            "srgb-tagged",
            Severity::Warning,
            format!(
                "the file is tagged as colour data ({tag}); its values are read as linear, as normal maps are data"
            ),
        ).answered_by(Remedy::AssumeLinear));
    }
    if let Some(e) = crate::srgb::evidence(raw).filter(crate::srgb::Evidence::srgb_encoded) {
        out.push(Finding::new(
            "srgb-encoded",
            Severity::Error,
            format!(
                "the values were pushed through the sRGB curve: read as linear the normals are too long and tilted towards +x +y (a flat normal reads as (0.47, 0.47, 1); length error plus mean tilt {:.3}), decoded through the curve they are unit normals ({:.3}); re-export the map as linear data",
                e.as_linear, e.through_curve
            ),
        ).answered_by(Remedy::DecodeSrgb));
    }
    if raw.info.palette {
        out.push(Finding::new(
            "palette",
            Severity::Note,
            "indexed (palette) PNG: expanded to RGB; palette quantisation limits slope precision",
        ));
    }
    if raw.info.interlaced {
        out.push(Finding::new(
            "interlaced",
            Severity::Note,
            "interlaced (Adam7) PNG: decoded normally",
        ));
    }
    if raw.info.has_alpha {
        out.push(Finding::new(
            "alpha-ignored",
            Severity::Note,
            "alpha channel ignored",
        ));
    }
    match grey_kind(raw) {
        GreyKind::Constant => out.push(Finding::new(
            "not-a-normal-map",
            Severity::Error,
            "constant grey image: no normals can be decoded from it",
        )),
        GreyKind::Varying => out.push(
            Finding::new(
                "height-map",
                Severity::Error,
                "greyscale image: this looks like a height (bump) map, not a normal map",
            )
            .answered_by(Remedy::FromHeight),
        ),
        GreyKind::NotGrey => {}
    }
    out
}

enum GreyKind {
    NotGrey,
    Constant,
    Varying,
}

fn grey_kind(raw: &RawImage) -> GreyKind {
    let n = raw.texels();
    let first = raw.sample(0, 0);
    let constant = |c: usize| (0..n).into_par_iter().all(|i| raw.sample(i, c) == first);
    if !raw.has_color() {
        return if constant(0) {
            GreyKind::Constant
        } else {
            GreyKind::Varying
        };
    }
    // Three colour channels that agree everywhere (within one 8-bit step) are grey.
    let tol = 1.5 / 255.0;
    let grey = (0..n).into_par_iter().all(|i| {
        let (r, g, b) = (raw.sample(i, 0), raw.sample(i, 1), raw.sample(i, 2));
        (r - g).abs() <= tol && (r - b).abs() <= tol
    });
    if !grey {
        GreyKind::NotGrey
    } else if constant(0) {
        GreyKind::Constant
    } else {
        GreyKind::Varying
    }
}

/// Checks on decoded normals and their chain (`sums`: what the pass over level 0 summed,
/// [`PassSums::default`] where it did not run or to read every level).
pub fn check_normals(
    raw: &RawImage,
    chain: &LeanChain,
    sums: &PassSums,
    stats: &DecodeStats,
    opts: &CheckOptions,
) -> Vec<Finding> {
    let mut out = Vec::new();
    let total = stats.texels.max(1) as f64;
    let pct = |c: u64| 100.0 * c as f64 / total;
    if stats.invalid() as f64 > 0.9 * total {
        out.push(Finding::new(
            "not-a-normal-map",
            Severity::Error,
            format!(
                "{:.1}% of texels decode to no direction at all: this is not a normal map",
                pct(stats.invalid())
            ),
        ));
        return out;
    }
    if stats.non_finite > 0 {
        out.push(Finding::new(
            "non-finite",
            Severity::Warning,
            format!(
                "{} texels ({:.3}%) hold NaN or Inf; replaced by the flat normal (0, 0, 1)",
                stats.non_finite,
                pct(stats.non_finite)
            ),
        ));
    }
    if let Some(f) = check_z_encoding(raw, stats) {
        out.push(f);
    }
    let non_unit_share = stats.non_unit as f64 / total;
    if (stats.mean_length - 1.0).abs() > 0.03 || non_unit_share > 0.05 {
        out.push(Finding::new(
            "not-unit-length",
            Severity::Warning,
            format!(
                "decoded lengths average {:.3} and {:.1}% of texels are more than {} from unit length: the map was averaged or resized without renormalising (or holds padding); normals were renormalised",
                stats.mean_length,
                100.0 * non_unit_share,
                crate::normal::UNIT_TOLERANCE
            ),
        ));
    }
    if stats.clamped > 0 {
        out.push(Finding::new(
            "grazing-clamped",
            Severity::Warning,
            format!(
                "{} texels ({:.3}%) were steeper than z_min and were tilted back to it",
                stats.clamped,
                pct(stats.clamped)
            ),
        ));
    }
    if let Some(c) = y_test(chain, sums)
        && c < Y_CORRELATION_THRESHOLD
    {
        let (looks, remedy) = match opts.y {
            YConvention::YUp => ("a DirectX (Y-down) map", Remedy::YDown),
            YConvention::YDown => ("an OpenGL (Y-up) map", Remedy::YUp),
        };
        out.push(Finding::new(
            "y-convention",
            Severity::Warning,
            format!("the slope field's curl test gives correlation {c:+.2} (an integrable map gives positive): it looks like {looks} (or its X channel is reversed)"),
        ).answered_by(remedy));
    }
    if let Some(s) = softness(chain, sums, raw.info.bit_depth).filter(Softness::pre_softened) {
        out.push(Finding::new(
            "pre-softened",
            Severity::Warning,
            format!(
                "the finest octave holds almost no detail of its own (fine slope {:.2}, where 4 means none) and is {:.1}x smoother than the map's coarse octaves: the map looks blurred or upscaled; runtime SSS blurs it again, so bake the crisp source",
                s.fine_slope, s.kink
            ),
        ));
    }
    out
}

/// `invalid-z`: test the blue-channel hypotheses against the data.
fn check_z_encoding(raw: &RawImage, stats: &DecodeStats) -> Option<Finding> {
    if !raw.has_color() || raw.channels < 3 || raw.is_float() {
        return None;
    }
    // Share of texels of unit length when blue is read as z*0.5+0.5 (standard) vs as z
    // (both counted while decoding).
    let n = stats.texels.max(1);
    let std_unit = stats.texels - stats.non_unit - stats.invalid();
    let direct_unit = stats.blue_direct_unit;
    let (fs, fd) = (std_unit as f64 / n as f64, direct_unit as f64 / n as f64);
    let nonpos = stats.z_nonpositive as f64 / stats.texels.max(1) as f64;
    if fd > 0.8 && fd > fs + 0.3 {
        return Some(Finding::new(
            "invalid-z",
            Severity::Warning,
            format!(
                "blue looks like z stored directly in 0..1 ({:.0}% of texels are unit length that way, {:.0}% with the standard z*0.5+0.5); {} texels decode to z <= 0. Re-export with blue = z*0.5+0.5 (such files often also reverse a channel)",
                100.0 * fd,
                100.0 * fs,
                stats.z_nonpositive
            ),
        ));
    }
    if nonpos > 0.01 {
        return Some(Finding::new(
            "invalid-z",
            Severity::Warning,
            format!(
                "{} texels ({:.1}%) decode to z <= 0 (blue below 128): the blue channel is not z*0.5+0.5 there; they were clamped to z_min",
                stats.z_nonpositive,
                100.0 * nonpos
            ),
        ));
    }
    None
}

/// The curl test on the mean slopes `B` of MIP level `k` (level 0: the normals' slopes):
/// correlation of `d(-Bx)/d row` with `d(By)/d column`, positive for an integrable slope field
/// in the Y-up convention. `None` when the level is too small or flat.
/// Coarser levels average away texel noise (JPEG blocks, 8-bit steps) that weakens it.
/// `sums` holds the sums where the pass over level 0 gathered them (a level it did not keep).
pub fn y_correlation_at(chain: &LeanChain, sums: &PassSums, k: usize) -> Option<f64> {
    let (w, h) = chain.level_dims(k);
    let (w, h) = (w as usize, h as usize);
    if w < 3 || h < 3 {
        return None;
    }
    if let Some(sums) = sums.curl(k) {
        // Gathered by the pass over level 0, in the order of `curl_sums` below.
        return sums.correlation();
    }
    curl_sums(h, |y, normals, slopes| {
        slopes.clear();
        match chain.row(k, y as u32, normals) {
            LevelRow::Normals(v) => slopes.extend(v.iter().map(|n| [n.x / n.z, n.y / n.z])),
            LevelRow::F32(v) => slopes.extend(v.iter().map(slope_of)),
            LevelRow::F64(v) => slopes.extend(v.iter().map(slope_of)),
        }
    })
    .correlation()
}

/// The MIP levels the `y-convention` check reads; it keeps the most decisive.
pub const Y_TEST_LEVELS: usize = 3;

/// The correlation the `y-convention` check judges: the curl test of levels
/// `0..Y_TEST_LEVELS` with the largest magnitude (on every real map measured the levels agree
/// in sign; a JPEG's block noise weakens level 0 most).
pub fn y_test(chain: &LeanChain, sums: &PassSums) -> Option<f64> {
    (0..Y_TEST_LEVELS.min(chain.level_count()))
        .filter_map(|k| y_correlation_at(chain, sums, k))
        .max_by(|a, b| a.abs().total_cmp(&b.abs()))
}

/// The curl sums of a level of `h` rows: `slopes(y, normals, out)` writes row `y`'s slopes
/// into `out` (`normals` is its scratch). Bands of rows in parallel, summed in band order;
/// inside a band each row is read once. A level the pass hands to a sink is summed in this
/// order too (`crate::pass`).
fn curl_sums(
    h: usize,
    slopes: impl Fn(usize, &mut Vec<glam::Vec3>, &mut Vec<[f32; 2]>) + Sync,
) -> CurlSums {
    let bands: Vec<CurlSums> = (0..(h - 1).div_ceil(CURL_BAND))
        .into_par_iter()
        .map_init(
            || (Vec::new(), Vec::new(), Vec::new()),
            |(normals, row, below), band| {
                let mut sums = CurlSums::default();
                let first = band * CURL_BAND;
                slopes(first, normals, row);
                for y in first..(first + CURL_BAND).min(h - 1) {
                    slopes(y + 1, normals, below);
                    sums.add_rows(row, below);
                    std::mem::swap(row, below);
                }
                sums
            },
        )
        .collect();
    bands.into_iter().fold(CurlSums::default(), CurlSums::merge)
}

/// Octave energies of the normal field and the two numbers the `pre-softened` test reads.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Softness {
    /// Normal variance added by octaves 0 (finest) to 3, quantisation noise removed.
    pub octave_energy: [f64; 4],
    /// `E1 / E0`, the spectrum's slope at the fine end. A field that is locally linear at the
    /// texel scale (no detail left there) gives 4: the variance inside a footprint of a linear
    /// ramp grows with the footprint's area. White noise gives 1/4; crisp real maps measured
    /// 0.25 to 2.0, smooth crisp maps up to 3.8, blurs and upscales 2 to 6.
    pub fine_slope: f64,
    /// `(E1 / E0) / (E3 / E2)`: how much smoother the finest octave is than the coarse ones.
    /// About 1 where the whole spectrum is smooth (a crisp map of smooth content: measured up
    /// to 1.5); a blur or an upscale raises the fine end alone (measured 1.5 to 26).
    pub kink: f64,
}

impl Softness {
    /// A blur or an upscale took the finest octave's detail: it is near the smooth limit
    /// (`fine_slope >=` [`FINE_SLOPE_THRESHOLD`]) *and* much smoother than the map's own coarse
    /// octaves (`kink >=` [`KINK_THRESHOLD`]). The second test spares maps whose content is
    /// smooth at every scale, which no measure can tell from a blurred map of the same look.
    pub fn pre_softened(&self) -> bool {
        self.fine_slope >= FINE_SLOPE_THRESHOLD && self.kink >= KINK_THRESHOLD
    }
}

/// Measure [`Softness`] from the chain. The variance of unit normals under a footprint is
/// `1 - |N|^2` (N the footprint mean the chain stores), so the variance an octave adds is the
/// growth of the mean `1 - |N|^2` from one MIP level to the next. Normals (bounded) rather
/// than slopes keep a few grazing texels from dominating. `None` for small maps (under 32
/// texels a side: 6 MIP levels are needed) or when the coarse octaves hold no variance.
/// `sums` as for [`y_correlation_at`].
pub fn softness(chain: &LeanChain, sums: &PassSums, bit_depth: u8) -> Option<Softness> {
    if chain.level_count() < 6 {
        return None;
    }
    let spread = |k: usize| {
        if k == 0 {
            return 0.0;
        }
        let (w, h) = chain.level_dims(k);
        let area = w as f64 * h as f64;
        if let Some(rows) = sums.spread_rows(k) {
            // Gathered by the pass over level 0 (a level it handed to a sink).
            return rows.iter().sum::<f64>() / area;
        }
        // Per row in 4 lanes (no chain of dependent adds), the rows summed in order.
        let rows: Vec<f64> = (0..h)
            .into_par_iter()
            .map(|y| match chain.row(k, y, &mut Vec::new()) {
                LevelRow::F32(r) => spread_sum(r),
                LevelRow::F64(r) => spread_sum(r),
                LevelRow::Normals(_) => unreachable!("level 0 has no spread"),
            })
            .collect();
        rows.iter().sum::<f64>() / area
    };
    let tr: Vec<f64> = (0..5).map(spread).collect();
    // White quantisation noise of the x, y channels adds (3/4) sigma^2 / 4^k to octave k;
    // sigma^2 per channel is step^2 / 12.
    let step = if bit_depth >= 32 {
        0.0
    } else {
        2.0 / ((1u64 << bit_depth.min(16)) - 1) as f64
    };
    let noise = 2.0 * step * step / 12.0;
    let e: [f64; 4] =
        std::array::from_fn(|k| (tr[k + 1] - tr[k] - 0.75 * noise / 4f64.powi(k as i32)).max(0.0));
    let floor = 1e-9;
    if e[1] <= floor || e[2] <= floor || e[3] <= floor {
        return None;
    }
    // No variance left in the finest octave beyond the noise: as smooth as it gets.
    let fine_slope = if e[0] > floor {
        e[1] / e[0]
    } else {
        f64::INFINITY
    };
    Some(Softness {
        octave_energy: e,
        fine_slope,
        kink: fine_slope / (e[3] / e[2]),
    })
}
