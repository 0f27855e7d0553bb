//! One-channel float files, which the `image` crate does not read: EXR files without R, G
//! and B channels (a `Y` or `Z` channel, say) and 32-bit float grey TIFF files. They hold
//! data maps (heights, masks, per-pixel parameters) and are read straight into a scalar.

use std::io::Cursor;

use exr::prelude::traits::*;
use image::ImageFormat;

use super::{LoadOptions, check_size};

/// A decoded one-channel file: width, height, values.
pub(super) type Grey = (u32, u32, Vec<f32>);

/// `Ok(None)` when the file is not one of these (the `image` crate reads it then).
pub(super) fn decode(
    bytes: &[u8],
    format: ImageFormat,
    options: &LoadOptions,
) -> Result<Option<Grey>, String> {
    match format {
        ImageFormat::OpenExr => exr_single_channel(bytes, options),
        ImageFormat::Tiff => tiff_float_grey(bytes, options),
        _ => Ok(None),
    }
}

fn exr_single_channel(bytes: &[u8], options: &LoadOptions) -> Result<Option<Grey>, String> {
    let meta = exr::meta::MetaData::read_from_buffered(Cursor::new(bytes), false)
        .map_err(|e| e.to_string())?;
    let Some(header) = meta.headers.first() else {
        return Err("the EXR file has no layer".into());
    };
    let names: Vec<String> = header
        .channels
        .list
        .iter()
        .map(|c| c.name.to_string())
        .collect();
    if ["R", "G", "B"].iter().any(|c| names.iter().any(|n| n == c)) {
        return Ok(None);
    }
    let size = header.layer_size;
    check_size(size.0 as u32, size.1 as u32, options)?;
    if size.0 > u32::MAX as usize || size.1 > u32::MAX as usize {
        return Err("the EXR layer is too large".into());
    }
    // The channel read: luminance `Y` if there is one, else the first (alphabetically, as
    // EXR stores them).
    let wanted = names.iter().position(|n| n == "Y").unwrap_or(0);
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_buffered(Cursor::new(bytes))
        .map_err(|e| e.to_string())?;
    let layer = image.layer_data;
    let channel = layer
        .channel_data
        .list
        .get(wanted)
        .ok_or("the EXR file has no channel")?;
    let values: Vec<f32> = channel.sample_data.values_as_f32().collect();
    let (w, h) = (layer.size.0 as u32, layer.size.1 as u32);
    if values.len() != w as usize * h as usize {
        return Err("the EXR channel does not cover its layer".into());
    }
    Ok(Some((w, h, values)))
}

fn tiff_float_grey(bytes: &[u8], options: &LoadOptions) -> Result<Option<Grey>, String> {
    let mut decoder = tiff::decoder::Decoder::new(Cursor::new(bytes)).map_err(|e| e.to_string())?;
    if decoder.colortype().map_err(|e| e.to_string())? != tiff::ColorType::Gray(32) {
        return Ok(None);
    }
    let (w, h) = decoder.dimensions().map_err(|e| e.to_string())?;
    check_size(w, h, options)?;
    let mut limits = tiff::decoder::Limits::default();
    limits.decoding_buffer_size = (w as usize * h as usize * 4).max(limits.decoding_buffer_size);
    let mut decoder = decoder.with_limits(limits);
    match decoder.read_image().map_err(|e| e.to_string())? {
        tiff::decoder::DecodingResult::F32(values) if values.len() == w as usize * h as usize => {
            Ok(Some((w, h, values)))
        }
        // 32-bit unsigned grey: not a float file; let the image crate say what it thinks.
        _ => Ok(None),
    }
}
