//! Image files in and out: decoding to linear float, encoding by port type and file type,
//! written atomically.

use std::io::Cursor;
use std::path::{Path, PathBuf};

use image::{DynamicImage, ImageFormat};
use warpgraph_graph::PortType;

mod grey_float;
mod samples;

pub use samples::{Samples, from_samples};

/// Float pixels, row-major, `channels` values per pixel (1, 2 or 4).
#[derive(Clone, PartialEq)]
pub struct ImageData {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Values per pixel: 1, 2 or 4.
    pub channels: usize,
    /// `width * height * channels` values, row by row from the top.
    pub pixels: Vec<f32>,
}

/// A summary rather than every value: images hold hundreds of thousands of them.
impl std::fmt::Debug for ImageData {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let finite = self.pixels.iter().filter(|v| v.is_finite());
        let (lo, hi) = finite.fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), v| {
            (a.min(*v), b.max(*v))
        });
        write!(
            f,
            "ImageData {{ {}x{}, {} channels, values {lo}..{hi}, first pixel {:?} }}",
            self.width,
            self.height,
            self.channels,
            &self.pixels[..self.channels.min(self.pixels.len())]
        )
    }
}

impl ImageData {
    /// An image of zeros.
    pub fn new(width: u32, height: u32, channels: usize) -> Self {
        ImageData {
            width,
            height,
            channels,
            pixels: vec![0.0; width as usize * height as usize * channels],
        }
    }

    /// Builds an image from a function of (x, y) giving `channels` values.
    pub fn from_fn(
        width: u32,
        height: u32,
        channels: usize,
        mut f: impl FnMut(u32, u32) -> [f32; 4],
    ) -> Self {
        let mut img = ImageData::new(width, height, channels);
        for y in 0..height {
            for x in 0..width {
                let v = f(x, y);
                let i = img.index(x, y);
                img.pixels[i..i + channels].copy_from_slice(&v[..channels]);
            }
        }
        img
    }

    /// Where the pixel at (x, y) starts in `pixels`.
    pub fn index(&self, x: u32, y: u32) -> usize {
        (y as usize * self.width as usize + x as usize) * self.channels
    }

    /// The pixel at (x, y), padded with zeros to four channels.
    pub fn get(&self, x: u32, y: u32) -> [f32; 4] {
        let i = self.index(x, y);
        let mut out = [0.0; 4];
        out[..self.channels].copy_from_slice(&self.pixels[i..i + self.channels]);
        out
    }

    /// The pixel at (x, y) with coordinates clamped to the image, as shaders sample.
    pub fn get_clamped(&self, x: i64, y: i64) -> [f32; 4] {
        let x = x.clamp(0, self.width as i64 - 1) as u32;
        let y = y.clamp(0, self.height as i64 - 1) as u32;
        self.get(x, y)
    }

    /// The image at `factor` (at most 1) of its size, each pixel the mean of the pixels under
    /// its footprint weighted by overlap (an exact box filter, as the `resize` node
    /// shrinks); the size rounds as `resize` rounds it.
    pub fn reduced(&self, factor: f64) -> ImageData {
        let width = ((self.width as f64 * factor).round() as u32).max(1);
        let height = ((self.height as f64 * factor).round() as u32).max(1);
        // Per output column (row): the input columns (rows) under it and their overlaps.
        let footprints = |from: u32, to: u32| -> Vec<Vec<(u32, f32)>> {
            let scale = from as f64 / to as f64;
            (0..to)
                .map(|o| {
                    let (lo, hi) = (o as f64 * scale, (o + 1) as f64 * scale);
                    (lo.floor() as u32..(hi.ceil() as u32).min(from))
                        .map(|i| {
                            let overlap = hi.min(i as f64 + 1.0) - lo.max(i as f64);
                            (i, overlap.max(0.0) as f32)
                        })
                        .collect()
                })
                .collect()
        };
        let columns = footprints(self.width, width);
        let rows = footprints(self.height, height);
        ImageData::from_fn(width, height, self.channels, |x, y| {
            let mut sum = [0.0f32; 4];
            let mut total = 0.0f32;
            for &(iy, wy) in &rows[y as usize] {
                for &(ix, wx) in &columns[x as usize] {
                    let w = wx * wy;
                    let v = self.get(ix, iy);
                    for c in 0..4 {
                        sum[c] += w * v[c];
                    }
                    total += w;
                }
            }
            sum.map(|v| v / total.max(f32::MIN_POSITIVE))
        })
    }

