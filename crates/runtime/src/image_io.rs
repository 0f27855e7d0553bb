//! Image files in and out: decoding to linear float, encoding by port type and file type,
//! written atomically.

use std::io::Cursor;
use std::path::{Path, PathBuf};

use image::{DynamicImage, ImageFormat};
use warpgraph_graph::PortType;

/// Float pixels, row-major, `channels` values per pixel (1, 2 or 4).
#[derive(Clone, PartialEq)]
pub struct ImageData {
    pub width: u32,
    pub height: u32,
    pub channels: usize,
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

#[derive(Debug, thiserror::Error)]
pub enum ImageError {
    #[error("{}: cannot read the image: {message}", path.display())]
    Read { path: PathBuf, message: String },
    #[error("{}: cannot write the image: {message}", path.display())]
    Write { path: PathBuf, message: String },
    #[error("{}: unsupported file type (use .png, .jpg, .tif or .exr)", path.display())]
    UnsupportedType { path: PathBuf },
}

pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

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

/// Decodes an image file for a port of type `ty`. PNG, JPEG and TIFF at 8 or 16 bits are
/// decoded with `encoding` (alpha is always linear); EXR and other float files are taken as
/// linear. Colour ports get RGBA; scalar and mask ports the luminance; vector and warp ports
/// the first two channels.
pub fn load_image(path: &Path, ty: PortType, encoding: Encoding) -> Result<ImageData, ImageError> {
    let read_err = |message: String| ImageError::Read {
        path: path.to_path_buf(),
        message,
    };
    let decoded = image::ImageReader::open(path)
        .map_err(|e| read_err(e.to_string()))?
        .with_guessed_format()
        .map_err(|e| read_err(e.to_string()))?
        .decode()
        .map_err(|e| read_err(e.to_string()))?;
    let is_float = matches!(
        decoded,
        DynamicImage::ImageRgb32F(_) | DynamicImage::ImageRgba32F(_)
    );
    let rgba = decoded.to_rgba32f();
    let (width, height) = rgba.dimensions();
    let decode = |c: f32| {
        if !is_float && encoding == Encoding::Srgb {
            srgb_to_linear(c)
        } else {
            c
        }
    };
    let channels = ty.storage_format().map_or(4, |f| f.channels());
    let mut out = ImageData::new(width, height, channels);
    for (i, px) in rgba.pixels().enumerate() {
        let [r, g, b, a] = px.0;
        let rgb = [decode(r), decode(g), decode(b)];
        let o = i * channels;
        match channels {
            1 => out.pixels[o] = luminance(rgb),
            2 => out.pixels[o..o + 2].copy_from_slice(&[rgb[0], rgb[1]]),
            _ => out.pixels[o..o + 4].copy_from_slice(&[rgb[0], rgb[1], rgb[2], a]),
        }
    }
    Ok(out)
}

/// Options for writing 8/16-bit files.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SaveOptions {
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
/// ([`crate::visualize::visualize`]).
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
    let encoded = if format == ImageFormat::OpenExr {
        float_image(image)
    } else {
        display_image(image, ty, options, format)
    };
    let mut bytes = Cursor::new(Vec::new());
    encoded
        .write_to(&mut bytes, format)
        .map_err(|e| write_err(e.to_string()))?;
    warpgraph_graph::atomic_write(path, bytes.get_ref()).map_err(|e| write_err(e.to_string()))
}

/// Raw values in an RGBA float image; single-channel data is repeated in R, G and B.
fn float_image(image: &ImageData) -> DynamicImage {
    let mut buf = image::Rgba32FImage::new(image.width, image.height);
    for (x, y, px) in buf.enumerate_pixels_mut() {
        let v = image.get(x, y);
        px.0 = match image.channels {
            1 => [v[0], v[0], v[0], 1.0],
            2 => [v[0], v[1], 0.0, 1.0],
            _ => v,
        };
    }
    DynamicImage::ImageRgba32F(buf)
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
    let shown = crate::visualize::visualize(image, ty);
    let image = &shown;
    let encode = |c: f32| match options.encoding {
        Encoding::Srgb => linear_to_srgb(c),
        Encoding::Linear => c.clamp(0.0, 1.0),
    };
    let pixel = |x: u32, y: u32| -> [f32; 4] {
        let v = image.get(x, y);
        match image.channels {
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
    let keep_alpha = format != ImageFormat::Jpeg && image.channels == 4;
    if bits == 16 && format != ImageFormat::Jpeg {
        let q = |c: f32| (c * 65535.0).round() as u16;
        if keep_alpha {
            DynamicImage::ImageRgba16(image::ImageBuffer::from_fn(width, height, |x, y| {
                image::Rgba(pixel(x, y).map(q))
            }))
        } else {
            DynamicImage::ImageRgb16(image::ImageBuffer::from_fn(width, height, |x, y| {
                let p = pixel(x, y);
                image::Rgb([q(p[0]), q(p[1]), q(p[2])])
            }))
        }
    } else {
        let q = |c: f32| (c * 255.0).round() as u8;
        if keep_alpha {
            DynamicImage::ImageRgba8(image::ImageBuffer::from_fn(width, height, |x, y| {
                image::Rgba(pixel(x, y).map(q))
            }))
        } else {
            DynamicImage::ImageRgb8(image::ImageBuffer::from_fn(width, height, |x, y| {
                let p = pixel(x, y);
                image::Rgb([q(p[0]), q(p[1]), q(p[2])])
            }))
        }
    }
}
