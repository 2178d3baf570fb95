//! Filtering methods against the ground truth of SPEC section 5: at MIP level `k` a texel's
//! true lobe is the mixture (average) of its footprint's base-texel lobes, each a Gaussian
//! with mean `B_i` and covariance `(1/s) I`.
//!
//! Methods: `naive` (average normal, renormalised, base variance only), `toksvig` (the
//! averaged normal's shortening widens the lobe: `ft = |Na| / (|Na| + s (1 - |Na|))`,
//! `s' = ft s`), LEAN as stored in each format (decoded as a GPU reads it), CLEAN as each
//! float format stores it, and the roughness layout in each format (its normal and roughness
//! textures decoded, the isotropic lobe they give: [`Method::Roughness`]).
//!
//! Error per texel: relative L2 distance between the method's slope density and the
//! mixture's, `sqrt(sum (p - q)^2) / sqrt(sum q^2)`, over a grid of `GRID x GRID` half-vector
//! slopes centred on the mixture's mean and reaching `GRID_REACH` of the mixture's standard
//! deviations (largest axis, base variance included) each way: the grid is fixed in the
//! mixture's own coordinates, so peaked and wide lobes are resolved alike. Where the grid holds
//! under half the mixture's mass (its lobes are narrower than the grid spacing and far apart,
//! as at grazing footprints), the error is the exact integral over the whole plane instead,
//! in closed form (`ExactMixture`).
//!
//! Large levels and footprints are sampled: at most `samples` texels per level (a fixed
//! stride, deterministic; fewer on coarse levels, so that texels x footprint stays under
//! `MAX_PAIRS_PER_LEVEL`, and never fewer than 16) and at most `MAX_COMPONENTS` base texels per
//! footprint (a fixed stride over it). The subsampled mixture is itself an estimate: for
//! footprints larger than `MAX_COMPONENTS` its relative L2 noise is roughly
//! `0.3 * sqrt(256 / MAX_COMPONENTS)` ~ 0.1 for i.i.d. slopes (measured: 0.30 with 256).

use glam::DVec2;
use rayon::prelude::*;
use serde::Serialize;

use crate::clean::{self, CleanTexture};
use crate::error::Result;
use crate::eval::Lobe;
use crate::mip::LeanChain;
use crate::normal::YConvention;
use crate::roughness::{self, BaseRoughness, RoughnessTextures};
use crate::storage::{PackOptions, PackedChain, StorageFormat, TextureFormat};

mod bc6h;

pub use bc6h::{Bc6hStudy, Bc6hVariant, quad_deficit};

/// Grid points per axis.
pub const GRID: usize = 32;
/// Half-width of the grid in mixture standard deviations.
pub const GRID_REACH: f64 = 4.0;
/// Base texels used per footprint at most.
pub const MAX_COMPONENTS: usize = 2048;
/// Most (texel x component) pairs evaluated per level: bounds the cost of coarse levels.
pub const MAX_PAIRS_PER_LEVEL: usize = 1 << 19;

/// A way of filtering a normal map's MIP levels that the analysis compares.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// The averaged normal, renormalised, with the base lobe only.
    Naive,
    /// Toksvig's widening from the averaged normal's length.
    Toksvig,
    /// The LEAN moments as a storage format holds them.
    Lean(StorageFormat),
    /// CLEAN's isotropic lobe ([`crate::clean`]), its texture in a float format or BC6H as
    /// the bake stores it.
    Clean(TextureFormat),
    /// The roughness layout ([`crate::roughness`]) in a storage format: the isotropic lobe
    /// centred on the stored normal's slope, its per-axis variance `r^4 / 2` from the stored
    /// roughness (Beckmann's `alpha^2 = 2 sigma^2`), the base roughness `(2 v)^(1/4)` of the
    /// base variance `v`.
    Roughness(TextureFormat),
    /// A BC6H storage the baker does not offer, measured beside it ([`Bc6hVariant`]).
    Study(Bc6hVariant),
    /// The roughness layout with `--orm` in bc: BC5 normals and a BC7 ORM texture, the
    /// roughness read from its G. Measured with occlusion 1 and metallic 0 (an ORM map's other
    /// channels share BC7's indices with the roughness and cost it more where they vary).
    RoughnessOrmBc,
}

