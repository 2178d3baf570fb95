//! Reading image files into memory, keeping what validation needs to know about them.
//!
//! PNG, TGA, TIFF and JPEG go through the `image` crate; EXR through `exr` directly, because
//! `image` insists on RGB(A) and a normal map stored as two channels (R, G) is common in EXR.
//! PNG chunks that say how the pixels are encoded (sRGB, gAMA, iCCP, palette, interlace) are
//! read with the `png` crate, since `image` reports every PNG as sRGB.
//!
//! Every decoder call is wrapped in `catch_unwind`: a decoder that panics on a hostile file
//! (the exr crate does on some) becomes an `Error::Input`, never a crash.

use std::io::Cursor;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;

use crate::error::{Error, Result};

pub(crate) mod png_stream;

/// The samples of an image as the file stored them (no conversion to float).
#[derive(Debug, Clone)]
pub enum Samples {
    /// 8-bit unsigned normalised.
    U8(Vec<u8>),
    /// 16-bit unsigned normalised.
    U16(Vec<u16>),
    /// Float (EXR half or float, widened to f32).
    F32(Vec<f32>),
}

/// What the file said about itself beyond its pixels.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SourceInfo {
    /// Container name: "png", "tga", "tiff", "jpeg" or "exr".
    pub container: &'static str,
    /// Bits per sample in the file (8, 16 or 32 for float; 16 for EXR half).
    pub bit_depth: u8,
    /// PNG palette (indexed colour), expanded on decode.
    pub palette: bool,
    /// PNG Adam7 interlacing.
    pub interlaced: bool,
    /// The file had an alpha channel (ignored for normals).
    pub has_alpha: bool,
    /// A colour-encoding tag that says the pixels are sRGB-encoded ("sRGB chunk",
    /// "gAMA 0.45455", "iCCP 'name'"), or `None` when the file says nothing or says linear.
    pub srgb_tag: Option<String>,
}

/// A decoded image: `channels` interleaved samples per texel, rows top to bottom.
#[derive(Debug, Clone)]
pub struct RawImage {
    pub width: u32,
    pub height: u32,
    /// Samples per texel: 1 (grey), 2 (grey+alpha, or R,G for EXR), 3 or 4.
    pub channels: u8,
    /// For EXR, the channel names in storage order of `samples` (e.g. `["R","G"]`).
    pub channel_names: Vec<String>,
    pub samples: Samples,
    pub info: SourceInfo,
}

impl RawImage {
    /// Texel count.
    pub fn texels(&self) -> usize {
        self.width as usize * self.height as usize
    }

    /// Sample `c` of texel `i` as f32: integer formats are normalised to [0, 1].
    #[inline]
    pub fn sample(&self, i: usize, c: usize) -> f32 {
        let k = i * self.channels as usize + c;
        match &self.samples {
            Samples::U8(v) => v[k] as f32 * (1.0 / 255.0),
            Samples::U16(v) => v[k] as f32 * (1.0 / 65535.0),
            Samples::F32(v) => v[k],
        }
    }

    /// True when samples are floats (EXR), i.e. not unorm-encoded.
    pub fn is_float(&self) -> bool {
        matches!(self.samples, Samples::F32(_))
    }

    /// True when the image carries colour (3+ channels, or 2 named R,G in EXR).
    pub fn has_color(&self) -> bool {
        self.channels >= 3 || (self.channels == 2 && self.info.container == "exr")
    }
}

/// Read and decode an image file. Returns the file's bytes too (for hashing) so the file is
/// read exactly once.
pub fn load(path: &Path) -> Result<(Vec<u8>, RawImage)> {
    let bytes = read_input(path)?;
    let image = decode(&bytes, path).map_err(|e| e.with_path(path))?;
    Ok((bytes, image))
}

/// Read an image file and decode it while `side` reads the same bytes on another thread
/// (the bake hashes them there: the PNG decoder is single-threaded, so the hash is free).
pub fn load_with<T: Send>(
    path: &Path,
    side: impl FnOnce(&[u8]) -> T + Send,
) -> Result<(T, RawImage)> {
    let bytes = read_input(path)?;
    let (t, image) = rayon::join(
        || side(&bytes),
        || decode(&bytes, path).map_err(|e| e.with_path(path)),
    );
    Ok((t, image?))
}