    /// The same pixels with `channels` channels: extra channels are dropped or zero-filled.
    pub fn with_channels(&self, channels: usize) -> ImageData {
        ImageData::from_fn(self.width, self.height, channels, |x, y| self.get(x, y))
    }
}

/// How 8- and 16-bit files encode their values.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Encoding {
    /// sRGB transfer curve (photographs); decoded to linear light.
    Srgb,
    /// Values stored as they are (masks, data maps).
    Linear,
}

/// Why an image could not be read, written or taken from memory.
#[derive(Debug, thiserror::Error)]
pub enum ImageError {
    /// The file cannot be read or decoded, or its pixels are refused (too large, values
    /// that are not finite, a truncated JPEG).
    #[error("{}: cannot read the image: {message}", path.display())]
    Read {
        /// The image file.
        path: PathBuf,
        /// Why, without the path.
        message: String,
    },
    /// The image cannot be encoded or the file cannot be written.
    #[error("{}: cannot write the image: {message}", path.display())]
    Write {
        /// The image file.
        path: PathBuf,
        /// Why, without the path.
        message: String,
    },
    /// The path's extension names no file type that can be written.
    #[error("{}: unsupported file type (use .png, .jpg, .tif or .exr)", path.display())]
    UnsupportedType {
        /// The path as given.
        path: PathBuf,
    },
    /// An image handed over in memory does not fit the port it is for.
    #[error("the array cannot be used: {message}")]
    Array {
        /// What does not fit.
        message: String,
    },
}

/// Undoes the sRGB transfer curve: an encoded value in [0, 1] to linear light.
pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// Applies the sRGB transfer curve to a linear value, clamped to [0, 1] first.
pub fn linear_to_srgb(c: f32) -> f32 {
    let c = c.clamp(0.0, 1.0);
    if c <= 0.003_130_8 {
        c * 12.92
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

/// Rec. 709 luminance of linear RGB.
pub fn luminance(rgb: [f32; 3]) -> f32 {
    0.2126 * rgb[0] + 0.7152 * rgb[1] + 0.0722 * rgb[2]
}

/// What to do with NaN and infinite values in a float image file.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum NonFinitePolicy {
    /// Refuse the file, saying how many values are not finite (the default: they would
    /// spread through every filter that reads them).
    #[default]
    Error,
    /// Replace them by 0.
    Zero,
    /// NaN becomes 0, +/-infinity the largest finite f32 of its sign.
    Clamp,
}

impl std::str::FromStr for NonFinitePolicy {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "error" => Ok(NonFinitePolicy::Error),
            "zero" => Ok(NonFinitePolicy::Zero),
            "clamp" => Ok(NonFinitePolicy::Clamp),
            _ => Err(format!("`{s}`: expected error, zero or clamp")),
        }
    }
}

/// Limits and policies for reading image files.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LoadOptions {
    /// The largest width and height accepted, checked from the file's header before any
    /// pixel is decoded (the adapter's texture limit).
    pub max_side: u32,
    /// The most pixels accepted (width x height), also checked from the header.
    pub max_pixels: u64,
    /// What to do with NaN and infinite values in a float file.
    pub non_finite: NonFinitePolicy,
    /// Accept a JPEG that ends before its end-of-image marker (its missing part decodes
    /// grey). Refused by default.
    pub accept_truncated: bool,
}

impl Default for LoadOptions {
    fn default() -> Self {
        LoadOptions {
            max_side: 16384,
            // 16k x 16k: 4 GiB as RGBA float, the size of the largest texture most adapters take.
            max_pixels: 16384 * 16384,
            non_finite: NonFinitePolicy::Error,
            accept_truncated: false,
        }
    }
}

