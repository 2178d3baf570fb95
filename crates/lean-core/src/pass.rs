//! The pass over level 0: one read of the image's rows decodes the normals, counts what was
//! repaired, filters MIP level 1 (and level 2, where level 1 goes to a sink), sums what the
//! checks read of levels 0 and 1, and hands the decoded rows to a [`PassSink`] (a bake packs
//! and writes them there). It exists so that level 0, the largest level by far, is decoded
//! once, and its packing and writing overlap the image decoder ([`stream`]).
//!
//! The pass gives plain data ([`Outcome`]); [`Outcome::into_chain`] makes the chain of it.
//! The chain's levels, the counts and the sums are bit for bit those of
//! [`crate::normal::decode_normals`], [`LeanChain::from_normals`] and the checks reading every
//! level, whatever the sink and the thread count.

mod bands;
mod sink;
pub mod stream;

pub use bands::hands_level_one;
pub use sink::{LevelOnePlacer, LevelOneRows, LevelZeroRows, PassSink, Scratch};
pub use stream::{Streamed, decode_streaming, load_streaming};

use crate::error::Result;
use crate::input::{RawImage, Samples};
use crate::mip::{EdgeMode, LeanChain, LevelData, LevelRow, Precision};
use crate::normal::{DecodeOptions, DecodeStats, NormalMap, Sample, Sampler, Tally};
use crate::validate::PassSums;

/// Rows of an image still being decoded: `rows(y)` waits until row `y` is there and gives its
/// samples, or `None` when it never will be (the decoder failed).
pub type Rows<'a> = dyn Fn(usize) -> Option<&'a [u8]> + Sync + 'a;

/// A chain made by the pass, with what the pass counted and summed on the way.
pub struct Decoded {
    pub chain: LeanChain,
    pub stats: DecodeStats,
    /// What the checks read of levels 0 and 1 (`crate::validate`): levels the chain does not
    /// keep are known only by these.
    pub sums: PassSums,
}

/// Decode `raw` into normals and filter its chain, handing level 0 (and level 1, where it
/// takes it) to `sink` as the pass goes.
pub fn decode(
    raw: RawImage,
    opts: &DecodeOptions,
    edge: EdgeMode,
    precision: Precision,
    sink: Option<&dyn PassSink>,
) -> Result<Decoded> {
    Ok(over_image(&raw, opts, precision, sink)?.into_chain(raw, edge))
}

/// The pass over a decoded image.
pub fn over_image(
    raw: &RawImage,
    opts: &DecodeOptions,
    precision: Precision,
    sink: Option<&dyn PassSink>,
) -> Result<Outcome> {
    let sampler = Sampler::new(raw, opts)?;
    let n = raw.width as usize * sampler.channels();
    let outcome = match &raw.samples {
        Samples::U8(v) => run(sampler, raw, precision, sink, &|y| {
            Some(&v[y * n..(y + 1) * n])
        }),
        Samples::U16(v) => run(sampler, raw, precision, sink, &|y| {
            Some(&v[y * n..(y + 1) * n])
        }),
        Samples::F32(v) => run(sampler, raw, precision, sink, &|y| {
            Some(&v[y * n..(y + 1) * n])
        }),
    };
    Ok(outcome.expect("a decoded image has every row"))
}

/// The pass over an image whose rows may still be arriving ([`Rows`]); `header` gives the
/// size and layout, its samples are not read. `None` when a row never came.
pub fn over_rows(
    header: &RawImage,
    opts: &DecodeOptions,
    precision: Precision,
    sink: Option<&dyn PassSink>,
    rows: &Rows<'_>,
) -> Result<Option<Outcome>> {
    Ok(run(
        Sampler::new(header, opts)?,
        header,
        precision,
        sink,
        rows,
    ))
}

fn run<'r, S: Sample + 'r>(
    sampler: Sampler,
    raw: &RawImage,
    precision: Precision,
    sink: Option<&dyn PassSink>,
    rows: &(dyn Fn(usize) -> Option<&'r [S]> + Sync),
) -> Option<Outcome> {
    let (w, h) = (raw.width, raw.height);
    let filtered = match precision {
        Precision::F32 => Filtered::F32(bands::run(&sampler, w, h, rows, sink, |r| {
            LevelRow::F32(r)
        })?),
        Precision::F64 => Filtered::F64(bands::run(&sampler, w, h, rows, sink, |r| {
            LevelRow::F64(r)
        })?),
    };
    Some(Outcome { sampler, filtered })
}

/// What the pass found: the first coarse level the chain keeps, the counts and the sums,
/// waiting for the whole image ([`Outcome::into_chain`]).
pub struct Outcome {
    sampler: Sampler,
    filtered: Filtered,
}

enum Filtered {
    F32(bands::Filtered<f32>),
    F64(bands::Filtered<f64>),
}

impl Outcome {
    /// The chain of `raw` (the image whose rows the pass read): level 0 is the image, decoded
    /// again by whoever reads its rows; levels after the first kept one are filtered here.
    pub fn into_chain(self, raw: RawImage, edge: EdgeMode) -> Decoded {
        fn parts<T>(
            f: bands::Filtered<T>,
            wrap: fn(Vec<[T; 8]>) -> LevelData,
        ) -> (Option<(usize, LevelData)>, Vec<Tally>, PassSums, f32) {
            let first = f.first.map(|(k, texels)| (k, wrap(texels)));
            (first, f.tallies, f.sums, f.max_abs_slope)
        }
        let (precision, (first, tallies, sums, max_abs_slope)) = match self.filtered {
            Filtered::F32(f) => (Precision::F32, parts(f, LevelData::F32)),
            Filtered::F64(f) => (Precision::F64, parts(f, LevelData::F64)),
        };
        let normals = NormalMap::from_image(raw, self.sampler, max_abs_slope);
        Decoded {
            chain: LeanChain::from_first_level(normals, first, edge, precision),
            stats: Tally::total(tallies),
            sums,
        }
    }
}
