//! A PNG decoded row by row on a thread of its own while the pass over level 0 reads the rows
//! already decoded, so decoding the file and the first pass over its texels overlap. The
//! common normal map streams: an 8-bit PNG that is not interlaced, within the decoding budget
//! (`crate::input::streamable_png`). Any other file is decoded whole, then passed over.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;
use std::sync::OnceLock;

use super::{Outcome, PassSink, Rows, over_rows};
use crate::error::{Error, Result};
use crate::input::{self, RawImage, RowDecoder, Samples, png_stream, streamable_png};
use crate::mip::Precision;
use crate::normal::DecodeOptions;

/// A decoded image, and the pass over its level 0 where it ran on the rows as they were
/// decoded (`None`: the file does not stream; run [`super::over_image`]).
pub struct Streamed {
    pub image: RawImage,
    pub outcome: Option<Outcome>,
}

/// Read an image file and decode it, running the pass over level 0 on its rows as they are
/// decoded where the file streams, while `side` reads the same bytes on another thread (the
/// bake hashes them there: the PNG decoder is single-threaded, so the hash is free). Errors
/// name the file.
pub fn load_streaming<T: Send>(
    path: &Path,
    side: impl FnOnce(&[u8]) -> T + Send,
    opts: &DecodeOptions,
    precision: Precision,
    sink: Option<&dyn PassSink>,
) -> Result<(T, Streamed)> {
    let bytes = input::read_input(path)?;
    let (t, streamed) = decode_streaming(&bytes, path, side, opts, precision, sink);
    Ok((t, streamed.map_err(|e| e.with_path(path))?))
}

/// [`load_streaming`] of bytes already read (`path` names the file for its extension; errors
/// do not name it). What the pass found is dropped when the file turns out to be damaged.
pub fn decode_streaming<T: Send>(
    bytes: &[u8],
    path: &Path,
    side: impl FnOnce(&[u8]) -> T + Send,
    opts: &DecodeOptions,
    precision: Precision,
    sink: Option<&dyn PassSink>,
) -> (T, Result<Streamed>) {
    let Some((header, decoder)) = streamable_png(bytes) else {
        let (t, image) = rayon::join(|| side(bytes), || input::decode(bytes, path));
        let image = image.map(|image| Streamed {
            image,
            outcome: None,
        });
        return (t, image);
    };
    // The `png` crate stops at the last row: the file is checked to its end beside it. Our
    // own decoder checks it as it goes.
    let checks_to_end = matches!(decoder, RowDecoder::Own(_));
    let side = |b: &[u8]| {
        rayon::join(
            || side(b),
            || match checks_to_end {
                true => Ok(()),
                false => png_stream::check(b),
            },
        )
    };
    let pass = |header: &RawImage, rows: &Rows<'_>| over_rows(header, opts, precision, sink, rows);
    let ((t, checked), image, outcome) = stream_png(bytes, header, decoder, side, pass);
    let streamed = checked.and(image).and_then(|image| {
        // Every row came (the image decoded), so the pass read them all.
        let outcome =
            outcome?.ok_or_else(|| Error::input("corrupt", "rows of the PNG were lost"))?;
        Ok(Streamed {
            image,
            outcome: Some(outcome),
        })
    });
    (t, streamed)
}

/// Rows per published band of a streamed PNG.
const STREAM_BAND: usize = 16;

/// Decode a [`streamable_png`] with `decoder` on a thread of its own, publishing bands of
/// rows as they are done, while `side` and `consume` run in the thread pool.
fn stream_png<T: Send, R: Send>(
    bytes: &[u8],
    header: RawImage,
    decoder: RowDecoder<'_>,
    side: impl FnOnce(&[u8]) -> T + Send,
    consume: impl FnOnce(&RawImage, &Rows<'_>) -> R + Send,
) -> (T, Result<RawImage>, R) {
    let row_len = header.width as usize * header.channels as usize;
    let height = header.height as usize;
    let mut samples = vec![0u8; row_len * height];
    let (t, decoded, r) = {
        let bands: Vec<OnceLock<Option<&[u8]>>> = (0..height.div_ceil(STREAM_BAND))
            .map(|_| OnceLock::new())
            .collect();
        let chunks = samples.chunks_mut(row_len * STREAM_BAND);
        let rows = |y: usize| -> Option<&[u8]> {
            let band = (*bands[y / STREAM_BAND].wait())?;
            let at = (y % STREAM_BAND) * row_len;
            Some(&band[at..at + row_len])
        };
        let failed = || Error::input("corrupt", "the PNG decoder failed on this file");
        std::thread::scope(|scope| {
            let decoder = scope.spawn(|| {
                let result = catch_unwind(AssertUnwindSafe(|| {
                    decode_png_rows(bytes, decoder, row_len, chunks, &bands)
                }))
                .unwrap_or_else(|_| Err(failed()));
                // Whatever was not published never will be: release the readers.
                for band in &bands {
                    let _ = band.set(None);
                }
                result
            });
            let (t, r) = rayon::join(|| side(bytes), || consume(&header, &rows));
            let decoded = decoder.join().unwrap_or_else(|_| Err(failed()));
            (t, decoded, r)
        })
    };
    let image = decoded.map(|()| RawImage {
        samples: Samples::U8(samples),
        ..header
    });
    (t, image, r)
}

/// Decode every row into `chunks` (bands of [`STREAM_BAND`] rows), publishing each band.
fn decode_png_rows<'a>(
    bytes: &[u8],
    decoder: RowDecoder<'_>,
    row_len: usize,
    chunks: std::slice::ChunksMut<'a, u8>,
    bands: &[OnceLock<Option<&'a [u8]>>],
) -> Result<()> {
    let mut reader = match decoder {
        RowDecoder::Crate(reader) => reader,
        RowDecoder::Own(layout) => {
            let mut bands = chunks.zip(bands);
            let mut band = bands.next();
            let mut filled = 0;
            return png_stream::decode_rows(bytes, layout, |row| {
                let (chunk, lock) = band.take().expect("no more rows than the header says");
                chunk[filled..filled + row_len].copy_from_slice(row);
                filled += row_len;
                if filled == chunk.len() {
                    let _ = lock.set(Some(chunk));
                    band = bands.next();
                    filled = 0;
                } else {
                    band = Some((chunk, lock));
                }
                Ok(())
            });
        }
    };
    let corrupt = |e: png::DecodingError| Error::input("corrupt", format!("cannot decode: {e}"));
    for (chunk, band) in chunks.zip(bands) {
        for row in chunk.chunks_mut(row_len) {
            if reader.read_row(row).map_err(corrupt)?.is_none() {
                return Err(Error::input("corrupt", "the PNG ends before its last row"));
            }
        }
        let _ = band.set(Some(chunk));
    }
    Ok(())
}
