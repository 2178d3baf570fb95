//! Textures written as they are made: the producer hands each texture's bytes over band by
//! band, in the order its file holds the levels ([`Container::level_order`]), and they go
//! straight to the file (DDS: after its header; KTX2: each level its own zstd frame where
//! asked, the header last; EXR: tiles compressed on the pool as each row of tiles is
//! complete). No texture is ever held whole, so the layouts other than the pair cost near
//! what the pair costs in memory (docs/BENCHMARKS.md). The bytes equal those of the
//! whole-texture writers ([`Container::write_plain`]) but for compression: EXR's ZIP here is
//! leanbake's own ([`crate::exr`]), and streamed zstd frames may differ from one-shot ones;
//! the texels read back are the same.

use std::io::Seek;
use std::path::Path;

use lean_core::storage::{LevelOrder, TextureShape};
use lean_core::{Error, Result};

use crate::container::{Container, Stamp};
use crate::io::Sink;
use crate::{dds, exr, ktx2};

/// Where a producer puts one texture's bytes.
pub trait BandSink: Send {
    /// The next bytes of level `k`: whole rows (of texels, or of 4x4 blocks), the levels in
    /// their file's order, each level's rows in order. Anything else is refused.
    fn put(&mut self, k: usize, bytes: &[u8]) -> Result<()>;

    /// Pass over level `k`, whole, in its turn: its bytes are in the file already, written at
    /// their place while the pass made them ([`crate::placed`]). Only a DDS file, whose level
    /// offsets are fixed, takes it.
    fn skip(&mut self, k: usize) -> Result<()>;
}

/// One texture to write: its container, shape, name (an EXR layer's, a KTX2 role's), stamp,
/// and the file (`path` names it in errors).
pub struct Target<'a, W> {
    pub container: Container,
    pub shape: &'a TextureShape,
    pub name: &'a str,
    pub stamp: &'a Stamp,
    pub path: &'a Path,
    pub w: &'a mut W,
}

impl Container {
    /// The order this container's files hold their levels in, which a streamed texture's
    /// producer follows.
    pub fn level_order(self) -> LevelOrder {
        match self {
            Container::Dds | Container::Exr => LevelOrder::FinestFirst,
            Container::Ktx2 => LevelOrder::CoarsestFirst,
        }
    }
}

/// Write one texture as `produce` makes it; what it returns is returned once the file is
/// complete. A texture left incomplete is an error.
pub fn write_one<W: Sink + Seek, T>(
    target: Target<'_, W>,
    produce: impl FnOnce(&mut dyn BandSink) -> Result<T>,
) -> Result<T> {
    let Target {
        container,
        shape,
        name,
        stamp,
        path,
        w,
    } = target;
    let progress = Progress::new(shape, container.level_order());
    match container {
        Container::Dds => {
            let head = dds::shape_header(shape, &stamp.id)?;
            w.write_all(&head).map_err(|e| io(path, e))?;
            let mut sink = DdsSink { path, w, progress };
            let t = produce(&mut sink)?;
            sink.complete()?;
            Ok(t)
        }
        Container::Ktx2 => {
            let file = ktx2::LevelFile::start(
                ktx2::FileShape::of(shape, &stamp.ktx2),
                // The producer's bands are made on the pool while a level is compressed.
                (&stamp.id, &stamp.ktx2, rayon::current_num_threads() as u32),
                path,
                w,
            )?;
            let mut sink = Ktx2Sink {
                file,
                shape,
                progress,
            };
            let t = produce(&mut sink)?;
            sink.progress.complete(path)?;
            sink.file.finish()?;
            Ok(t)
        }
        Container::Exr => exr::write_streamed(
            shape,
            name,
            (&stamp.id, stamp.exr),
            (path, w),
            progress,
            produce,
        ),
    }
}

/// Write two textures as `produce` makes them (both at once: a layout's two textures from one
/// pass over the chain).
pub fn write_two<W: Sink + Seek, T>(
    a: Target<'_, W>,
    b: Target<'_, W>,
    produce: impl FnOnce(&mut dyn BandSink, &mut dyn BandSink) -> Result<T>,
) -> Result<T> {
    write_one(a, |sa| write_one(b, |sb| produce(sa, sb)))
}

/// What a texture has been given so far, against its shape.
pub(crate) struct Progress {
    /// Each level's bytes.
    sizes: Vec<usize>,
    /// The levels in file order, and how far along they are.
    order: Vec<usize>,
    at: usize,
    filled: usize,
}

/// Where a band falls in its level.
pub(crate) struct Step {
    pub begins: bool,
    pub ends: bool,
}

impl Progress {
    pub fn new(shape: &TextureShape, order: LevelOrder) -> Self {
        let count = shape.sizes.len();
        Self {
            sizes: (0..count).map(|k| shape.level_bytes(k)).collect(),
            order: order.levels(count).collect(),
            at: 0,
            filled: 0,
        }
    }