/// Decodes an image file for a port of type `ty`, with default [`LoadOptions`].
pub fn load_image(path: &Path, ty: PortType, encoding: Encoding) -> Result<ImageData, ImageError> {
    load_image_with(path, ty, encoding, &LoadOptions::default())
}

/// Decodes an image file for a port of type `ty`. PNG, JPEG and TIFF at 8 or 16 bits are
/// decoded with `encoding` (alpha is always linear); EXR and other float files are taken as
/// linear. Colour ports get RGBA; scalar and mask ports the luminance; vector and warp ports
/// the first two channels. The file is opened through the checked reader, its size checked
/// from the header against `options` before decoding, and decoded straight into the port's
/// channel count.
pub fn load_image_with(
    path: &Path,
    ty: PortType,
    encoding: Encoding,
    options: &LoadOptions,
) -> Result<ImageData, ImageError> {
    let bytes =
        warpgraph_files::read_bytes(path, warpgraph_files::FileRole::Image).map_err(|e| {
            ImageError::Read {
                path: path.to_path_buf(),
                message: without_path(&e, path),
            }
        })?;
    decode_image(path, &bytes, ty, encoding, options)
}

/// [`load_image_with`] for a file already read (`path` names it in messages): a caller that
/// hashes a file's content decodes the same bytes.
pub fn decode_image(
    path: &Path,
    bytes: &[u8],
    ty: PortType,
    encoding: Encoding,
    options: &LoadOptions,
) -> Result<ImageData, ImageError> {
    let read_err = |message: String| ImageError::Read {
        path: path.to_path_buf(),
        message,
    };
    let format = image::guess_format(bytes).map_err(|_| {
        read_err("not a PNG, JPEG, TIFF or OpenEXR file (its first bytes say otherwise)".into())
    })?;
    if format == ImageFormat::Jpeg && !options.accept_truncated && !jpeg_is_complete(bytes) {
        return Err(read_err(
            "the JPEG file is truncated (no end-of-image marker); its missing part would \
             decode grey (pass --accept-truncated to use it anyway)"
                .into(),
        ));
    }
    let channels = ty.storage_format().map_or(4, |f| f.channels());
    if let Some((width, height, values)) =
        grey_float::decode(bytes, format, options).map_err(read_err)?
    {
        return grey_image(width, height, values, channels, options).map_err(read_err);
    }
    let mut reader = image::ImageReader::with_format(Cursor::new(bytes), format);
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(options.max_side);
    limits.max_image_height = Some(options.max_side);
    // The decoder's own buffer: up to 16 bytes a pixel (RGBA float) for the accepted size.
    limits.max_alloc = Some(options.max_pixels.saturating_mul(16));
    reader.limits(limits);
    let decoder = reader.into_decoder().map_err(|e| read_err(e.to_string()))?;
    let (width, height) = image::ImageDecoder::dimensions(&decoder);
    check_size(width, height, options).map_err(read_err)?;
    let decoded = DynamicImage::from_decoder(decoder).map_err(|e| read_err(e.to_string()))?;
    port_image(decoded, channels, encoding, options).map_err(read_err)
}

/// A frame of 16-bit RGB values (a video decoder's output, say) for a port of type `ty`,
/// converted as a decoded 16-bit file would be.
pub fn from_rgb16(
    width: u32,
    height: u32,
    values: Vec<u16>,
    ty: PortType,
    encoding: Encoding,
    options: &LoadOptions,
) -> Result<ImageData, String> {
    check_size(width, height, options)?;
    let buffer = image::ImageBuffer::from_raw(width, height, values).ok_or_else(|| {
        format!(
            "a {width}x{height} frame needs {} values",
            width as u64 * height as u64 * 3
        )
    })?;
    let channels = ty.storage_format().map_or(4, |f| f.channels());
    port_image(
        DynamicImage::ImageRgb16(buffer),
        channels,
        encoding,
        options,
    )
}

