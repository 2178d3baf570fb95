//! How a bake's two textures reach their files: one [`Plan`], chosen once from the
//! containers and options before the pass over level 0, which decides what the pass hands
//! over ([`Plan::sink`]) and how the packed chain is written after it ([`Plan::write`]).
//! Every plan writes the same bytes for the same containers; they differ in memory and in
//! what overlaps what (docs/ARCHITECTURE.md, the bake's stages).

use std::path::Path;
use std::time::Instant;

use lean_core::Error;
use lean_core::pass::PassSink;
use lean_core::storage::{PackOptions, PackStats, Packer};
use lean_format::bake_id::BakeId;
use lean_format::early::EarlyWriter;
use lean_format::level_one::{LevelOneMoments, LevelOneMomentsStore, LevelOneStore};
use lean_format::{Container, Stamp, Texture, dds, exr, ktx2};

use super::pair_stamps;
use crate::atomic::Staged;
use crate::options::BakeOptions;
use crate::outputs::Outputs;
use crate::report::{Timings, ms};

/// Where and how one bake writes.
pub(crate) struct Plan<'a> {
    pub strategy: Strategy<'a>,
    input: &'a Path,
    /// The pair's two files.
    out: (&'a Path, &'a Path),
    containers: (Container, Container),
}

/// What an uncompressed KTX2 pair's headers need before the pass: level 0's size and the
/// bake id (the stamps follow from it and the early packer's scale, as after the pass).
pub(crate) struct KtxHeader {
    pub size: (u32, u32),
    pub id: BakeId,
}

/// The write strategy of one bake.
pub(crate) enum Strategy<'a> {
    /// A DDS pair, or an uncompressed KTX2 pair of known size, whose level-0 codes do not
    /// depend on the whole map (a float format, or unorm at a given scale): the pass packs
    /// levels 0 and 1 into the files as it makes them ([`EarlyWriter`]; in KTX2 at the
    /// offsets the headers fix before any texel, [`ktx2::early_offsets`]), so level 0 is
    /// decoded once and its writing overlaps the image decoder; the headers and coarser
    /// levels follow the pass.
    FromPass(EarlyWriter<'a>),
    /// A DDS pair at the map's own scale: packed band by band straight into both files after
    /// the pass; level 1's moments wait in a scratch file meanwhile
    /// ([`LevelOneMomentsStore`]: its codes need the scale, known once the pass is over).
    DdsAfterPass(Option<LevelOneMomentsStore>),
    /// An EXR pair, written band by band after the pass; level 1 packed in the pass where its
    /// codes allow, waiting in a scratch file ([`exr::LevelOneStore`]).
    ExrAfterPass(Option<LevelOneStore>),
    /// A KTX2 pair, written band by band after the pass, smallest level first, each file's
    /// header last (under zstd a level's length is known once it is compressed); level 1
    /// packed in the pass as for EXR, or where its codes need the map's scale, its moments
    /// kept as for a DDS pair.
    Ktx2AfterPass(Option<LevelOneStore>, Option<LevelOneMomentsStore>),
    /// Two different containers: the whole chain packed, then both files by two threads.
    Whole,
}

impl<'a> Plan<'a> {
    /// The plan for `out` in `containers`, creating the early writer's staged temporaries in
    /// `staged`. A height map's normals are computed whole, so nothing is handed over there.
    /// `header` is what an uncompressed KTX2 pair's headers need before the pass (`None`: the
    /// pair is written after it).
    pub fn choose(
        input: &'a Path,
        out: &'a Outputs,
        containers: (Container, Container),
        opts: &BakeOptions,
        pack: &PackOptions,
        staged: &mut Staged,
        header: Option<KtxHeader>,
    ) -> Result<Self, Error> {
        let early = || match opts.from_height {
            None => opts
                .storage_format()
                .early_packer(pack, opts.precision)
                .map_err(|e| e.with_path(input)),
            Some(_) => Ok(None),
        };
        let out = out.two();
        let (lean1, lean2) = out;
        // Level 1's scratch file goes beside the outputs (crate::atomic's staged files too).
        let store = |packer| {
            LevelOneStore::new(packer, crate::atomic::folder_of(lean1))
                .map_err(|e| e.with_path(input))
        };
        // Level 1's moments, kept where its codes need the scale (none for a height map,
        // whose normals are computed whole: nothing is handed over there).
        let moments = || match opts.from_height {
            None => LevelOneMomentsStore::new(crate::atomic::folder_of(lean1))
                .map(Some)
                .map_err(|e| e.with_path(input)),
            Some(_) => Ok(None),
        };
        let strategy = match containers {
            (Container::Dds, Container::Dds) => match early()? {
                Some(packer) => Strategy::FromPass(EarlyWriter::new(
                    packer,
                    (lean1, staged.create_file(lean1)?),
                    (lean2, staged.create_file(lean2)?),
                )),
                None => Strategy::DdsAfterPass(moments()?),
            },
            (Container::Exr, Container::Exr) => {
                Strategy::ExrAfterPass(early()?.map(store).transpose()?)
            }
            (Container::Ktx2, Container::Ktx2) => match (early()?, header) {
                (Some(packer), Some(header)) => {
                    let stamps = pair_stamps(opts, &header.id, packer.scale());
                    let (format, size) = (packer.format(), header.size);
                    let offsets = |s: &Stamp| ktx2::early_offsets(format, size, &s.id, &s.ktx2);
                    match offsets(&stamps[0]).zip(offsets(&stamps[1])) {
                        Some((o1, o2)) => Strategy::FromPass(EarlyWriter::ktx2(
                            packer,
                            [o1, o2],
                            (lean1, staged.create_file(lean1)?),
                            (lean2, staged.create_file(lean2)?),
                        )),
                        None => Strategy::Ktx2AfterPass(Some(store(packer)?), None),
                    }
                }
                (Some(packer), None) => Strategy::Ktx2AfterPass(Some(store(packer)?), None),
                (None, _) => Strategy::Ktx2AfterPass(None, moments()?),
            },
            _ => Strategy::Whole,
        };
        Ok(Self {
            strategy,
            input,
            out,
            containers,
        })
    }