/// The storage formats the analysis packs, in report order.
pub const STORED: [StorageFormat; 4] = [
    StorageFormat::Rgba32F,
    StorageFormat::Rgba16F,
    StorageFormat::Rgba16Unorm,
    StorageFormat::Rgba8Unorm,
];

/// The clean layout's formats (`clean::check_format`), in report order.
pub const CLEAN_FORMATS: [TextureFormat; 3] = [
    TextureFormat::Plain(StorageFormat::Rgba32F),
    TextureFormat::Plain(StorageFormat::Rgba16F),
    TextureFormat::Bc,
];

/// The roughness layout's formats the analysis encodes, in report order: the storage formats,
/// then block compression.
pub const ROUGHNESS_FORMATS: [TextureFormat; 5] = [
    TextureFormat::Plain(STORED[0]),
    TextureFormat::Plain(STORED[1]),
    TextureFormat::Plain(STORED[2]),
    TextureFormat::Plain(STORED[3]),
    TextureFormat::Bc,
];

impl Method {
    /// Every method, in report order.
    pub const ALL: [Method; 18] = [
        Method::Naive,
        Method::Toksvig,
        Method::Lean(STORED[0]),
        Method::Lean(STORED[1]),
        Method::Lean(STORED[2]),
        Method::Lean(STORED[3]),
        Method::Clean(CLEAN_FORMATS[0]),
        Method::Clean(CLEAN_FORMATS[1]),
        Method::Clean(CLEAN_FORMATS[2]),
        Method::Roughness(ROUGHNESS_FORMATS[0]),
        Method::Roughness(ROUGHNESS_FORMATS[1]),
        Method::Roughness(ROUGHNESS_FORMATS[2]),
        Method::Roughness(ROUGHNESS_FORMATS[3]),
        Method::Roughness(ROUGHNESS_FORMATS[4]),
        Method::Study(Bc6hVariant::ALL[0]),
        Method::Study(Bc6hVariant::ALL[1]),
        Method::Study(Bc6hVariant::ALL[2]),
        Method::RoughnessOrmBc,
    ];

    /// Its index in [`Method::ALL`] (and in a texel's errors).
    fn slot(self) -> usize {
        Method::ALL
            .iter()
            .position(|m| *m == self)
            .expect("every method is in ALL")
    }

    /// The name in reports: the keys of [`LevelReport::methods`] and of `leanbake analyze`'s
    /// timing table.
    pub fn name(self) -> &'static str {
        match self {
            Method::Naive => "naive",
            Method::Toksvig => "toksvig",
            Method::Lean(StorageFormat::Rgba32F) => "lean-f32",
            Method::Lean(StorageFormat::Rgba16F) => "lean-f16",
            Method::Lean(StorageFormat::Rgba16Unorm) => "lean-unorm16",
            Method::Lean(StorageFormat::Rgba8Unorm) => "lean-unorm8",
            Method::Clean(TextureFormat::Plain(StorageFormat::Rgba16F)) => "clean-f16",
            Method::Clean(TextureFormat::Bc) => "clean-bc",
            Method::Clean(_) => "clean-f32",
            Method::Roughness(TextureFormat::Plain(StorageFormat::Rgba32F)) => "roughness-f32",
            Method::Roughness(TextureFormat::Plain(StorageFormat::Rgba16F)) => "roughness-f16",
            Method::Roughness(TextureFormat::Plain(StorageFormat::Rgba16Unorm)) => {
                "roughness-unorm16"
            }
            Method::Roughness(TextureFormat::Plain(StorageFormat::Rgba8Unorm)) => {
                "roughness-unorm8"
            }
            Method::Roughness(TextureFormat::Bc) => "roughness-bc",
            Method::Study(v) => v.name(),
            Method::RoughnessOrmBc => "roughness-bc-orm",
        }
    }
}

/// Mean and 99th percentile of one method's per-texel error at one level.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ErrorStats {
    pub mean: f64,
    pub p99: f64,
}