/// Decoded pixels as linear float with the port's channel count.
fn port_image(
    decoded: DynamicImage,
    channels: usize,
    encoding: Encoding,
    options: &LoadOptions,
) -> Result<ImageData, String> {
    let (width, height) = (decoded.width(), decoded.height());
    let is_float = matches!(
        decoded,
        DynamicImage::ImageRgb32F(_) | DynamicImage::ImageRgba32F(_)
    );
    // The transfer curve, for files that store colour in sRGB (never float files).
    let srgb = !is_float && encoding == Encoding::Srgb;
    let decode = |c: f32| if srgb { srgb_to_linear(c) } else { c };
    // An 8- or 16-bit sample takes one of few values: each is decoded once, into a table
    // (the values decoding each sample gives; the curve's `powf` for every sample of a
    // 1600x1200 photograph took about 80 ms).
    let table = |levels: u32| -> Vec<f32> {
        (0..levels)
            .map(|v| decode(v as f32 / (levels - 1) as f32))
            .collect()
    };
    let mut out = ImageData::new(width, height, channels);
    {
        // Colour already linear, alpha as stored.
        let mut put = |i: usize, [r, g, b, a]: [f32; 4]| {
            let o = i * channels;
            match channels {
                1 => out.pixels[o] = luminance([r, g, b]),
                2 => out.pixels[o..o + 2].copy_from_slice(&[r, g]),
                _ => out.pixels[o..o + 4].copy_from_slice(&[r, g, b, a]),
            }
        };
        let linear = |[r, g, b, a]: [f32; 4]| [decode(r), decode(g), decode(b), a];
        // Float files are read in place; others through one 8/16-bit to float conversion
        // per pixel, never a whole-image float copy.
        match &decoded {
            DynamicImage::ImageRgba32F(buf) => buf
                .pixels()
                .enumerate()
                .for_each(|(i, p)| put(i, linear(p.0))),
            DynamicImage::ImageRgb32F(buf) => buf
                .pixels()
                .enumerate()
                .for_each(|(i, p)| put(i, linear([p.0[0], p.0[1], p.0[2], 1.0]))),
            DynamicImage::ImageRgba8(buf) => through_table(buf, &table(256), &mut put),
            DynamicImage::ImageRgb8(buf) => through_table(buf, &table(256), &mut put),
            DynamicImage::ImageLuma8(buf) => through_table(buf, &table(256), &mut put),
            DynamicImage::ImageLuma16(buf) => through_table(buf, &table(65536), &mut put),
            DynamicImage::ImageRgb16(buf) => through_table(buf, &table(65536), &mut put),
            DynamicImage::ImageRgba16(buf) => through_table(buf, &table(65536), &mut put),
            other => other
                .to_rgba32f()
                .pixels()
                .enumerate()
                .for_each(|(i, p)| put(i, linear(p.0))),
        }
    }
    drop(decoded);
    apply_non_finite_policy(&mut out, options.non_finite)?;
    Ok(out)
}

/// Hands each pixel of an 8- or 16-bit grey, RGB or RGBA image to `put` as linear RGBA:
/// colour samples through `table` (the decoded value of every sample value), alpha over the
/// largest sample value, as stored.
fn through_table<P>(
    image: &image::ImageBuffer<P, Vec<P::Subpixel>>,
    table: &[f32],
    put: &mut impl FnMut(usize, [f32; 4]),
) where
    P: image::Pixel,
    P::Subpixel: Into<usize>,
{
    let largest = (table.len() - 1) as f32;
    for (i, p) in image.pixels().enumerate() {
        let sample = |c: usize| p.channels()[c].into();
        let colour = match P::CHANNEL_COUNT {
            1 => {
                let v = table[sample(0)];
                [v, v, v, 1.0]
            }
            3 => [table[sample(0)], table[sample(1)], table[sample(2)], 1.0],
            _ => [
                table[sample(0)],
                table[sample(1)],
                table[sample(2)],
                sample(3) as f32 / largest,
            ],
        };
        put(i, colour);
    }
}