/// The header of a PNG that decodes row by row (`crate::pass::stream`, and [`decode`]): 8 bits
/// per sample after expansion (palette and low bit depths expand to 8-bit RGB(A)), RGB or RGBA,
/// not interlaced, and within the decoding budget of the other formats. Others go through the
/// `image` crate.
pub(crate) fn streamable_png(bytes: &[u8]) -> Option<(RawImage, RowDecoder<'_>)> {
    if !png_stream::is_png(bytes) {
        return None;
    }
    let mut decoder = png_decoder(bytes);
    decoder.set_transformations(png::Transformations::EXPAND);
    let reader = catch_unwind(AssertUnwindSafe(|| decoder.read_info().ok())).ok()??;
    let info = reader.info();
    let (color, depth) = reader.output_color_type();
    let channels: u8 = match color {
        png::ColorType::Rgb => 3,
        png::ColorType::Rgba => 4,
        _ => return None,
    };
    // The budget the `image` crate gives the other formats (its default allocation limit).
    let budget = image::Limits::default().max_alloc.unwrap_or(u64::MAX);
    let size = info.width as u64 * info.height as u64 * channels as u64;
    if info.interlaced
        || depth != png::BitDepth::Eight
        || info.width == 0
        || info.height == 0
        || size > budget
    {
        return None;
    }
    let mut source = png_source_info(info, bytes);
    source.has_alpha = channels == 4;
    // No expansion to do: our own decoder, whose one inflate also checks the whole file.
    let stored_as_is = matches!(info.color_type, png::ColorType::Rgb | png::ColorType::Rgba)
        && info.bit_depth == png::BitDepth::Eight
        && info.trns.is_none();

    let header = RawImage {
        width: info.width,
        height: info.height,
        channels,
        channel_names: Vec::new(),
        samples: Samples::U8(Vec::new()),
        info: source,
    };
    let decoder = if stored_as_is {
        RowDecoder::Own(png_stream::Layout {
            width: header.width as usize,
            height: header.height as usize,
            channels: channels as usize,
        })
    } else {
        RowDecoder::Crate(Box::new(reader))
    };
    Some((header, decoder))
}

/// What decodes the rows of a [`streamable_png`].
pub(crate) enum RowDecoder<'a> {
    /// [`png_stream::decode_rows`], which checks the file to its end as it goes.
    Own(png_stream::Layout),
    /// The `png` crate past the header, expanding palette, `tRNS` and low bit depths; it stops
    /// at the last row, so the file must be [`png_stream::check`]ed beside it.
    Crate(Box<png::Reader<Cursor<&'a [u8]>>>),
}

/// The largest input file read: the decoding budget of the largest format (EXR,
/// [`MAX_EXR_DECODED_BYTES`]); a compressed file is smaller than its pixels.
pub const MAX_INPUT_BYTES: u64 = MAX_EXR_DECODED_BYTES;