impl ErrorStats {
    /// Mean and 99th percentile of `e` (both 0 when it is empty).
    fn of(mut e: Vec<f64>) -> Self {
        if e.is_empty() {
            return Self {
                mean: 0.0,
                p99: 0.0,
            };
        }
        e.sort_by(f64::total_cmp);
        let mean = e.iter().sum::<f64>() / e.len() as f64;
        let p99 = e[((e.len() as f64 * 0.99).ceil() as usize).clamp(1, e.len()) - 1];
        Self { mean, p99 }
    }
}

/// One MIP level's errors.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LevelReport {
    pub level: usize,
    pub size: [u32; 2],
    /// Texels evaluated (all of them when the level is small).
    pub sampled: usize,
    /// Per method (keys: [`Method::name`]).
    pub methods: std::collections::BTreeMap<String, ErrorStats>,
    /// `clean-bc6h-variance`'s deficit under bilinear filtering ([`quad_deficit`]) over the
    /// sampled texels' quads (0 where the level is under 2x2).
    pub variance_filter_deficit: ErrorStats,
}

/// The stored LEAN chains for every format, decoded.
pub struct StoredFormats {
    pub formats: Vec<(StorageFormat, PackedChain)>,
    /// The CLEAN texture in every format of [`CLEAN_FORMATS`] (pure moments).
    pub clean: Vec<(TextureFormat, CleanTexture)>,
    /// Every variant of the BC6H study (pure moments).
    pub studies: Vec<Bc6hStudy>,
    /// The roughness layout's textures for each of its methods ([`Method::Roughness`] in
    /// every format, [`Method::RoughnessOrmBc`]) and the base power they were made for, where
    /// the caller made them already ([`roughness_textures`]); [`analyze`] makes them
    /// otherwise.
    pub roughness: Option<(f64, Vec<(Method, RoughnessTextures)>)>,
}

impl StoredFormats {
    /// Pack the chain in every format (pure moments).
    pub fn pack(chain: &LeanChain) -> Result<Self> {
        let formats = STORED
            .into_iter()
            .map(|f| f.pack_chain(chain, &PackOptions::default()).map(|p| (f, p)))
            .collect::<Result<_>>()?;
        let clean = CLEAN_FORMATS
            .into_iter()
            .map(|f| clean::texture(chain, f, 0.0).map(|t| (f, t)))
            .collect::<Result<_>>()?;
        Ok(Self {
            formats,
            clean,
            studies: studies(chain),
            roughness: None,
        })
    }
}

/// Every variant of the BC6H study, encoded.
pub fn studies(chain: &LeanChain) -> Vec<Bc6hStudy> {
    Bc6hVariant::ALL
        .into_iter()
        .map(|v| Bc6hStudy::encode(chain, v))
        .collect()
}

/// Error of every method at every level (level 0 included: there all methods are exact up
/// to storage precision).
pub fn analyze(
    chain: &LeanChain,
    stored: &StoredFormats,
    base_power: f64,
    samples: usize,
) -> Vec<LevelReport> {
    let v = 1.0 / base_power;
    let made;
    let roughness = match &stored.roughness {
        Some((s, textures)) if *s == base_power => textures,
        _ => {
            made = roughness_textures(chain, base_power);
            &made
        }
    };
    (0..chain.level_count())
        .map(|k| {
            let (w, h) = chain.level_dims(k);
            let total = w as usize * h as usize;
            let (bw, bh) = chain.level_dims(0);
            let footprint_texels = ((bw as usize * bh as usize) / total).clamp(1, MAX_COMPONENTS);
            let samples = samples.min((MAX_PAIRS_PER_LEVEL / footprint_texels).max(16));
            let stride = total.div_ceil(samples.max(1)).max(1);
            let picks: Vec<usize> = (0..total).step_by(stride).collect();
            let per_texel: Vec<[f64; Method::ALL.len()]> = picks
                .par_iter()
                .map(|&i| {
                    let (x, y) = ((i % w as usize) as u32, (i / w as usize) as u32);
                    texel_errors(chain, stored, roughness, k, x, y, v)
                })
                .collect();
            let methods = Method::ALL
                .iter()
                .enumerate()
                .map(|(m, method)| {
                    let e = per_texel.iter().map(|t| t[m]).collect();
                    (method.name().to_string(), ErrorStats::of(e))
                })
                .collect();
            let deficits: Vec<f64> = picks
                .par_iter()
                .filter_map(|&i| {
                    let (x, y) = ((i % w as usize) as u32, (i / w as usize) as u32);
                    quad_deficit(chain, k, (x, y), v)
                })
                .collect();
            LevelReport {
                level: k,
                size: [w, h],
                sampled: picks.len(),
                methods,
                variance_filter_deficit: ErrorStats::of(deficits),
            }
        })
        .collect()
}