    /// Account `len` bytes of level `k`, refused unless they are the next of the file.
    pub fn take(&mut self, k: usize, len: usize, path: &Path) -> Result<Step> {
        let current = self.order.get(self.at).copied();
        if current != Some(k) || self.filled + len > self.sizes[k] {
            return Err(Error::Parameter(format!(
                "{}: {len} bytes of level {k} out of order (expected {})",
                path.display(),
                current.map_or("no more".into(), |c| format!("level {c}"))
            )));
        }
        let begins = self.filled == 0;
        self.filled += len;
        let ends = self.filled == self.sizes[k];
        if ends {
            self.at += 1;
            self.filled = 0;
        }
        Ok(Step { begins, ends })
    }

    /// Account the whole of level `k` at once (refused unless it is the next level and none
    /// of it was given): its length.
    pub fn rest_of(&mut self, k: usize, path: &Path) -> Result<usize> {
        let len = self.sizes.get(k).copied().unwrap_or(0);
        if self.filled != 0 {
            return Err(Error::Parameter(format!(
                "{}: level {k} skipped after part of it was given",
                path.display()
            )));
        }
        self.take(k, len, path)?;
        Ok(len)
    }

    /// Every level given whole.
    pub fn complete(&self, path: &Path) -> Result<()> {
        match self.order.get(self.at) {
            None => Ok(()),
            Some(k) => Err(Error::Parameter(format!(
                "{}: the texture ended before level {k} was complete",
                path.display()
            ))),
        }
    }
}

fn io(path: &Path, e: std::io::Error) -> Error {
    Error::Io(e).with_path(path)
}

/// A DDS file: its header, then every level as it comes.
struct DdsSink<'w, W: Sink> {
    path: &'w Path,
    w: &'w mut W,
    progress: Progress,
}

impl<W: Sink + Seek> BandSink for DdsSink<'_, W> {
    fn put(&mut self, k: usize, bytes: &[u8]) -> Result<()> {
        self.progress.take(k, bytes.len(), self.path)?;
        self.w.write_all(bytes).map_err(|e| io(self.path, e))?;
        self.w.start_writeback().map_err(|e| io(self.path, e))
    }

    fn skip(&mut self, k: usize) -> Result<()> {
        let len = self.progress.rest_of(k, self.path)?;
        self.w
            .seek(std::io::SeekFrom::Current(len as i64))
            .map(|_| ())
            .map_err(|e| io(self.path, e))
    }
}

impl<W: Sink> DdsSink<'_, W> {
    fn complete(self) -> Result<()> {
        self.progress.complete(self.path)?;
        self.w.flush().map_err(|e| io(self.path, e))
    }
}

/// A KTX2 file: each level opened, fed and closed as its bytes come (smallest first).
struct Ktx2Sink<'w, W: Sink + Seek> {
    file: ktx2::LevelFile<'w, W>,
    shape: &'w TextureShape,
    progress: Progress,
}

impl<W: Sink + Seek> BandSink for Ktx2Sink<'_, W> {
    fn put(&mut self, k: usize, bytes: &[u8]) -> Result<()> {
        let step = self.progress.take(k, bytes.len(), self.file.path())?;
        if step.begins {
            self.file.begin_level(k, self.shape.level_bytes(k) as u64)?;
        }
        self.file.put(bytes)?;
        if step.ends {
            self.file.end_level(k)?;
        }
        Ok(())
    }

    fn skip(&mut self, k: usize) -> Result<()> {
        Err(placed_elsewhere(k, self.file.path()))
    }
}

/// The refusal of [`BandSink::skip`] by a container whose levels' offsets are not fixed.
pub(crate) fn placed_elsewhere(k: usize, path: &Path) -> Error {
    Error::Parameter(format!(
        "{}: level {k} cannot be written ahead of its turn in this container",
        path.display()
    ))
}

#[cfg(test)]
mod tests {
    use std::io::Cursor;

    use lean_core::storage::block::BlockFormat;
    use lean_core::storage::{PlainLevel, PlainTexture, StorageFormat};

    use super::*;
    use crate::bake_id::BakeId;
    use crate::ktx2::Ktx2Options;

    /// A texture of `shape` whose texels are distinct values (blocks: arbitrary bytes, which
    /// BC5 decodes whatever they are).
    fn texture(shape: &TextureShape) -> PlainTexture {
        let levels = (0..shape.sizes.len())
            .map(|k| {
                let (width, height) = shape.sizes[k];
                let n = shape.level_bytes(k);
                let bytes = match shape.block {
                    Some(_) => (0..n).map(|i| (i * 7 + k * 13) as u8).collect(),
                    None => {
                        let cb = shape.format.channel_bytes();
                        let mut b = Vec::with_capacity(n);
                        for i in 0..n / cb {
                            let v = (i % 1000) as f32 / 999.0 + k as f32;
                            shape.format.put_channel(v, &mut b);
                        }
                        b
                    }
                };
                PlainLevel {
                    width,
                    height,
                    bytes,
                }
            })
            .collect();
        PlainTexture {
            format: shape.format,
            channels: shape.channels,
            block: shape.block,
            levels,
        }
    }