/// Read an input file whole. Only a regular file is read (a link is followed): a FIFO, a
/// device (`/dev/zero`) or a socket is refused as `unreadable` at once, without waiting for a
/// writer, and a file over [`MAX_INPUT_BYTES`] as `too-large` before it is read.
pub fn read_input(path: &Path) -> Result<Vec<u8>> {
    use std::io::Read;
    let unreadable = |msg: String| Error::input("unreadable", msg).with_path(path);
    let cannot = |e: std::io::Error| match e.kind() {
        std::io::ErrorKind::NotFound => unreadable("no such file".into()),
        _ => unreadable(format!("cannot read: {e}")),
    };
    // Looked at before it is opened: opening a FIFO for reading blocks until a writer comes.
    let meta = std::fs::metadata(path).map_err(cannot)?;
    if meta.is_dir() {
        return Err(unreadable("is a directory, not an image file".into()));
    }
    if !meta.is_file() {
        return Err(unreadable(
            "is not a regular file (a pipe, device or socket): only image files are read".into(),
        ));
    }
    let mut options = std::fs::OpenOptions::new();
    options.read(true);
    #[cfg(unix)]
    {
        // Swapped for a FIFO between the look and the open: do not wait for a writer.
        use std::os::unix::fs::OpenOptionsExt;
        options.custom_flags(libc::O_NONBLOCK);
    }
    let file = options.open(path).map_err(cannot)?;
    let meta = file.metadata().map_err(cannot)?;
    if !meta.is_file() {
        return Err(unreadable("is not a regular file".into()));
    }
    if meta.len() > MAX_INPUT_BYTES {
        return Err(Error::input(
            "too-large",
            format!(
                "the file is {} MiB, over the {} MiB input limit",
                meta.len() >> 20,
                MAX_INPUT_BYTES >> 20
            ),
        )
        .with_path(path));
    }
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    // Bounded even if the file grows while it is read.
    file.take(MAX_INPUT_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(cannot)?;
    if bytes.len() as u64 > MAX_INPUT_BYTES {
        return Err(
            Error::input("too-large", "the file grew past the input limit while read")
                .with_path(path),
        );
    }
    if bytes.is_empty() {
        return Err(unreadable("file is empty".into()));
    }
    Ok(bytes)
}

/// The first bytes of every OpenEXR file.
pub const EXR_MAGIC: [u8; 4] = [0x76, 0x2f, 0x31, 0x01];

/// Decode bytes; `path` is used for the extension when the content has no magic (TGA).
pub fn decode(bytes: &[u8], path: &Path) -> Result<RawImage> {
    if bytes.is_empty() {
        return Err(Error::input("unreadable", "file is empty"));
    }
    let guarded = catch_unwind(AssertUnwindSafe(|| {
        if png_stream::is_png(bytes) {
            if let Some((header, RowDecoder::Own(layout))) = streamable_png(bytes) {
                return decode_png_whole(bytes, header, layout);
            }
            png_stream::check(bytes)?;
        }
        if bytes.starts_with(&EXR_MAGIC) {
            decode_exr(bytes)
        } else {
            decode_with_image(bytes, path)
        }
    }));
    guarded.unwrap_or_else(|panic| {
        let what = panic
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| panic.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown".into());
        Err(Error::input(
            "corrupt",
            format!("the decoder failed on this file ({what})"),
        ))
    })
}

/// A PNG our own decoder takes, decoded whole (and so checked to its end).
fn decode_png_whole(
    bytes: &[u8],
    header: RawImage,
    layout: png_stream::Layout,
) -> Result<RawImage> {
    let mut samples = Vec::with_capacity(layout.width * layout.height * layout.channels);
    png_stream::decode_rows(bytes, layout, |row| {
        samples.extend_from_slice(row);
        Ok(())
    })?;
    Ok(RawImage {
        samples: Samples::U8(samples),
        ..header
    })
}

fn decode_with_image(bytes: &[u8], path: &Path) -> Result<RawImage> {
    use image::{DynamicImage, ImageFormat, ImageReader};
    let original = bytes;
    let bytes = &*png_stream::without_inflated_ancillary(bytes);
    let mut reader = ImageReader::new(Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| Error::input("unreadable", e.to_string()))?;
    if reader.format().is_none() {
        let unknown = || {
            Error::input(
                "unsupported-format",
                "not a recognised image (expected PNG, TGA, TIFF, JPEG or EXR)",
            )
        };
        match ImageFormat::from_path(path) {
            // TGA has no signature: the extension is all there is to go by.
            Ok(ImageFormat::Tga) => reader.set_format(ImageFormat::Tga),
            Ok(f) => {
                return Err(Error::input(
                    "corrupt",
                    format!(
                        "not a recognised image: the content does not start with the {} signature its extension promises",
                        format_name(f)
                    ),
                ));
            }
            Err(_) => return Err(unknown()),
        }
    }
    let format = reader.format().expect("set above");
    let container = match format {
        ImageFormat::Png => "png",
        ImageFormat::Tga => "tga",
        ImageFormat::Tiff => "tiff",
        ImageFormat::Jpeg => "jpeg",
        other => {
            return Err(Error::input(
                "unsupported-format",
                format!(
                    "{} is not a normal-map format that can be read (PNG, TGA, TIFF, JPEG, EXR)",
                    format_name(other)
                ),
            ));
        }
    };
    let mut info = if container == "png" {
        png_info(original)?
    } else {
        SourceInfo::default()
    };
    info.container = container;
    let img = reader.decode().map_err(|e| match e {
        image::ImageError::Unsupported(u) => Error::input("unsupported-format", u.to_string()),
        image::ImageError::Limits(l) => Error::input("too-large", l.to_string()),
        other => Error::input("corrupt", format!("cannot decode: {other}")),
    })?;
    let (width, height) = (img.width(), img.height());
    if width == 0 || height == 0 {
        return Err(Error::input("corrupt", "image has zero size"));
    }
    let channels = img.color().channel_count();
    info.has_alpha = img.color().has_alpha();
    let (samples, depth) = match img {
        DynamicImage::ImageLuma8(b) => (Samples::U8(b.into_raw()), 8),
        DynamicImage::ImageLumaA8(b) => (Samples::U8(b.into_raw()), 8),
        DynamicImage::ImageRgb8(b) => (Samples::U8(b.into_raw()), 8),
        DynamicImage::ImageRgba8(b) => (Samples::U8(b.into_raw()), 8),
        DynamicImage::ImageLuma16(b) => (Samples::U16(b.into_raw()), 16),
        DynamicImage::ImageLumaA16(b) => (Samples::U16(b.into_raw()), 16),
        DynamicImage::ImageRgb16(b) => (Samples::U16(b.into_raw()), 16),
        DynamicImage::ImageRgba16(b) => (Samples::U16(b.into_raw()), 16),
        DynamicImage::ImageRgb32F(b) => (Samples::F32(b.into_raw()), 32),
        DynamicImage::ImageRgba32F(b) => (Samples::F32(b.into_raw()), 32),
        other => (Samples::F32(other.into_rgba32f().into_raw()), 32),
    };
    let channels = if matches!(samples, Samples::F32(ref v) if v.len() == width as usize * height as usize * 4)
    {
        4
    } else {
        channels
    };
    if info.bit_depth == 0 {
        info.bit_depth = depth;
    }
    Ok(RawImage {
        width,
        height,
        channels,
        channel_names: Vec::new(),
        samples,
        info,
    })
}

/// A `png` decoder that skips the ancillary chunks it would inflate whole (an `iCCP` or
/// `zTXt` bomb): the colour profile is read, bounded, by [`png_stream::icc_profile`].
fn png_decoder(bytes: &[u8]) -> png::Decoder<Cursor<&[u8]>> {
    let mut decoder = png::Decoder::new(Cursor::new(bytes));
    decoder.set_ignore_iccp_chunk(true);
    decoder.set_ignore_text_chunk(true);
    decoder
}

/// The PNG chunks `image` does not report.
fn png_info(bytes: &[u8]) -> Result<SourceInfo> {
    let reader = png_decoder(bytes)
        .read_info()
        .map_err(|e| Error::input("corrupt", format!("cannot decode PNG header: {e}")))?;
    Ok(png_source_info(reader.info(), bytes))
}

fn png_source_info(i: &png::Info<'_>, bytes: &[u8]) -> SourceInfo {
    let srgb_tag = if i.srgb.is_some() {
        Some("sRGB chunk".to_string())
    } else if let Some(icc) = png_stream::icc_profile(bytes) {
        match icc {
            png_stream::Icc::Profile(p) => icc_says_srgb(&p),
            png_stream::Icc::Unread => Some(format!(
                "iCCP profile (over {} KiB inflated, not read)",
                png_stream::MAX_ICC_BYTES >> 10
            )),
        }
    } else if let Some(g) = i.source_gamma {
        // gAMA stores the encoding exponent: 0.45455 for sRGB-like, 1.0 for linear data.
        let g = g.into_value();
        ((g - 1.0).abs() > 0.05).then(|| format!("gAMA {g:.5}"))
    } else {
        None
    };
    SourceInfo {
        container: "png",
        bit_depth: i.bit_depth as u8,
        palette: i.color_type == png::ColorType::Indexed,
        interlaced: i.interlaced,
        has_alpha: false,
        srgb_tag,
    }
}

/// An ICC profile is taken to mean sRGB unless its description says it is linear.
fn icc_says_srgb(icc: &[u8]) -> Option<String> {
    let text: String = icc
        .iter()
        .map(|&b| {
            if b.is_ascii_graphic() || b == b' ' {
                b as char
            } else {
                ' '
            }
        })
        .collect();
    let lower = text.to_ascii_lowercase();
    if lower.contains("linear") || lower.contains("gamma 1.0") {
        None
    } else if lower.contains("srgb") {
        Some("iCCP sRGB profile".into())
    } else {
        Some("iCCP profile (not marked linear)".into())
    }
}

/// Decoded bytes an EXR may declare before it is refused as `too-large`: 1 GiB, so an
/// 8192x8192 RGBA float map still loads (the `image` crate's default budget for the other
/// formats is 512 MiB).
pub const MAX_EXR_DECODED_BYTES: u64 = 1 << 30;

/// Refuse an EXR whose header declares more pixel data than [`MAX_EXR_DECODED_BYTES`] before
/// anything is allocated for it: the `exr` crate allocates what the header says, so a
/// 2.5 KiB file with a hostile data window would otherwise take gigabytes (found by fuzzing).
fn check_exr_size(bytes: &[u8]) -> Result<()> {
    let meta = exr::meta::MetaData::read_from_buffered(Cursor::new(bytes), false)
        .map_err(|e| Error::input("corrupt", format!("cannot read the EXR header: {e}")))?;
    for header in meta.headers.iter() {
        let size = header.layer_size;
        let side = crate::storage::MAX_TEXTURE_SIDE as usize;
        if size.x() > side || size.y() > side {
            return Err(Error::input(
                "too-large",
                format!(
                    "the EXR header declares a {}x{} layer: no texture side may exceed {side}",
                    size.x(),
                    size.y()
                ),
            ));
        }
        if header.deep {
            return Err(Error::input(
                "unsupported-format",
                "a deep EXR image (samples per pixel vary): leanbake reads flat images",
            ));
        }
        if let Some(c) = header
            .channels
            .list
            .iter()
            .find(|c| c.sampling.x() != 1 || c.sampling.y() != 1)
        {
            return Err(Error::input(
                "unsupported-format",
                format!(
                    "EXR channel {} is subsampled ({}x{}): leanbake reads full-resolution channels",
                    c.name,
                    c.sampling.x(),
                    c.sampling.y()
                ),
            ));
        }
        let per_texel: u64 = header
            .channels
            .list
            .iter()
            .map(|c| c.sample_type.bytes_per_sample() as u64)
            .sum();
        let total = (size.x() as u64)
            .checked_mul(size.y() as u64)
            .and_then(|t| t.checked_mul(per_texel));
        if total.is_none_or(|t| t > MAX_EXR_DECODED_BYTES) {
            return Err(Error::input(
                "too-large",
                format!(
                    "the EXR header declares a {}x{} layer of {} channels, over the {} MiB decoding limit",
                    size.x(),
                    size.y(),
                    header.channels.list.len(),
                    MAX_EXR_DECODED_BYTES >> 20
                ),
            ));
        }
    }
    Ok(())
}

fn decode_exr(bytes: &[u8]) -> Result<RawImage> {
    use exr::prelude::{FlatSamples, ReadChannels, ReadLayers, read};
    check_exr_size(bytes)?;
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_buffered(Cursor::new(bytes))
        .map_err(|e| Error::input("corrupt", format!("cannot decode EXR: {e}")))?;
    let layer = image.layer_data;
    let (width, height) = (layer.size.x(), layer.size.y());
    if width == 0 || height == 0 {
        return Err(Error::input("corrupt", "EXR has zero size"));
    }
    let list = &layer.channel_data.list;
    // Channel names may carry a layer prefix ("normal.R"); match on the last component.
    let find = |want: &str| {
        list.iter().position(|c| {
            let name = c.name.to_string();
            name.rsplit('.')
                .next()
                .is_some_and(|n| n.eq_ignore_ascii_case(want))
        })
    };
    let picked: Vec<(String, usize)> = ["R", "G", "B", "A"]
        .iter()
        .filter_map(|n| find(n).map(|i| (n.to_string(), i)))
        .collect();
    let has = |n: &str| picked.iter().any(|(p, _)| p == n);
    let (has_b, has_a) = (has("B"), has("A"));
    let chosen: Vec<(String, usize)> = if has("R") && has("G") {
        if has_b {
            picked.into_iter().filter(|(n, _)| n != "A").collect()
        } else {
            picked
                .into_iter()
                .filter(|(n, _)| n == "R" || n == "G")
                .collect()
        }
    } else {
        // One channel (R, luminance Y, or the only one there is): a grey image, as a
        // roughness map (the baker's own roughness EXR) or a height map is.
        let single = find("R")
            .map(|i| ("R", i))
            .or_else(|| find("Y").map(|i| ("Y", i)))
            .or_else(|| (list.len() == 1).then_some(("Y", 0)));
        match single {
            Some((name, i)) => vec![(name.to_string(), i)],
            None => {
                let names: Vec<String> = list.iter().map(|c| c.name.to_string()).collect();
                return Err(Error::input(
                    "unsupported-format",
                    format!(
                        "EXR needs channels R and G (a normal map) or one channel (R or Y); found {names:?}"
                    ),
                ));
            }
        }
    };
    let channels = chosen.len();
    let texels = width * height;
    let mut samples = vec![0f32; texels * channels];
    for (c, (_, idx)) in chosen.iter().enumerate() {
        let data = &list[*idx].sample_data;
        if data.len() != texels {
            return Err(Error::input(
                "corrupt",
                "EXR channel has the wrong number of samples",
            ));
        }
        for (i, v) in data.values_as_f32().enumerate() {
            samples[i * channels + c] = v;
        }
    }
    let bit_depth = match list[chosen[0].1].sample_data {
        FlatSamples::F16(_) => 16,
        _ => 32,
    };
    Ok(RawImage {
        width: width as u32,
        height: height as u32,
        channels: channels as u8,
        channel_names: chosen.into_iter().map(|(n, _)| n).collect(),
        samples: Samples::F32(samples),
        info: SourceInfo {
            container: "exr",
            bit_depth,
            has_alpha: has_a,
            ..Default::default()
        },
    })
}

/// An image's size and decoded sample layout, read from its header only.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Dimensions {
    pub width: u32,
    pub height: u32,
    /// Bytes per decoded texel (all channels), as [`decode`] stores them.
    pub bytes_per_texel: u32,
}

