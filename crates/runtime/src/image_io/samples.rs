//! Images handed over in memory (a NumPy array, say) rather than as files, converted for a
//! port exactly as a file of the same values would be.

use image::{DynamicImage, ImageBuffer};
use warpgraph_graph::PortType;

use super::{
    Encoding, ImageData, LoadOptions, apply_non_finite_policy, check_size, port_image,
    srgb_to_linear,
};

/// Row-major samples, `channels` per pixel, of one of the sample types image files hold.
#[derive(Clone, Debug, PartialEq)]
pub enum Samples {
    /// 8-bit values, 255 for full intensity.
    U8(Vec<u8>),
    /// 16-bit values, 65535 for full intensity.
    U16(Vec<u16>),
    /// Float values, 1.0 for full intensity, unbounded.
    F32(Vec<f32>),
}

impl Samples {
    fn len(&self) -> usize {
        match self {
            Samples::U8(v) => v.len(),
            Samples::U16(v) => v.len(),
            Samples::F32(v) => v.len(),
        }
    }
}

/// An image of `width` x `height` pixels of `channels` samples each (1 grey, 2 grey and
/// alpha, 3 RGB, 4 RGBA) for a port of type `ty`. Integer samples go through the same
/// conversion as a PNG of those samples: `encoding` says whether they are sRGB-encoded
/// (alpha is always linear). Float samples are taken as linear unless `encoding` is sRGB;
/// one float channel for a scalar port, or two for a vector or warp port, are the values
/// themselves.
pub fn from_samples(
    width: u32,
    height: u32,
    channels: usize,
    samples: Samples,
    ty: PortType,
    encoding: Encoding,
    options: &LoadOptions,
) -> Result<ImageData, String> {
    check_size(width, height, options)?;
    if !(1..=4).contains(&channels) {
        return Err(format!(
            "{channels} channels: an image has 1 (grey), 2 (grey and alpha), 3 (RGB) or 4 (RGBA)"
        ));
    }
    let expected = width as usize * height as usize * channels;
    if samples.len() != expected {
        return Err(format!(
            "{width}x{height} pixels of {channels} channels need {expected} values, not {}",
            samples.len()
        ));
    }
    let port_channels = ty.storage_format().map_or(4, |f| f.channels());
    let decoded = match samples {
        Samples::U8(values) => integer_image!(width, height, channels, values),
        Samples::U16(values) => integer_image!(width, height, channels, values),
        Samples::F32(values) => {
            return float_samples(
                width,
                height,
                channels,
                values,
                port_channels,
                encoding,
                options,
            );
        }
    };
    port_image(decoded, port_channels, encoding, options)
}

/// Integer samples as the image a decoder would give for a file of them (the length was
/// checked against the size, so the buffer is whole).
macro_rules! integer_image {
    ($width:expr, $height:expr, $channels:expr, $values:expr) => {{
        let (width, height, values) = ($width, $height, $values);
        let whole = "the length was checked against the size";
        match $channels {
            1 => DynamicImage::from(
                ImageBuffer::<image::Luma<_>, _>::from_raw(width, height, values).expect(whole),
            ),
            2 => DynamicImage::from(
                ImageBuffer::<image::LumaA<_>, _>::from_raw(width, height, values).expect(whole),
            ),
            3 => DynamicImage::from(
                ImageBuffer::<image::Rgb<_>, _>::from_raw(width, height, values).expect(whole),
            ),
            _ => DynamicImage::from(
                ImageBuffer::<image::Rgba<_>, _>::from_raw(width, height, values).expect(whole),
            ),
        }
    }};
}
use integer_image;

/// Float samples for a port of `port_channels`.
fn float_samples(
    width: u32,
    height: u32,
    channels: usize,
    values: Vec<f32>,
    port_channels: usize,
    encoding: Encoding,
    options: &LoadOptions,
) -> Result<ImageData, String> {
    let decode = |c: f32| match encoding {
        Encoding::Srgb => srgb_to_linear(c),
        Encoding::Linear => c,
    };
    let mut out = match (channels, port_channels) {
        // The values themselves: a scalar field, or a field's two components.
        (1, 1) | (2, 2) => ImageData {
            width,
            height,
            channels,
            pixels: values.into_iter().map(decode).collect(),
        },
        (1, 2) => {
            return Err("the array has one channel; a vector or warp field needs two".to_string());
        }
        _ => {
            // Through RGBA, as a float file: grey repeated, alpha kept linear.
            let rgba: Vec<f32> = values
                .chunks_exact(channels)
                .flat_map(|p| {
                    let [r, g, b, a] = match *p {
                        [v] => [v, v, v, 1.0],
                        [v, a] => [v, v, v, a],
                        [r, g, b] => [r, g, b, 1.0],
                        [r, g, b, a, ..] => [r, g, b, a],
                        [] => [0.0; 4],
                    };
                    [decode(r), decode(g), decode(b), a]
                })
                .collect();
            let buffer = ImageBuffer::from_raw(width, height, rgba)
                .ok_or("the length was checked against the size")?;
            // Already linear: the port conversion takes float images as they are.
            return port_image(
                DynamicImage::ImageRgba32F(buffer),
                port_channels,
                Encoding::Linear,
                options,
            );
        }
    };
    apply_non_finite_policy(&mut out, options.non_finite)?;
    Ok(out)
}