/// Base texels (with weights) under texel (x, y) of level k: the exact area footprint
/// `[x*W/w, (x+1)*W/w)` in level-0 texels, subsampled to at most `MAX_COMPONENTS`.
fn footprint(chain: &LeanChain, k: usize, x: u32, y: u32) -> Vec<(DVec2, f64)> {
    let (bw, bh) = chain.level_dims(0);
    let (w, h) = chain.level_dims(k);
    let span = |i: u32, n: u32, base: u32| {
        let lo = i as f64 * base as f64 / n as f64;
        let hi = (i + 1) as f64 * base as f64 / n as f64;
        (lo, hi)
    };
    let (x0, x1) = span(x, w, bw);
    let (y0, y1) = span(y, h, bh);
    let cover = |lo: f64, hi: f64, j: u32| (hi.min(j as f64 + 1.0) - lo.max(j as f64)).max(0.0);
    let xs: Vec<u32> = (x0.floor() as u32..(x1.ceil() as u32).min(bw)).collect();
    let ys: Vec<u32> = (y0.floor() as u32..(y1.ceil() as u32).min(bh)).collect();
    let n = xs.len() * ys.len();
    let stride = n.div_ceil(MAX_COMPONENTS).max(1);
    let mut out = Vec::with_capacity(n.min(MAX_COMPONENTS));
    for idx in (0..n).step_by(stride) {
        let (jx, jy) = (xs[idx % xs.len()], ys[idx / xs.len()]);
        let wgt = cover(x0, x1, jx) * cover(y0, y1, jy);
        if wgt > 0.0 {
            let n = chain.normals().get(jx, jy);
            out.push((
                DVec2::new(n.x as f64 / n.z as f64, n.y as f64 / n.z as f64),
                wgt,
            ));
        }
    }
    out
}

/// The base roughness of a base variance `1 / s`: `(2 / s)^(1/4)` (Beckmann's
/// `alpha^2 = 2 sigma^2`, `r = alpha^(1/2)`), at most 1.
pub fn base_roughness(base_power: f64) -> BaseRoughness {
    BaseRoughness::Constant(((2.0 / base_power).powf(0.25).min(1.0)) as f32)
}

/// The roughness layout's textures for each of its methods (every format of
/// [`ROUGHNESS_FORMATS`], then the ORM texture in bc), for a base variance `1 / s`
/// ([`base_roughness`]).
pub fn roughness_textures(chain: &LeanChain, base_power: f64) -> Vec<(Method, RoughnessTextures)> {
    let levels = roughness::export(chain, &base_roughness(base_power))
        .expect("a chain with every level and a base in 0..=1");
    let mut out: Vec<(Method, RoughnessTextures)> = ROUGHNESS_FORMATS
        .into_iter()
        .map(|f| {
            let t = roughness::textures(&levels, f, YConvention::YUp, None)
                .expect("every format holds a roughness texture");
            (Method::Roughness(f), t)
        })
        .collect();
    out.push((Method::RoughnessOrmBc, orm_bc_textures(&levels)));
    out
}

