//! Pictures for a notebook: any port's values as the 8-bit sRGB image a PNG of it would
//! hold, displayed inline by Jupyter through `_repr_png_`.

use std::io::Cursor;

use pyo3::prelude::*;
use warpgraph_graph::PortType;
use warpgraph_runtime::ImageData;
use warpgraph_runtime::image_io::{self, Encoding, LoadOptions};

use crate::arrays;
use crate::errors::usage;
use crate::info::{parse_type, type_name};

/// The longest side a notebook is sent; `array` keeps the full size.
const DISPLAY_SIDE: u32 = 1024;

/// An image to look at: what `show` makes of a port's values. Jupyter displays it inline.
#[pyclass(module = "warpgraph", frozen)]
pub struct Picture {
    width: u32,
    height: u32,
    rgb: Vec<u8>,
    ty: PortType,
}

#[pymethods]
impl Picture {
    /// The picture's pixels: an `H x W x 3` `uint8` array, sRGB.
    #[getter]
    fn array<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, numpy::PyArrayDyn<u8>>> {
        arrays::rgb8_to_numpy(py, self.width, self.height, self.rgb.clone())
    }

    /// Width and height in pixels.
    #[getter]
    fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// PNG bytes of the picture, its longest side brought down to 1024 pixels: what
    /// Jupyter shows.
    fn _repr_png_(&self, py: Python<'_>) -> PyResult<Vec<u8>> {
        py.detach(|| {
            let image = image::RgbImage::from_raw(self.width, self.height, self.rgb.clone())
                .ok_or("the picture's bytes do not fill its size")?;
            let longest = self.width.max(self.height);
            let image = if longest > DISPLAY_SIDE {
                let scale = DISPLAY_SIDE as f64 / longest as f64;
                let w = ((self.width as f64 * scale).round() as u32).max(1);
                let h = ((self.height as f64 * scale).round() as u32).max(1);
                image::imageops::thumbnail(&image, w, h)
            } else {
                image
            };
            let mut png = Cursor::new(Vec::new());
            image
                .write_to(&mut png, image::ImageFormat::Png)
                .map_err(|e| e.to_string())?;
            Ok::<_, String>(png.into_inner())
        })
        .map_err(crate::errors::Error::new_err)
    }

    fn __repr__(&self) -> String {
        format!(
            "<Picture {}x{} of a {} port>",
            self.width,
            self.height,
            type_name(self.ty)
        )
    }
}

/// A picture of `array`, as `Graph.run` returns port values: colour as it is (sRGB-encoded
/// for display), masks as grey, scalars through a colour map, vector and warp fields as hue
/// (direction) and saturation (length), tensors as hue (orientation) and brightness.
/// `type` defaults by channels: 1 `scalar`, 2 `vector`, 3 or 4 `color`.
#[pyfunction]
#[pyo3(signature = (array, r#type = None))]
pub fn show(py: Python<'_>, array: &Bound<'_, PyAny>, r#type: Option<&str>) -> PyResult<Picture> {
    // A picture shows what it can: values that are not finite show as 0.
    let (image, ty) = port_values_with(
        array,
        r#type,
        "array",
        PortType::Scalar,
        image_io::NonFinitePolicy::Zero,
    )?;
    let rgb = py.detach(|| image_io::display_rgb8(&image, ty, Encoding::Srgb));
    Ok(Picture {
        width: image.width,
        height: image.height,
        rgb,
        ty,
    })
}

/// The values of a port of `type` (by default: 1 channel a mask, 2 a vector field, 3 or 4
/// colour) from an array as `Graph.run` returns them.
pub fn port_values(
    array: &Bound<'_, PyAny>,
    r#type: Option<&str>,
    what: &str,
) -> PyResult<(ImageData, PortType)> {
    port_values_with(
        array,
        r#type,
        what,
        PortType::Mask,
        image_io::NonFinitePolicy::Error,
    )
}

fn port_values_with(
    array: &Bound<'_, PyAny>,
    r#type: Option<&str>,
    what: &str,
    one_channel: PortType,
    non_finite: image_io::NonFinitePolicy,
) -> PyResult<(ImageData, PortType)> {
    let samples = arrays::from_numpy(array, what)?;
    if !samples.is_float() {
        return Err(usage(format!(
            "{what}: expected float32 values, as `Graph.run` returns them (integer pixels \
             are for inputs)"
        )));
    }
    let ty = match r#type {
        Some(text) => parse_type(text).map_err(usage)?,
        None => match samples.channels {
            1 => one_channel,
            2 => PortType::Vector,
            _ => PortType::Color,
        },
    };
    let options = LoadOptions {
        non_finite,
        ..LoadOptions::default()
    };
    let image = image_io::from_samples(
        samples.width,
        samples.height,
        samples.channels,
        samples.samples,
        ty,
        Encoding::Linear,
        &options,
    )
    .map_err(|e| usage(format!("{what}: {e}")))?;
    Ok((image, ty))
}
