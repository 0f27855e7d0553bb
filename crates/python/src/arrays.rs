//! NumPy arrays in and out: the samples of an `H x W` or `H x W x C` array of `uint8`,
//! `uint16`, `float32` (or `float64`, taken as `float32`), and port values back as `float32`
//! arrays of the port's channels.

use numpy::ndarray::{ArrayD, IxDyn};
use numpy::{IntoPyArray, PyArrayDyn, PyReadonlyArrayDyn, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::prelude::*;
use warpgraph_runtime::ImageData;
use warpgraph_runtime::image_io::{Encoding, Samples};

use crate::errors::usage;

/// An array's pixels, copied out of Python so that they can be converted without the GIL.
pub struct ArrayImage {
    pub width: u32,
    pub height: u32,
    pub channels: usize,
    pub samples: Samples,
}

impl ArrayImage {
    /// Whether its samples are floats (taken as linear unless the caller says otherwise).
    pub fn is_float(&self) -> bool {
        matches!(self.samples, Samples::F32(_))
    }

    /// A digest of its size and samples, to tell whether a later array is the same image.
    pub fn digest(&self, encoding: Option<Encoding>) -> blake3::Hash {
        let mut hasher = blake3::Hasher::new();
        hasher.update(&self.width.to_le_bytes());
        hasher.update(&self.height.to_le_bytes());
        hasher.update(&(self.channels as u64).to_le_bytes());
        hasher.update(format!("{encoding:?}").as_bytes());
        match &self.samples {
            Samples::U8(v) => hasher.update(b"u8").update(v),
            Samples::U16(v) => hasher
                .update(b"u16")
                .update(&v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>()),
            Samples::F32(v) => hasher
                .update(b"f32")
                .update(&v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>()),
        };
        hasher.finalize()
    }
}

/// The samples of `array`, or why it is not an image (`what` names it in the message).
pub fn from_numpy(array: &Bound<'_, PyAny>, what: &str) -> PyResult<ArrayImage> {
    let untyped = array.cast::<PyUntypedArray>().map_err(|_| {
        usage(format!(
            "{what}: expected a NumPy array (or a file path), not {}",
            array
                .get_type()
                .name()
                .map(|n| n.to_string())
                .unwrap_or_default()
        ))
    })?;
    let shape = untyped.shape().to_vec();
    let (height, width, channels) = match shape[..] {
        [h, w] => (h, w, 1),
        [h, w, c] if (1..=4).contains(&c) => (h, w, c),
        _ => {
            return Err(usage(format!(
                "{what}: an image array is H x W or H x W x C with C from 1 to 4, not {shape:?}"
            )));
        }
    };
    let too_big = |n: usize| {
        u32::try_from(n).map_err(|_| usage(format!("{what}: {n} pixels a side is too many")))
    };
    let (width, height) = (too_big(width)?, too_big(height)?);
    let dtype = untyped.dtype().to_string();
    let samples = if let Ok(a) = array.extract::<PyReadonlyArrayDyn<'_, u8>>() {
        Samples::U8(a.as_array().iter().copied().collect())
    } else if let Ok(a) = array.extract::<PyReadonlyArrayDyn<'_, u16>>() {
        Samples::U16(a.as_array().iter().copied().collect())
    } else if let Ok(a) = array.extract::<PyReadonlyArrayDyn<'_, f32>>() {
        Samples::F32(a.as_array().iter().copied().collect())
    } else if let Ok(a) = array.extract::<PyReadonlyArrayDyn<'_, f64>>() {
        Samples::F32(a.as_array().iter().map(|&v| v as f32).collect())
    } else {
        return Err(usage(format!(
            "{what}: arrays of {dtype} are not images; use uint8, uint16 or float32 in the \
             machine's byte order (`array.astype(np.float32)`)"
        )));
    };
    Ok(ArrayImage {
        width,
        height,
        channels,
        samples,
    })
}

/// A port's values as a `float32` array: `H x W` for one channel, `H x W x C` otherwise.
pub fn to_numpy<'py>(py: Python<'py>, image: ImageData) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
    let (h, w, c) = (image.height as usize, image.width as usize, image.channels);
    let shape = if c == 1 { vec![h, w] } else { vec![h, w, c] };
    let array = ArrayD::from_shape_vec(IxDyn(&shape), image.pixels)
        .map_err(|e| crate::errors::Error::new_err(e.to_string()))?;
    Ok(array.into_pyarray(py))
}

/// `H x W x 3` bytes as a `uint8` array.
pub fn rgb8_to_numpy<'py>(
    py: Python<'py>,
    width: u32,
    height: u32,
    rgb: Vec<u8>,
) -> PyResult<Bound<'py, PyArrayDyn<u8>>> {
    let shape = [height as usize, width as usize, 3];
    let array = ArrayD::from_shape_vec(IxDyn(&shape), rgb)
        .map_err(|e| crate::errors::Error::new_err(e.to_string()))?;
    Ok(array.into_pyarray(py))
}