/// [`Method::RoughnessOrmBc`]'s textures: the exported levels with occlusion 1 and metallic 0.
pub fn orm_bc_textures(levels: &[roughness::Level]) -> RoughnessTextures {
    let orm = roughness::OrmLevels {
        occlusion: levels
            .iter()
            .map(|l| vec![1.0; l.roughness.len()])
            .collect(),
        metallic: levels
            .iter()
            .map(|l| vec![0.0; l.roughness.len()])
            .collect(),
    };
    roughness::textures(levels, TextureFormat::Bc, YConvention::YUp, Some(&orm))
        .expect("an ORM texture in bc")
}

/// The lobe a roughness-layout texel gives: centred on the stored normal's slope, isotropic
/// with the per-axis variance `r^4 / 2` (the base's included). A BC5 normal's Z is rebuilt
/// as engines rebuild it, `sqrt(1 - x^2 - y^2)`.
fn roughness_lobe(t: &RoughnessTextures, k: usize, x: u32, y: u32) -> Lobe {
    let n = t.normal.texel(k, x, y).map(|c| 2.0 * c as f64 - 1.0);
    // A roughness texture's R, or an ORM texture's G.
    let r = t.roughness.texel(k, x, y)[(t.roughness.channels == 4) as usize] as f64;
    let normal = match t.normal.block {
        // BC5 stores X and Y only.
        Some(_) => [
            n[0],
            n[1],
            (1.0 - n[0] * n[0] - n[1] * n[1]).max(0.0).sqrt(),
        ],
        None => [n[0], n[1], n[2]],
    };
    roughness::texel_lobe(normal, r)
}

fn texel_errors(
    chain: &LeanChain,
    stored: &StoredFormats,
    roughness: &[(Method, RoughnessTextures)],
    k: usize,
    x: u32,
    y: u32,
    v: f64,
) -> [f64; Method::ALL.len()] {
    let comps = footprint(chain, k, x, y);
    let wsum: f64 = comps.iter().map(|c| c.1).sum();
    // Mixture mean and covariance (for the grid).
    let mean = comps.iter().fold(DVec2::ZERO, |a, c| a + c.0 * c.1) / wsum;
    let var = comps
        .iter()
        .fold(DVec2::ZERO, |a, c| a + (c.0 - mean) * (c.0 - mean) * c.1)
        / wsum
        + DVec2::splat(v);
    let reach = GRID_REACH * var.x.max(var.y).sqrt();
    let grid: Vec<DVec2> = (0..GRID * GRID)
        .map(|i| {
            let (gx, gy) = ((i % GRID) as f64, (i / GRID) as f64);
            mean + DVec2::new(
                gx / (GRID - 1) as f64 * 2.0 - 1.0,
                gy / (GRID - 1) as f64 * 2.0 - 1.0,
            ) * reach
        })
        .collect();
    let norm = 1.0 / (2.0 * std::f64::consts::PI * v);
    let truth: Vec<f64> = grid
        .iter()
        .map(|g| {
            comps
                .iter()
                .map(|(b, w)| w * norm * (-(*g - *b).length_squared() / (2.0 * v)).exp())
                .sum::<f64>()
                / wsum
        })
        .collect();
    // The grid resolves the mixture when it holds most of its mass; a mixture of lobes
    // narrower than the grid spacing (far-apart grazing slopes) falls between the points,
    // and its sampled density is no measure at all (it underflows toward 1e-300). Such
    // texels get the exact integral instead.
    let cell = (2.0 * reach / (GRID - 1) as f64).powi(2);
    let resolved = truth.iter().sum::<f64>() * cell >= RESOLVED_MASS;
    let exact = (!resolved).then(|| ExactMixture::new(&comps, v));
    let err = |lobe: &Lobe| match &exact {
        Some(m) => m.error(lobe),
        None => {
            let (mut num, mut den) = (0.0, 0.0);
            for (g, t) in grid.iter().zip(&truth) {
                let p = lobe.density(*g);
                num += (p - t).powi(2);
                den += t * t;
            }
            (num / den.max(1e-300)).sqrt()
        }
    };
    // Naive and Toksvig from the mean normal of the footprint (the chain's N).
    let t = chain.texel_f64(k, x, y);
    let na = glam::DVec3::new(t[0], t[1], t[2]);
    let len = na.length().min(1.0);
    let dir = na / na.length().max(1e-12);
    let b_naive = DVec2::new(dir.x, dir.y) / dir.z.max(1e-6);
    let naive = Lobe::from_covariance(b_naive, [0.0; 3], v);
    let s = 1.0 / v;
    let ft = len / (len + s * (1.0 - len));
    let toksvig = Lobe::from_covariance(b_naive, [0.0; 3], 1.0 / (ft * s).max(1e-9));
    let mut out = [0.0; Method::ALL.len()];
    (out[Method::Naive.slot()], out[Method::Toksvig.slot()]) = (err(&naive), err(&toksvig));
    for (format, packed) in &stored.formats {
        let lvl = &packed.levels[k];
        let bpt = format.bytes_per_texel();
        let i = (y as usize * lvl.width as usize + x as usize) * bpt;
        let d = format.decode_texel(packed.scale, &lvl.lean1[i..i + bpt], &lvl.lean2[i..i + bpt]);
        let lobe = Lobe::from_moments(
            DVec2::new(d.b[0] as f64, d.b[1] as f64),
            [d.m_xx as f64, d.m_yy as f64, d.m_xy as f64],
            v,
        );
        out[Method::Lean(*format).slot()] = err(&lobe);
    }
    // CLEAN as each format stores it.
    for (format, t) in &stored.clean {
        out[Method::Clean(*format).slot()] = err(&t.texel(k, x, y).lobe(v));
    }
    // The roughness layout as each of its methods stores it.
    for (method, t) in roughness {
        out[method.slot()] = err(&roughness_lobe(t, k, x, y));
    }
    for study in &stored.studies {
        out[Method::Study(study.variant).slot()] = err(&study.lobe(k, x, y, v));
    }
    out
}

