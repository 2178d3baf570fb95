//! Both KTX2 files of a LEAN pair, written band by band from the packer after the pass, as
//! the DDS and EXR pairs are: no texture is ever held whole. The levels go smallest first
//! and, under zstd, their lengths are known only once they are compressed, so each file
//! starts with room for its header, takes its levels in file order (each level one zstd
//! frame, fed band by band), and gets its header last. The two files' bands are compressed
//! on two threads while the next band is packed.

use std::io::{Seek, SeekFrom, Write};
use std::path::Path;

use lean_core::mip::level_size;
use lean_core::storage::{PackStats, Packer, StorageFormat};
use lean_core::{Error, Result};

use lean_core::storage::TextureShape;

use super::{Ktx2Options, block_format_descriptor, data_format_descriptor, head_bytes, head_len};
use super::{format_words, key_value_data, level_alignment, zstd_error};
use crate::bake_id::BakeId;
use crate::io::Sink;
use crate::level_one::PackedLevelOne;

/// Where levels 0 and 1 of an uncompressed KTX2 pair file go, known before any texel: its
/// header's length follows from the level count, the descriptor and the key-value data
/// (the bake id and `options`), and every level's length from its size. A `w` x `h` map of
/// `format`, a full chain. `None` under zstd, where a level's length is its compressed one.
pub fn early_offsets(
    format: StorageFormat,
    (w, h): (u32, u32),
    id: &BakeId,
    options: &Ktx2Options,
) -> Option<[u64; 2]> {
    if options.zstd.is_some() {
        return None;
    }
    let count = lean_core::mip::level_count(w, h) as usize;
    let shape = FileShape::of_pair_format(format, (w, h), count, options);
    let align = level_alignment(shape.unit, options) as u64;
    let mut at = head_len(count, &shape.dfd, &key_value_data(id, options)) as u64;
    let mut offsets = [0u64; 2];
    for k in (0..count).rev() {
        at = at.next_multiple_of(align);
        if k < 2 {
            offsets[k] = at;
        }
        let bytes = level_size(w, k as u32) as u64 * level_size(h, k as u32) as u64;
        at += bytes * format.bytes_per_texel() as u64;
    }
    if count == 1 {
        offsets[1] = offsets[0];
    }
    Some(offsets)
}