    /// `t` written by [`write_one`], its levels handed over `rows` rows (of texels or of
    /// blocks) at a time in the container's order.
    fn streamed(container: Container, stamp: &Stamp, t: &PlainTexture, rows: usize) -> Vec<u8> {
        let shape = t.shape();
        let mut w = Cursor::new(Vec::new());
        let target = Target {
            container,
            shape: &shape,
            name: "normal",
            stamp,
            path: Path::new("t"),
            w: &mut w,
        };
        write_one(target, |sink| {
            for k in container.level_order().levels(shape.sizes.len()) {
                let (_, h) = shape.sizes[k];
                let units = if shape.block.is_some() {
                    h.div_ceil(4)
                } else {
                    h
                } as usize;
                let bytes = &t.levels[k].bytes;
                let per = bytes.len() / units;
                for band in bytes.chunks(per * rows) {
                    sink.put(k, band)?;
                }
            }
            Ok(())
        })
        .unwrap();
        w.into_inner()
    }

    fn read(container: Container, bytes: &[u8]) -> Vec<(u32, u32, Vec<u8>)> {
        match container {
            Container::Dds => dds::read(bytes),
            Container::Ktx2 => ktx2::read(bytes),
            Container::Exr => exr::read(bytes),
        }
        .unwrap()
        .levels
    }

    /// Every container, with and without zstd, in half (four channels and one) and BC5, on odd
    /// sizes, in bands of several heights: the levels read back (by each container's reader)
    /// are the texture's, and where nothing is compressed the bytes are the whole-texture
    /// writer's.
    #[test]
    fn a_texture_written_as_it_is_made_reads_back_whole() {
        let id = BakeId::from_hex("00112233445566778899aabbccddeeff").unwrap();
        let shapes = [
            TextureShape::chain(StorageFormat::Rgba16F, 4, None, (37, 23)),
            TextureShape::chain(StorageFormat::Rgba16F, 1, None, (70, 131)),
            TextureShape::chain(StorageFormat::Rgba32F, 4, None, (1, 9)),
            TextureShape::chain(
                StorageFormat::Rgba8Unorm,
                2,
                Some(BlockFormat::Bc5),
                (37, 23),
            ),
        ];
        for shape in &shapes {
            let t = texture(shape);
            for container in [Container::Dds, Container::Ktx2, Container::Exr] {
                if container == Container::Exr && shape.block.is_some() {
                    continue;
                }
                for zstd in [None, Some(3)] {
                    if zstd.is_some() && container != Container::Ktx2 {
                        continue;
                    }
                    let stamp = Stamp {
                        id,
                        ktx2: Ktx2Options {
                            zstd,
                            ..Default::default()
                        },
                        ..Stamp::default()
                    };
                    let mut whole = Cursor::new(Vec::new());
                    container
                        .write_plain(&t, "normal", &stamp, &mut whole)
                        .unwrap();
                    let whole = whole.into_inner();
                    for rows in [1, 5, 64] {
                        let what = format!("{shape:?} {container:?} {zstd:?} bands of {rows}");
                        let bytes = streamed(container, &stamp, &t, rows);
                        let expected: Vec<_> = t
                            .levels
                            .iter()
                            .map(|l| (l.width, l.height, l.bytes.clone()))
                            .collect();
                        assert_eq!(read(container, &bytes), expected, "{what}");
                        if zstd.is_none() && container != Container::Exr {
                            assert!(bytes == whole, "{what}: the whole writer's bytes");
                        }
                    }
                }
            }
        }
    }

    /// Bands out of the file's order, past a level's end, or too few are refused, naming the
    /// file; nothing panics.
    #[test]
    fn bands_out_of_order_or_missing_are_refused() {
        let shape = TextureShape::chain(StorageFormat::Rgba16F, 4, None, (8, 8));
        let t = texture(&shape);
        let stamp = Stamp::default();
        for container in [Container::Dds, Container::Ktx2, Container::Exr] {
            let order: Vec<usize> = container.level_order().levels(4).collect();
            let wrong = *order.last().unwrap();
            type Produce<'a> = Box<dyn Fn(&mut dyn BandSink) -> Result<()> + 'a>;
            let cases: [(&str, Produce); 3] = [
                (
                    "a level out of order",
                    Box::new(|s| s.put(wrong, &t.levels[wrong].bytes)),
                ),
                (
                    "too many bytes",
                    Box::new(|s| {
                        let mut b = t.levels[order[0]].bytes.clone();
                        b.extend_from_slice(&[0; 8]);
                        s.put(order[0], &b)
                    }),
                ),
                (
                    "a level missing",
                    Box::new(|s| s.put(order[0], &t.levels[order[0]].bytes)),
                ),
            ];
            for (what, produce) in cases {
                let mut w = Cursor::new(Vec::new());
                let target = Target {
                    container,
                    shape: &shape,
                    name: "n",
                    stamp: &stamp,
                    path: Path::new("out/t.x"),
                    w: &mut w,
                };
                let e = write_one(target, |s| produce(s)).unwrap_err();
                assert!(
                    e.to_string().contains("out/t.x"),
                    "{container:?} {what}: {e}"
                );
            }
        }
    }
}