/// Share of the mixture's mass the grid must hold to measure it (see [`texel_errors`]).
const RESOLVED_MASS: f64 = 0.5;

/// The mixture of a footprint, for the exact relative L2 distance to a Gaussian lobe: the
/// integral of a product of two Gaussians is a Gaussian of the difference of their means, so
/// `|p - q|^2 = pp - 2 pq + qq` in closed form. `qq` costs O(K^2) in the distinct component
/// slopes, which is why the grid stays the default.
struct ExactMixture {
    comps: Vec<(DVec2, f64)>,
    v: f64,
    qq: f64,
}

impl ExactMixture {
    fn new(comps: &[(DVec2, f64)], v: f64) -> Self {
        // Identical slopes (common: quantised or synthetic maps) merge into one component.
        let mut sorted: Vec<(DVec2, f64)> = comps.to_vec();
        sorted.sort_by(|a, b| {
            (a.0.x, a.0.y)
                .partial_cmp(&(b.0.x, b.0.y))
                .unwrap_or(std::cmp::Ordering::Equal)
        });
        let mut merged: Vec<(DVec2, f64)> = Vec::with_capacity(sorted.len());
        for (b, w) in sorted {
            match merged.last_mut() {
                Some(last) if last.0 == b => last.1 += w,
                _ => merged.push((b, w)),
            }
        }
        let wsum: f64 = merged.iter().map(|c| c.1).sum();
        for c in &mut merged {
            c.1 /= wsum;
        }
        // N(d; 0, 2v I) for every pair.
        let norm = 1.0 / (4.0 * std::f64::consts::PI * v);
        let mut qq = 0.0;
        for (i, (bi, wi)) in merged.iter().enumerate() {
            qq += wi * wi * norm;
            for (bj, wj) in &merged[i + 1..] {
                qq += 2.0 * wi * wj * norm * (-(*bi - *bj).length_squared() / (4.0 * v)).exp();
            }
        }
        Self {
            comps: merged,
            v,
            qq,
        }
    }