/// A one-channel float file for a port of `channels` channels: the value itself for scalars
/// and masks, grey for colour; vector fields need two channels of data.
fn grey_image(
    width: u32,
    height: u32,
    values: Vec<f32>,
    channels: usize,
    options: &LoadOptions,
) -> Result<ImageData, String> {
    let mut out = match channels {
        1 => ImageData {
            width,
            height,
            channels,
            pixels: values,
        },
        4 => ImageData::from_fn(width, height, 4, |x, y| {
            let v = values[(y as usize) * width as usize + x as usize];
            [v, v, v, 1.0]
        }),
        _ => {
            return Err(
                "the file has one channel; a vector or warp field needs two (use an RGB EXR)"
                    .to_string(),
            );
        }
    };
    apply_non_finite_policy(&mut out, options.non_finite)?;
    Ok(out)
}

/// A file error's text without the path in front ([`ImageError`] names the path).
fn without_path(e: &warpgraph_files::FileError, path: &Path) -> String {
    let text = e.to_string();
    let prefix = format!("{}: ", path.display());
    text.strip_prefix(&prefix).unwrap_or(&text).to_string()
}

/// Refuses sizes beyond `options` before anything is allocated for them.
pub fn check_size(width: u32, height: u32, options: &LoadOptions) -> Result<(), String> {
    if width == 0 || height == 0 {
        return Err(format!("the image is {width}x{height}: it has no pixels"));
    }
    if width > options.max_side || height > options.max_side {
        return Err(format!(
            "the image is {width}x{height}; at most {} pixels a side are accepted (the adapter's texture limit)",
            options.max_side
        ));
    }
    if width as u64 * height as u64 > options.max_pixels {
        return Err(format!(
            "the image is {width}x{height}, {} pixels; at most {} are accepted",
            width as u64 * height as u64,
            options.max_pixels
        ));
    }
    Ok(())
}

/// Whether a JPEG stream ends with its end-of-image marker (FF D9), allowing the padding
/// some writers put after it. A stream cut short (a partial download, a full disk) lacks it.
fn jpeg_is_complete(bytes: &[u8]) -> bool {
    let end = bytes
        .iter()
        .rposition(|&b| b != 0 && b != 0xFF)
        .map_or(0, |i| i + 1);
    // The marker's D9 is the last byte that is neither padding nor fill.
    end >= 2 && bytes[end - 1] == 0xD9 && bytes[..end - 1].ends_with(&[0xFF])
}

/// A warning for an output holding NaN or infinite values, which finite inputs can produce
/// (values near the limits of 32-bit floats overflow in a node); `None` when all are finite.
pub fn non_finite_warning(image: &ImageData) -> Option<String> {
    let nan = image.pixels.iter().filter(|v| v.is_nan()).count();
    let inf = image.pixels.iter().filter(|v| v.is_infinite()).count();
    (nan + inf > 0).then(|| {
        format!(
            "{} of its {} values are not finite ({nan} NaN, {inf} infinite): values too large \
             for 32-bit floats overflowed in the graph",
            nan + inf,
            image.pixels.len()
        )
    })
}

/// Counts NaN and infinite values and applies `policy` to them.
pub fn apply_non_finite_policy(
    image: &mut ImageData,
    policy: NonFinitePolicy,
) -> Result<(), String> {
    let nan = image.pixels.iter().filter(|v| v.is_nan()).count();
    let inf = image.pixels.iter().filter(|v| v.is_infinite()).count();
    if nan + inf == 0 {
        return Ok(());
    }
    match policy {
        NonFinitePolicy::Error => Err(format!(
            "{nan} NaN and {inf} infinite values (pass --nonfinite zero or clamp to replace them)"
        )),
        NonFinitePolicy::Zero => {
            for v in image.pixels.iter_mut().filter(|v| !v.is_finite()) {
                *v = 0.0;
            }
            Ok(())
        }
        NonFinitePolicy::Clamp => {
            for v in image.pixels.iter_mut().filter(|v| !v.is_finite()) {
                *v = if v.is_nan() {
                    0.0
                } else {
                    v.clamp(f32::MIN, f32::MAX)
                };
            }
            Ok(())
        }
    }
}