/// The [`Dimensions`] of an image file's bytes without decoding its pixels (for budgets
/// checked before anything is allocated). `path` gives the extension for TGA.
pub fn dimensions(bytes: &[u8], path: &Path) -> Result<Dimensions> {
    use image::{ImageDecoder, ImageFormat, ImageReader};
    if bytes.starts_with(&EXR_MAGIC) {
        let meta = exr::meta::MetaData::read_from_buffered(Cursor::new(bytes), false)
            .map_err(|e| Error::input("corrupt", format!("cannot read the EXR header: {e}")))?;
        let header = meta
            .headers
            .first()
            .ok_or_else(|| Error::input("corrupt", "the EXR has no layer"))?;
        // Decoded as f32, at most R, G, B (and A counted for the budget).
        let channels = header.channels.list.len().min(4) as u32;
        return Ok(Dimensions {
            width: header.layer_size.x() as u32,
            height: header.layer_size.y() as u32,
            bytes_per_texel: 4 * channels,
        });
    }
    let bytes = &*png_stream::without_inflated_ancillary(bytes);
    let guarded = catch_unwind(AssertUnwindSafe(|| {
        let mut reader = ImageReader::new(Cursor::new(bytes))
            .with_guessed_format()
            .ok()?;
        if reader.format().is_none() {
            reader.set_format(ImageFormat::from_path(path).ok()?);
        }
        let decoder = reader.into_decoder().ok()?;
        let (width, height) = decoder.dimensions();
        let bytes_per_texel = decoder.color_type().bytes_per_pixel() as u32;
        Some(Dimensions {
            width,
            height,
            bytes_per_texel,
        })
    }));
    guarded
        .ok()
        .flatten()
        .ok_or_else(|| Error::input("corrupt", "cannot read the image's header"))
}

/// A format as users spell it: its first extension in capitals ("DDS", not `Dds`).
fn format_name(f: image::ImageFormat) -> String {
    f.extensions_str()
        .first()
        .map_or_else(|| format!("{f:?}"), |e| e.to_uppercase())
}