    /// Relative L2 distance `|p - q| / |q|` over the whole slope plane.
    fn error(&self, lobe: &Lobe) -> f64 {
        let [xx, yy, xy] = lobe.cov;
        // pp = N(0; 0, 2 S) = 1 / (4 pi sqrt(det S)).
        let pp = 1.0 / (4.0 * std::f64::consts::PI * lobe.det().sqrt());
        // pq = sum w N(b - mean; 0, S + v I).
        let (sx, sy) = (xx + self.v, yy + self.v);
        let det = sx * sy - xy * xy;
        let pq: f64 = self
            .comps
            .iter()
            .map(|(b, w)| {
                let d = *b - lobe.mean;
                let e = (d.x * d.x * sy + d.y * d.y * sx - 2.0 * d.x * d.y * xy) / det;
                w * (-0.5 * e).exp() / (2.0 * std::f64::consts::PI * det.sqrt())
            })
            .sum();
        ((pp - 2.0 * pq + self.qq).max(0.0) / self.qq).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Brute-force relative L2 distance on a fine grid (midpoint rule).
    fn numeric(lobe: &Lobe, comps: &[(DVec2, f64)], v: f64) -> f64 {
        let (n, half) = (600, 3.0);
        let h = 2.0 * half / n as f64;
        let wsum: f64 = comps.iter().map(|c| c.1).sum();
        let norm = 1.0 / (2.0 * std::f64::consts::PI * v);
        let (mut num, mut den) = (0.0, 0.0);
        for i in 0..n {
            for j in 0..n {
                let g = DVec2::new(-half + (i as f64 + 0.5) * h, -half + (j as f64 + 0.5) * h);
                let q: f64 = comps
                    .iter()
                    .map(|(b, w)| w * norm * (-(g - *b).length_squared() / (2.0 * v)).exp())
                    .sum::<f64>()
                    / wsum;
                num += (lobe.density(g) - q).powi(2);
                den += q * q;
            }
        }
        (num / den).sqrt()
    }

    #[test]
    fn the_exact_mixture_error_matches_brute_force_integration() {
        let v = 0.04;
        // The repeated slope checks the merging of identical components.
        let comps = [
            (DVec2::new(0.0, 0.0), 0.3),
            (DVec2::new(0.5, 0.2), 0.3),
            (DVec2::new(-0.3, 0.4), 0.2),
            (DVec2::new(0.0, 0.0), 0.2),
        ];
        let m = ExactMixture::new(&comps, v);
        for lobe in [
            Lobe::from_covariance(DVec2::new(0.1, 0.1), [0.05, 0.01, 0.01], v),
            Lobe::from_covariance(DVec2::new(-0.4, 0.0), [0.0, 0.0, 0.0], v),
            Lobe::from_covariance(DVec2::ZERO, [0.3, 0.2, -0.1], v),
        ] {
            let (exact, brute) = (m.error(&lobe), numeric(&lobe, &comps, v));
            assert!(
                (exact - brute).abs() < 1e-4 * brute.max(1.0),
                "{exact} vs {brute}"
            );
        }
    }

    #[test]
    fn far_apart_grazing_lobes_get_a_bounded_error() {
        // Two grazing slopes 22 apart with base lobes of std 0.06: no 32^2 grid resolves
        // them. With two distinct components, relative L2 of any lobe at least as wide as
        // the base lobe is at most sqrt(2 + 1).
        let v = 1.0 / 256.0;
        let comps = [(DVec2::new(11.0, 0.0), 0.5), (DVec2::new(-11.0, 0.0), 0.5)];
        let m = ExactMixture::new(&comps, v);
        for lobe in [
            Lobe::from_covariance(DVec2::ZERO, [0.0; 3], v),
            Lobe::from_covariance(DVec2::ZERO, [10.0, 10.0, 0.0], v),
            Lobe::from_covariance(DVec2::ZERO, [121.0, 0.0, 0.0], v),
        ] {
            let e = m.error(&lobe);
            assert!(e.is_finite() && e <= 3f64.sqrt() + 1e-9, "{e}");
        }
        // A lobe sitting on one of the two spikes is closer than one between them.
        let on = Lobe::from_covariance(DVec2::new(11.0, 0.0), [0.0; 3], v);
        let between = Lobe::from_covariance(DVec2::ZERO, [0.0; 3], v);
        assert!(m.error(&on) < m.error(&between));
    }
}