/// Both textures of `packer`'s chain as KTX2 files, each with its options (the same bake
/// id, each its own role); level 1 from `level_one` where the pass packed it. Returns the
/// quantisation statistics. Bytes of one band a texture: `band_bytes` (at least a row).
/// With `placed` = `(first, offsets)`, levels below `first` are in the files already, at
/// the offsets [`early_offsets`] gave each file (levels 0 and 1), written during the pass.
pub fn write_pair_streamed<W: Sink + Seek>(
    packer: &Packer<'_>,
    level_one: Option<&PackedLevelOne>,
    id: &BakeId,
    (lean1, o1, w1): (&Path, &Ktx2Options, &mut W),
    (lean2, o2, w2): (&Path, &Ktx2Options, &mut W),
    band_bytes: usize,
    placed: Option<(usize, [[u64; 2]; 2])>,
) -> Result<PackStats> {
    let chain = packer.chain();
    let count = chain.level_count();
    let first = placed.map_or(0, |(first, _)| first.min(count));
    let mut f1 = LevelFile::start(FileShape::of_pair(packer, o1), (id, o1, 0), lean1, w1)?;
    let mut f2 = LevelFile::start(FileShape::of_pair(packer, o2), (id, o2, 0), lean2, w2)?;
    // Every (level, rows) band in file order: the smallest level first.
    let bands: Vec<(usize, std::ops::Range<u32>)> = (first..count)
        .rev()
        .flat_map(|k| {
            let rows = (band_bytes / packer.row_bytes(k)).max(1) as u32;
            let h = chain.level_dims(k).1;
            (0..h.div_ceil(rows)).map(move |b| (k, b * rows..((b + 1) * rows).min(h)))
        })
        .collect();
    let packed_one = level_one.filter(|_| count > 1);
    // Level 1 packed during the pass is read back from its scratch file.
    let pack = |(k, rows): &(usize, std::ops::Range<u32>),
                buf: &mut (Vec<u8>, Vec<u8>)|
     -> Result<PackStats> {
        if let (1, Some(p)) = (*k, packed_one) {
            let (first, n) = (rows.start as usize, rows.len());
            p.read_rows(first, n, (&mut buf.0, &mut buf.1))?;
            return Ok(PackStats::default());
        }
        let n = packer.row_bytes(*k) * rows.len();
        buf.0.resize(n, 0);
        buf.1.resize(n, 0);
        Ok(packer.pack_rows(*k, rows.clone(), &mut buf.0, &mut buf.1))
    };
    let mut stats = packed_one.map_or_else(PackStats::default, |p| p.stats);
    if count == 0 {
        return Err(Error::Unsupported("a KTX2 file needs a level".into()));
    }
    let (mut cur, mut next) = <((Vec<u8>, Vec<u8>), (Vec<u8>, Vec<u8>))>::default();
    if let Some(b) = bands.first() {
        stats = stats.merge(pack(b, &mut cur)?);
    }
    for (i, (k, rows)) in bands.iter().enumerate() {
        let last_of_level = bands.get(i + 1).is_none_or(|(n, _)| n != k);
        let level_bytes = packer.row_bytes(*k) as u64 * chain.level_dims(*k).1 as u64;
        let band = |f: &mut LevelFile<'_, W>, bytes: &[u8]| {
            if rows.start == 0 {
                f.begin_level(*k, level_bytes)?;
            }
            f.put(bytes)?;
            if last_of_level {
                f.end_level(*k)
            } else {
                Ok(())
            }
        };
        let (written, packed) = rayon::join(
            || rayon::join(|| band(&mut f1, &cur.0), || band(&mut f2, &cur.1)),
            || bands.get(i + 1).map(|b| pack(b, &mut next)),
        );
        written.0?;
        written.1?;
        if let Some(st) = packed.transpose()? {
            stats = stats.merge(st);
        }
        std::mem::swap(&mut cur, &mut next);
    }
    // The levels written during the pass, last in file order: where the header says.
    if let Some((_, offsets)) = placed {
        for k in (0..first).rev() {
            let level_bytes = packer.row_bytes(k) as u64 * chain.level_dims(k).1 as u64;
            f1.placed(k, level_bytes, offsets[0][k])?;
            f2.placed(k, level_bytes, offsets[1][k])?;
        }
    }
    f1.finish()?;
    f2.finish()?;
    Ok(stats)
}

/// Levels of at least this many bytes are compressed by zstd's workers.
const MT_LEVEL_BYTES: u64 = 4 << 20;
/// The input of one of zstd's jobs.
const MT_JOB_BYTES: u32 = 1 << 20;

/// One file being written: where its next byte goes, its level index so far, and the
/// level being compressed.
pub(crate) struct LevelFile<'w, W: Sink + Seek> {
    path: &'w Path,
    options: &'w Ktx2Options,
    shape: FileShape,
    kvd: Vec<u8>,
    /// zstd's worker threads for a large level (0: none).
    workers: u32,
    /// Bytes written so far (the file's length).
    at: u64,
    /// Per level `[byteOffset, byteLength, uncompressedByteLength]`.
    index: Vec<[u64; 3]>,
    /// The writer, or the zstd frame of the level under way that holds it.
    out: Out<'w, W>,
    /// The level under way goes to zstd's workers and ends on a job boundary (below).
    ends_on_job: bool,
}

enum Out<'w, W: Write> {
    Plain(&'w mut W),
    Zstd(zstd::stream::write::Encoder<'static, Counted<&'w mut W>>),
    /// Only while switching between the two.
    Moving,
}

