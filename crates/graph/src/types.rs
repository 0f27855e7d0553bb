//! Port types: what a texture between two nodes holds, and how it is stored on the GPU.

use std::fmt;

use serde::{Deserialize, Serialize};

/// What a port carries. Two ports connect only when their types are equal, so a tensor can
/// never be fed where a colour image is expected even though both are stored as RGBA floats.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum PortType {
    /// Linear-light RGBA colour image.
    Color,
    /// One float per pixel (a scale map, an eigenvalue, a luminance).
    Scalar,
    /// A 2-D vector per pixel (a gradient, a guiding flow).
    Vector,
    /// A symmetric 2x2 tensor per pixel, stored as (xx, xy, yy, 0).
    Tensor,
    /// A displacement per pixel, in pixels of the texture it is defined on.
    Warp,
    /// A weight in [0, 1] per pixel.
    Mask,
    /// Accepts any type. Only host nodes (image output) may declare it, on inputs.
    Any,
}

/// Texel formats a port type maps to. Mirrors the wgpu formats without depending on wgpu.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum StorageFormat {
    /// Four-byte floats, one channel.
    R32Float,
    /// Four-byte floats, two channels.
    Rg32Float,
    /// Four-byte floats, four channels.
    Rgba32Float,
}

impl StorageFormat {
    /// Narrowest first.
    pub const ALL: [StorageFormat; 3] = [
        StorageFormat::R32Float,
        StorageFormat::Rg32Float,
        StorageFormat::Rgba32Float,
    ];

    /// Channels per texel.
    pub fn channels(self) -> usize {
        match self {
            StorageFormat::R32Float => 1,
            StorageFormat::Rg32Float => 2,
            StorageFormat::Rgba32Float => 4,
        }
    }

    /// The spelling WGSL uses in `texture_storage_2d<FORMAT, write>`.
    pub fn wgsl_name(self) -> &'static str {
        match self {
            StorageFormat::R32Float => "r32float",
            StorageFormat::Rg32Float => "rg32float",
            StorageFormat::Rgba32Float => "rgba32float",
        }
    }
}

impl PortType {
    /// Every port type, in declaration order.
    pub const ALL: [PortType; 7] = [
        PortType::Color,
        PortType::Scalar,
        PortType::Vector,
        PortType::Tensor,
        PortType::Warp,
        PortType::Mask,
        PortType::Any,
    ];

    /// The storage format of a texture holding this type; `None` for `Any`.
    pub fn storage_format(self) -> Option<StorageFormat> {
        match self {
            PortType::Color | PortType::Tensor => Some(StorageFormat::Rgba32Float),
            PortType::Vector | PortType::Warp => Some(StorageFormat::Rg32Float),
            PortType::Scalar | PortType::Mask => Some(StorageFormat::R32Float),
            PortType::Any => None,
        }
    }

    /// Whether a value of type `self` may be fed into an input of type `input`.
    pub fn connects_to(self, input: PortType) -> bool {
        input == PortType::Any || self == input
    }

    /// The type in a few words, for messages and node help.
    pub fn describe(self) -> &'static str {
        match self {
            PortType::Color => "linear RGBA colour image",
            PortType::Scalar => "scalar field",
            PortType::Vector => "2-D vector field",
            PortType::Tensor => "symmetric 2x2 tensor field (xx, xy, yy)",
            PortType::Warp => "displacement field in pixels",
            PortType::Mask => "grey mask in [0, 1]",
            PortType::Any => "any type",
        }
    }
}

impl fmt::Display for PortType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(self, f)
    }
}