/// Options for writing 8/16-bit files.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SaveOptions {
    /// Bits per channel of PNG and TIFF files, 8 or 16 (JPEG is always 8; EXR keeps the floats).
    pub bits: u8,
    /// Transfer curve for colour ports: sRGB for pictures, linear for data held in colour
    /// images (encoded normal maps).
    pub encoding: Encoding,
}

impl Default for SaveOptions {
    fn default() -> Self {
        SaveOptions {
            bits: 8,
            encoding: Encoding::Srgb,
        }
    }
}

fn format_for(path: &Path) -> Option<ImageFormat> {
    let ext = path.extension()?.to_str()?.to_ascii_lowercase();
    match ext.as_str() {
        "png" => Some(ImageFormat::Png),
        "jpg" | "jpeg" => Some(ImageFormat::Jpeg),
        "tif" | "tiff" => Some(ImageFormat::Tiff),
        "exr" => Some(ImageFormat::OpenExr),
        _ => None,
    }
}

/// Whether `path` names a file type [`save_image`] can write.
pub fn is_supported_output(path: &Path) -> bool {
    format_for(path).is_some()
}

/// Encodes `image` (holding a port of type `ty`) for `path`'s file type and writes it
/// atomically. EXR keeps the raw float values. 8/16-bit files hold colour in sRGB (or
/// linearly, by `options`), masks as linear grey, and other fields visualised
/// ([`crate::visualize::shown_pixel`]).
pub fn save_image(
    path: &Path,
    image: &ImageData,
    ty: PortType,
    options: SaveOptions,
) -> Result<(), ImageError> {
    let format = format_for(path).ok_or_else(|| ImageError::UnsupportedType {
        path: path.to_path_buf(),
    })?;
    let write_err = |message: String| ImageError::Write {
        path: path.to_path_buf(),
        message,
    };
    let mut bytes = Cursor::new(Vec::new());
    if format == ImageFormat::OpenExr {
        write_exr(image, &mut bytes).map_err(|e| write_err(e.to_string()))?;
    } else {
        display_image(image, ty, options, format)
            .write_to(&mut bytes, format)
            .map_err(|e| write_err(e.to_string()))?;
    }
    // A result replaces only its own name: a hard link planted where outputs go must not
    // carry the write to another file.
    warpgraph_files::write_atomic_with(path, bytes.get_ref(), warpgraph_files::HardLinks::Detach)
        .map_err(|e| write_err(without_path(&e, path)))
}

/// The raw values as an RGBA float EXR, encoded pixel by pixel from `image` (no float RGBA
/// copy of it first); single-channel data is repeated in R, G and B.
fn write_exr(image: &ImageData, out: &mut Cursor<Vec<u8>>) -> Result<(), exr::error::Error> {
    use exr::prelude::{Encoding, Image, LineOrder, SpecificChannels, Vec2, WritableImage};
    let size = (image.width as usize, image.height as usize);
    // The blocks in increasing order: compressed on several threads, written in the same
    // order every time, so that the same values make the same file (in the order they are
    // finished, two runs' files differed).
    let encoding = Encoding {
        line_order: LineOrder::Increasing,
        ..Encoding::FAST_LOSSLESS
    };
    Image::from_encoded_channels(
        size,
        encoding,
        SpecificChannels::rgba(|Vec2(x, y): Vec2<usize>| {
            let v = image.get(x as u32, y as u32);
            match image.channels {
                1 => (v[0], v[0], v[0], 1.0),
                2 => (v[0], v[1], 0.0, 1.0),
                _ => (v[0], v[1], v[2], v[3]),
            }
        }),
    )
    .write()
    .to_buffered(out)
}