/// A writer that counts what passes through it (a zstd frame's compressed length).
struct Counted<W> {
    inner: W,
    bytes: u64,
}

impl<W: Write> Write for Counted<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.bytes += n as u64;
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

/// What a file's header says besides its level index: `vkFormat` and `typeSize`, level 0's
/// size, the level count, the bytes of the unit its levels are made of (alignment) and its
/// data format descriptor.
pub(crate) struct FileShape {
    pub format: (u32, u32),
    pub size: (u32, u32),
    pub count: usize,
    pub unit: usize,
    pub dfd: Vec<u8>,
}

impl FileShape {
    /// The shape of any texture's file ([`super::write_levels`]'s header).
    pub fn of(shape: &TextureShape, options: &Ktx2Options) -> Self {
        let zstd = options.zstd.is_some();
        Self {
            format: format_words((shape.format, shape.channels, shape.block)),
            size: shape.sizes[0],
            count: shape.sizes.len(),
            unit: shape.unit_bytes(),
            dfd: match shape.block {
                Some(b) => block_format_descriptor(b, zstd),
                None => data_format_descriptor(shape.format, shape.channels, zstd),
            },
        }
    }

    /// The shape of a LEAN pair's file (four channels of the packer's format).
    fn of_pair(packer: &Packer<'_>, options: &Ktx2Options) -> Self {
        let chain = packer.chain();
        Self::of_pair_format(
            packer.format(),
            chain.level_dims(0),
            chain.level_count(),
            options,
        )
    }

    /// A pair file of `count` levels of `format` from `size` down.
    fn of_pair_format(
        format: StorageFormat,
        size: (u32, u32),
        count: usize,
        options: &Ktx2Options,
    ) -> Self {
        Self {
            format: format_words((format, 4, None)),
            size,
            count,
            unit: format.bytes_per_texel(),
            dfd: data_format_descriptor(format, 4, options.zstd.is_some()),
        }
    }
}

impl<'w, W: Sink + Seek> LevelFile<'w, W> {
    /// Room for the header (written last, at 0).
    /// zstd compresses a large level with `workers` threads of its own (0: on the caller's
    /// thread, for writers that already compress several files side by side).
    pub fn start(
        shape: FileShape,
        (id, options, workers): (&BakeId, &'w Ktx2Options, u32),
        path: &'w Path,
        w: &'w mut W,
    ) -> Result<Self> {
        let kvd = key_value_data(id, options);
        let len = head_len(shape.count, &shape.dfd, &kvd);
        w.write_all(&vec![0u8; len]).map_err(|e| io(path, e))?;
        Ok(Self {
            path,
            options,
            index: vec![[0; 3]; shape.count],
            shape,
            kvd,
            workers,
            at: len as u64,
            out: Out::Plain(w),
            ends_on_job: false,
        })
    }

    /// The file's path (errors name it).
    pub fn path(&self) -> &'w Path {
        self.path
    }

    /// Level `k` starts: aligned, and under zstd a frame of `raw` bytes opens.
    pub fn begin_level(&mut self, k: usize, raw: u64) -> Result<()> {
        let Out::Plain(w) = std::mem::replace(&mut self.out, Out::Moving) else {
            unreachable!("a level starts after the one before it ended")
        };
        let aligned = self
            .at
            .next_multiple_of(level_alignment(self.shape.unit, self.options) as u64);
        let pad = (aligned - self.at) as usize;
        w.write_all(&[0u8; 16][..pad])
            .map_err(|e| io(self.path, e))?;
        self.at = aligned;
        self.index[k] = [aligned, 0, raw];
        self.out = match self.options.zstd {
            None => Out::Plain(w),
            Some(level) => {
                let mut e =
                    zstd::stream::write::Encoder::new(Counted { inner: w, bytes: 0 }, level)
                        .map_err(zstd_error)?;
                // The frame header records the level's length, as one-shot compression does.
                e.set_pledged_src_size(Some(raw)).map_err(zstd_error)?;
                e.include_contentsize(true).map_err(zstd_error)?;
                // A large level is compressed by zstd's own workers where asked, while the
                // producer makes the next band: one frame still, whose jobs are compressed
                // side by side.
                let workers = raw >= MT_LEVEL_BYTES && self.workers > 0;
                if workers {
                    e.multithread(self.workers).map_err(zstd_error)?;
                    // Small jobs: what the workers hold stays a few MiB.
                    e.set_parameter(zstd::zstd_safe::CParameter::JobSize(MT_JOB_BYTES))
                        .map_err(zstd_error)?;
                }
                self.ends_on_job = workers && raw.is_multiple_of(MT_JOB_BYTES as u64);
                Out::Zstd(e)
            }
        };
        Ok(())
    }