    /// What the pass over level 0 hands its rows to, if anything.
    pub fn sink(&self) -> Option<&dyn PassSink> {
        match &self.strategy {
            Strategy::FromPass(writer) => Some(writer),
            Strategy::ExrAfterPass(Some(store)) | Strategy::Ktx2AfterPass(Some(store), _) => {
                Some(store)
            }
            Strategy::DdsAfterPass(Some(store)) | Strategy::Ktx2AfterPass(None, Some(store)) => {
                Some(store)
            }
            _ => None,
        }
    }

    /// Pack `packer`'s chain into both textures (staged in `staged`), each with its stamp
    /// (the same bake id; KTX2's entries name each texture's role), adding the time to
    /// `timings` (pack_ms where packing and writing overlap).
    pub fn write(
        self,
        packer: &Packer<'_>,
        stamps: &[Stamp],
        staged: &mut Staged,
        timings: &mut Timings,
    ) -> Result<PackStats, Error> {
        let (input, (lean1, lean2)) = (self.input, self.out);
        let id = &stamps[0].id;
        let t = Instant::now();
        let stats = match self.strategy {
            // Level 0 is in the files already; the headers and the coarser levels follow.
            Strategy::FromPass(writer) => {
                writer.finish(packer, [&stamps[0], &stamps[1]], dds::BAND_BYTES)?
            }
            Strategy::DdsAfterPass(moments) => {
                let kept = level_one_of(moments, packer, input, LevelOneMomentsStore::finish)?;
                let with_kept = kept.as_ref().map(|k| packer.with_level_one(k));
                let packer = with_kept.as_ref().unwrap_or(packer);
                let stats = staged.stage_pair(lean1, lean2, |w1, w2| {
                    dds::write_pair_streamed(packer, id, (lean1, w1), (lean2, w2), dds::BAND_BYTES)
                })?;
                checked(kept.as_ref(), input)?;
                stats
            }
            Strategy::Ktx2AfterPass(store, moments) => {
                let level_one = level_one_of(store, packer, input, LevelOneStore::finish)?;
                let kept = level_one_of(moments, packer, input, LevelOneMomentsStore::finish)?;
                let with_kept = kept.as_ref().map(|k| packer.with_level_one(k));
                let packer = with_kept.as_ref().unwrap_or(packer);
                let stats = staged.stage_pair(lean1, lean2, |w1, w2| {
                    ktx2::write_pair_streamed(
                        packer,
                        level_one.as_ref(),
                        id,
                        (lean1, &stamps[0].ktx2, w1),
                        (lean2, &stamps[1].ktx2, w2),
                        dds::BAND_BYTES,
                        None,
                    )
                })?;
                checked(kept.as_ref(), input)?;
                stats
            }
            Strategy::ExrAfterPass(store) => {
                let level_one = level_one_of(store, packer, input, LevelOneStore::finish)?;
                staged.stage_pair(lean1, lean2, |w1, w2| {
                    exr::write_pair_streamed(
                        packer,
                        level_one.as_ref(),
                        id,
                        stamps[0].exr,
                        (lean1, w1),
                        (lean2, w2),
                    )
                })?
            }
            Strategy::Whole => {
                let packed = packer.pack_all();
                timings.pack_ms += ms(t);
                let t = Instant::now();
                let (c1, c2) = self.containers;
                staged.stage_parallel(
                    (lean1, |w| {
                        c1.write_stamped(&packed, Texture::Lean1, &stamps[0], w)
                    }),
                    (lean2, |w| {
                        c2.write_stamped(&packed, Texture::Lean2, &stamps[1], w)
                    }),
                )?;
                timings.write_ms += ms(t);
                return Ok(packed.stats());
            }
        };
        timings.pack_ms += ms(t);
        Ok(stats)
    }
}

/// What the pass left in a level-1 `store` (packed level 1, or its moments), if it did:
/// `finish` given the chain's level-1 height.
fn level_one_of<S, T>(
    store: Option<S>,
    packer: &Packer<'_>,
    input: &Path,
    finish: impl FnOnce(S, u32) -> lean_core::Result<Option<T>>,
) -> Result<Option<T>, Error> {
    let chain = packer.chain();
    match store {
        Some(store) if chain.level_count() > 1 => {
            finish(store, chain.level_dims(1).1).map_err(|e| e.with_path(input))
        }
        _ => Ok(None),
    }
}

/// A row of kept moments the scratch file could not give back fails the bake (its files are
/// not committed).
fn checked(kept: Option<&LevelOneMoments>, input: &Path) -> Result<(), Error> {
    kept.map_or(Ok(()), |k| k.check().map_err(|e| e.with_path(input)))
}