/// The 8-bit RGB bytes (row-major, no padding) an 8-bit file of `image` would hold: what a
/// video encoder is fed.
pub fn display_rgb8(image: &ImageData, ty: PortType, encoding: Encoding) -> Vec<u8> {
    let options = SaveOptions { bits: 8, encoding };
    // JPEG's form: no alpha channel.
    display_image(image, ty, options, ImageFormat::Jpeg)
        .into_rgb8()
        .into_raw()
}

/// Display values in [0, 1] per channel for an 8/16-bit file.
fn display_image(
    image: &ImageData,
    ty: PortType,
    options: SaveOptions,
    format: ImageFormat,
) -> DynamicImage {
    let width = image.width;
    let height = image.height;
    let bits = options.bits;
    // Shown pixel by pixel as it is encoded: no float picture of the whole output.
    let shown = crate::visualize::shown_pixel(image, ty);
    let channels = match ty {
        PortType::Color | PortType::Mask | PortType::Any => image.channels,
        _ => 4,
    };
    let encode = |c: f32| match options.encoding {
        Encoding::Srgb => linear_to_srgb(c),
        Encoding::Linear => c.clamp(0.0, 1.0),
    };
    let pixel = |x: u32, y: u32| -> [f32; 4] {
        let v = shown(x, y);
        match channels {
            1 => {
                // Masks are data: stored linearly, so that reading them back gives the values.
                let g = v[0].clamp(0.0, 1.0);
                [g, g, g, 1.0]
            }
            2 => [v[0].clamp(0.0, 1.0), v[1].clamp(0.0, 1.0), 0.0, 1.0],
            _ => [
                encode(v[0]),
                encode(v[1]),
                encode(v[2]),
                v[3].clamp(0.0, 1.0),
            ],
        }
    };
    // JPEG has no alpha channel.
    let keep_alpha = format != ImageFormat::Jpeg && channels == 4;
    fn buffer<P: image::Pixel>(
        width: u32,
        height: u32,
        raw: Vec<P::Subpixel>,
    ) -> image::ImageBuffer<P, Vec<P::Subpixel>> {
        image::ImageBuffer::from_raw(width, height, raw).expect("sized to fit")
    }
    if bits == 16 && format != ImageFormat::Jpeg {
        let q = |c: f32| (c * 65535.0).round() as u16;
        if keep_alpha {
            DynamicImage::ImageRgba16(buffer(
                width,
                height,
                fill_rows(width, height, |x, y| pixel(x, y).map(q)),
            ))
        } else {
            DynamicImage::ImageRgb16(buffer(
                width,
                height,
                fill_rows(width, height, |x, y| {
                    let p = pixel(x, y);
                    [q(p[0]), q(p[1]), q(p[2])]
                }),
            ))
        }
    } else {
        let q = |c: f32| (c * 255.0).round() as u8;
        if keep_alpha {
            DynamicImage::ImageRgba8(buffer(
                width,
                height,
                fill_rows(width, height, |x, y| pixel(x, y).map(q)),
            ))
        } else {
            DynamicImage::ImageRgb8(buffer(
                width,
                height,
                fill_rows(width, height, |x, y| {
                    let p = pixel(x, y);
                    [q(p[0]), q(p[1]), q(p[2])]
                }),
            ))
        }
    }
}

/// The `width` x `height` pixels `pixel` gives, row by row, `N` channels each, computed in
/// bands of rows on the machine's cores: showing and sRGB-encoding a 1600x1200 output took
/// 100 to 260 ms on one core, most of the time `run` spent writing its files.
fn fill_rows<T, const N: usize>(
    width: u32,
    height: u32,
    pixel: impl Fn(u32, u32) -> [T; N] + Sync,
) -> Vec<T>
where
    T: Copy + Default + Send,
{
    let row = width as usize * N;
    let mut out = vec![T::default(); row * height as usize];
    if out.is_empty() {
        return out;
    }
    let threads = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .clamp(1, 8)
        .min(height as usize);
    let band_rows = (height as usize).div_ceil(threads);
    std::thread::scope(|scope| {
        for (band, texels) in out.chunks_mut(band_rows * row).enumerate() {
            let pixel = &pixel;
            scope.spawn(move || {
                for (r, line) in texels.chunks_mut(row).enumerate() {
                    let y = (band * band_rows + r) as u32;
                    for (x, texel) in line.chunks_mut(N).enumerate() {
                        texel.copy_from_slice(&pixel(x as u32, y));
                    }
                }
            });
        }
    });
    out
}