    /// A band of the level under way.
    pub fn put(&mut self, bytes: &[u8]) -> Result<()> {
        match &mut self.out {
            Out::Plain(w) => {
                w.write_all(bytes).map_err(|e| io(self.path, e))?;
                self.at += bytes.len() as u64;
                w.start_writeback().map_err(|e| io(self.path, e))
            }
            Out::Zstd(e) => e.write_all(bytes).map_err(|e| io(self.path, e)),
            Out::Moving => unreachable!("a band goes to a level under way"),
        }
    }

    /// Level `k` ends: its frame closes and its length goes to the index.
    pub fn end_level(&mut self, k: usize) -> Result<()> {
        match std::mem::replace(&mut self.out, Out::Moving) {
            Out::Plain(w) => {
                self.index[k][1] = self.at - self.index[k][0];
                self.out = Out::Plain(w);
            }
            Out::Zstd(mut e) => {
                // A level of whole jobs: its last job is posted as the frame's last where the
                // workers' table was full when its last byte came, or else as an inner job
                // followed by an empty last block, which depends on the workers' timing. A
                // flush posts it as an inner job every time.
                if self.ends_on_job {
                    e.flush().map_err(|e| io(self.path, e))?;
                }
                let Counted { inner, bytes } = e.finish().map_err(|e| io(self.path, e))?;
                self.at += bytes;
                self.index[k][1] = bytes;
                inner.start_writeback().map_err(|e| io(self.path, e))?;
                self.out = Out::Plain(inner);
            }
            Out::Moving => unreachable!("a level ends once"),
        }
        Ok(())
    }

    /// Level `k`, of `raw` bytes, is in the file already (written at `offset` during the
    /// pass, uncompressed): it goes into the index where the levels before it leave it. A
    /// file whose levels would put it elsewhere (a header of another length than the offset
    /// was found for) is refused: the level would be misplaced.
    pub fn placed(&mut self, k: usize, raw: u64, offset: u64) -> Result<()> {
        debug_assert!(self.options.zstd.is_none());
        let aligned = self
            .at
            .next_multiple_of(level_alignment(self.shape.unit, self.options) as u64);
        if aligned != offset {
            return Err(Error::Unsupported(format!(
                "{}: level {k} was written at byte {offset} during the pass, but the header puts it at {aligned}",
                self.path.display()
            )));
        }
        self.index[k] = [aligned, raw, raw];
        self.at = aligned + raw;
        Ok(())
    }

    /// The header, at the start of the file, now that every level's place is known.
    pub fn finish(self) -> Result<()> {
        let Out::Plain(w) = self.out else {
            unreachable!("every level ended")
        };
        let head = head_bytes(
            self.shape.format,
            self.shape.size,
            self.options,
            &self.index,
            &self.shape.dfd,
            &self.kvd,
        );
        let at_end = |e| io(self.path, e);
        w.seek(SeekFrom::Start(0)).map_err(at_end)?;
        w.write_all(&head).map_err(at_end)?;
        w.seek(SeekFrom::Start(self.at)).map_err(at_end)?;
        w.flush().map_err(at_end)
    }
}

fn io(path: &Path, e: std::io::Error) -> Error {
    Error::Io(e).with_path(path)
}