#[cfg(test)]
mod tests {
    use super::{
        Encoding, ImageData, LoadOptions, fill_rows, port_image, srgb_to_linear, write_exr,
    };
    use image::DynamicImage;

    /// The same values make the same EXR bytes: its blocks (64x64 tiles, compressed on
    /// several threads) are written in one order.
    #[test]
    fn an_exr_of_the_same_values_is_the_same_file() {
        let image = ImageData::from_fn(300, 200, 4, |x, y| {
            [(x * y) as f32 * 1e-3, x as f32, y as f32, 0.5]
        });
        let write = || {
            let mut bytes = std::io::Cursor::new(Vec::new());
            write_exr(&image, &mut bytes).unwrap();
            bytes.into_inner()
        };
        let first = write();
        for _ in 0..4 {
            assert!(write() == first, "two writes of the same image differ");
        }
    }

    /// Every 8-bit value, and 16-bit values across the range, decode to the curve applied to
    /// the sample itself (through the tables), alpha as stored.
    #[test]
    fn integer_samples_decode_to_the_transfer_curve_of_each_sample() {
        let eight = image::RgbaImage::from_fn(256, 1, |x, _| {
            image::Rgba([x as u8, 255 - x as u8, 7, x as u8])
        });
        let decoded = port_image(
            DynamicImage::ImageRgba8(eight),
            4,
            Encoding::Srgb,
            &LoadOptions::default(),
        )
        .unwrap();
        for x in 0..256usize {
            let px = &decoded.pixels[x * 4..x * 4 + 4];
            let curve = |v: usize| srgb_to_linear(v as f32 / 255.0);
            assert_eq!(
                px,
                [curve(x), curve(255 - x), curve(7), x as f32 / 255.0],
                "8-bit {x}"
            );
        }
        let values = [0u16, 1, 2, 255, 1000, 32767, 32768, 65534, 65535];
        let sixteen =
            image::ImageBuffer::<image::Rgba<u16>, _>::from_fn(values.len() as u32, 1, |x, _| {
                let v = values[x as usize];
                image::Rgba([v, v, v, v])
            });
        let linear = port_image(
            DynamicImage::ImageRgba16(sixteen.clone()),
            4,
            Encoding::Linear,
            &LoadOptions::default(),
        )
        .unwrap();
        let srgb = port_image(
            DynamicImage::ImageRgba16(sixteen),
            4,
            Encoding::Srgb,
            &LoadOptions::default(),
        )
        .unwrap();
        for (x, v) in values.iter().enumerate() {
            let c = *v as f32 / 65535.0;
            assert_eq!(
                linear.pixels[x * 4..x * 4 + 4],
                [c, c, c, c],
                "16-bit linear {v}"
            );
            let s = srgb_to_linear(c);
            assert_eq!(
                srgb.pixels[x * 4..x * 4 + 4],
                [s, s, s, c],
                "16-bit sRGB {v}"
            );
        }
    }

    /// Row by row, each pixel where it belongs, whatever the bands: sizes that do not split
    /// evenly, a single row, a single pixel.
    #[test]
    fn rows_filled_in_bands_are_the_rows_filled_in_order() {
        for (width, height) in [(1, 1), (7, 5), (3, 17), (16, 1), (1, 9)] {
            let filled = fill_rows(width, height, |x, y| [x as u16, y as u16, 7]);
            let expected: Vec<u16> = (0..height)
                .flat_map(|y| (0..width).flat_map(move |x| [x as u16, y as u16, 7]))
                .collect();
            assert_eq!(filled, expected, "{width}x{height}");
        }
    }
}
