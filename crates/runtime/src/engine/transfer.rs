//! Moving pixels: images staged into node outputs in recording order, read-backs of
//! requested ports, and files written by image-output nodes.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use warpgraph_graph::{NodeKind, ParamValue, PortRef, PortType, StorageFormat};

use super::{Engine, EngineError, Report};
use crate::image_io::{self, Encoding, ImageData, SaveOptions};
use crate::library::resolve_params;
use crate::pool::{GpuTexture, TextureDesc};

/// An image to copy into a node's output, in recording order: the texture may have served
/// as an earlier node's temporary in the same submission, so a queue write (which runs
/// before the whole submission) would be overwritten.
pub(super) struct Upload {
    pub(super) texture: Arc<GpuTexture>,
    pub(super) staging: wgpu::Buffer,
    pub(super) padded_row: u32,
}

/// An output to read back once the evaluation's work is done.
pub(super) struct Readback {
    pub(super) port: PortRef,
    /// The port type's channels, which the stored format may exceed.
    pub(super) channels: usize,
    pub(super) texture: Arc<GpuTexture>,
}

/// The most a read-back buffer holds: an output larger than this comes back a band of rows
/// at a time, each band a submission and a wait (reading a 1600x1200 colour output back on
/// lavapipe took 48 ms in 8 bands, 46 ms in one copy).
const READBACK_BAND_BYTES: u64 = 4 << 20;

/// How an image-input node turns a file into pixels: its port type, the transfer curve its
/// `encoding` names and the engine's limits. It needs no GPU and is `Send`, so a caller can
/// decode the next image on a worker thread while the GPU works, and hand it over with
/// [`Engine::provide_image`].
#[derive(Clone, Debug)]
pub struct InputDecoder {
    node: String,
    ty: PortType,
    encoding: Encoding,
    options: image_io::LoadOptions,
}

impl InputDecoder {
    fn new(
        node: &str,
        kind: &NodeKind,
        params: &BTreeMap<String, ParamValue>,
        mut options: image_io::LoadOptions,
        max_side: u32,
    ) -> InputDecoder {
        let ty = kind.outputs.first().map_or(PortType::Color, |o| o.ty);
        let encoding = match params.get("encoding") {
            Some(ParamValue::Enum(e)) if e == "linear" => Encoding::Linear,
            Some(ParamValue::Enum(_)) => Encoding::Srgb,
            _ if ty == PortType::Color => Encoding::Srgb,
            _ => Encoding::Linear,
        };
        options.max_side = options.max_side.min(max_side);
        InputDecoder {
            node: node.to_string(),
            ty,
            encoding,
            options,
        }
    }

    /// The image-input node it decodes for.
    pub fn node(&self) -> &str {
        &self.node
    }

    /// Reads and decodes a file.
    pub fn load(&self, path: &Path) -> Result<ImageData, EngineError> {
        image_io::load_image_with(path, self.ty, self.encoding, &self.options).map_err(|error| {
            EngineError::Image {
                node: self.node.clone(),
                error,
            }
        })
    }

    /// Decodes a file's bytes, already read (`path` names it in messages).
    pub fn decode(&self, path: &Path, bytes: &[u8]) -> Result<ImageData, EngineError> {
        image_io::decode_image(path, bytes, self.ty, self.encoding, &self.options).map_err(
            |error| EngineError::Image {
                node: self.node.clone(),
                error,
            },
        )
    }

    /// A frame of 16-bit RGB values (from a video decoder).
    pub fn from_rgb16(
        &self,
        width: u32,
        height: u32,
        values: Vec<u16>,
    ) -> Result<ImageData, String> {
        image_io::from_rgb16(width, height, values, self.ty, self.encoding, &self.options)
    }

    /// An image handed over in memory ([`image_io::from_samples`]), its values encoded as
    /// `encoding` says, or as the node's `encoding` parameter says for `None`.
    pub fn from_samples(
        &self,
        width: u32,
        height: u32,
        channels: usize,
        samples: image_io::Samples,
        encoding: Option<Encoding>,
    ) -> Result<ImageData, EngineError> {
        image_io::from_samples(
            width,
            height,
            channels,
            samples,
            self.ty,
            encoding.unwrap_or(self.encoding),
            &self.options,
        )
        .map_err(|message| EngineError::Image {
            node: self.node.clone(),
            error: image_io::ImageError::Array { message },
        })
    }

    /// The type of the port the node feeds.
    pub fn port_type(&self) -> PortType {
        self.ty
    }
}

impl Engine {
    /// The decoder of a graph input (by its name) or of an image-input node (by id).
    pub fn input_decoder(&self, input: &str) -> Result<InputDecoder, EngineError> {
        let node_id = self
            .graph
            .inputs
            .iter()
            .find(|i| i.name == input)
            .map_or(input, |i| i.node.as_str());
        let node = self
            .graph
            .node(node_id)
            .ok_or_else(|| EngineError::UnknownInput(input.to_string()))?;
        let kind = self
            .library
            .kind(&node.kind)
            .filter(|k| k.host == Some(warpgraph_graph::HostKind::ImageInput))
            .ok_or_else(|| EngineError::UnknownInput(input.to_string()))?;
        let params = resolve_params(kind, node);
        Ok(InputDecoder::new(
            node_id,
            kind,
            &params,
            self.load_options,
            self.gpu.device.limits().max_texture_dimension_2d,
        ))
    }

    /// The size of each bound image input of the graph (groups expanded), decoding files not
    /// read yet (kept for the evaluation). Inputs that cannot be read are left out: the
    /// evaluation reports them.
    pub fn input_sizes(&mut self) -> Vec<(String, (u32, u32))> {
        let flat = self.flat().into_owned();
        let unbound = self.unbound_inputs();
        let mut sizes = Vec::new();
        for node in &flat.nodes {
            let Some(kind) = self.library.kind(&node.kind).cloned() else {
                continue;
            };
            if kind.host != Some(warpgraph_graph::HostKind::ImageInput)
                || unbound.contains(&node.id)
            {
                continue;
            }
            let params = resolve_params(&kind, node);
            if let Ok(image) = self.input_image(&node.id, &kind, &params) {
                sizes.push((node.id.clone(), (image.width, image.height)));
            }
        }
        sizes
    }

    /// The image an image-input node outputs: the one handed over, or its file, decoded
    /// once and kept.
    fn input_image(
        &mut self,
        id: &str,
        kind: &NodeKind,
        params: &BTreeMap<String, ParamValue>,
    ) -> Result<Arc<ImageData>, EngineError> {
        let slot = self.images.entry(id.to_string()).or_default();
        Ok(match &slot.provided {
            Some(image) => image.clone(),
            None => {
                let path_text = match params.get("path") {
                    Some(ParamValue::Path(p)) => p.clone(),
                    _ => String::new(),
                };
                let path = warpgraph_files::paths::resolve(&self.base_dir, Path::new(&path_text));
                match &slot.decoded {
                    Some((decoded_path, image, _)) if *decoded_path == path => image.clone(),
                    _ => {
                        let decoder = InputDecoder::new(
                            id,
                            kind,
                            params,
                            self.load_options,
                            self.gpu.device.limits().max_texture_dimension_2d,
                        );
                        // Stamped before reading: a change while it is read shows next time.
                        let stamp = super::file_stamp(&path);
                        let image = Arc::new(decoder.load(&path)?);
                        slot.decoded = Some((path, image.clone(), stamp));
                        image
                    }
                }
            }
        })
    }

    /// A proxy image-input node's image: `source` (the image of the node it copies) at the
    /// proxy's resolution, kept while the source stays the same. Displacements are in
    /// pixels, so they shrink with the image.
    fn proxy_image(&mut self, id: &str, source: Arc<ImageData>, ty: PortType) -> Arc<ImageData> {
        if let Some((from, reduced)) = self.proxy_images.get(id)
            && Arc::ptr_eq(from, &source)
        {
            return reduced.clone();
        }
        let factor = self.proxy.unwrap_or(1.0);
        let mut reduced = source.reduced(factor);
        if ty == PortType::Warp {
            for v in &mut reduced.pixels {
                *v *= factor as f32;
            }
        }
        let reduced = Arc::new(reduced);
        self.proxy_images
            .insert(id.to_string(), (source, reduced.clone()));
        reduced
    }

    /// Decodes (if needed) an image-input node's image and stages it for its output; a
    /// proxy copy's is the image of the node it copies, reduced.
    pub(super) fn upload_image(
        &mut self,
        id: &str,
        kind: &NodeKind,
        params: &BTreeMap<String, ParamValue>,
    ) -> Result<Upload, EngineError> {
        let output = kind
            .outputs
            .first()
            .expect("image-input kinds have an output");
        let format = output
            .ty
            .storage_format()
            .expect("outputs have a concrete type");
        let image = match warpgraph_graph::proxy::full_id(id) {
            Some(full) => {
                let source = self.input_image(full, kind, params)?;
                self.proxy_image(id, source, output.ty)
            }
            None => self.input_image(id, kind, params)?,
        };
        let max = self.gpu.device.limits().max_texture_dimension_2d;
        if image.width > max || image.height > max || image.width == 0 || image.height == 0 {
            return Err(EngineError::Size {
                node: id.to_string(),
                texture: output.name.clone(),
                message: format!(
                    "the image is {}x{}; this adapter takes 1 to {max} pixels a side",
                    image.width, image.height
                ),
            });
        }
        let format = self.gpu.formats.stored(format);
        let desc = TextureDesc {
            width: image.width,
            height: image.height,
            format,
            levels: 1,
        };
        let texture = self.output_texture(id, &output.name, desc)?;
        // Decoded images already have the port's channel count; an image provided from memory
        // may not, and only then is it converted.
        let converted;
        let data: &[f32] = if image.channels == format.channels() {
            &image.pixels
        } else {
            converted = image.with_channels(format.channels()).pixels;
            &converted
        };
        let row = image.width * 4 * format.channels() as u32;
        let padded_row =
            row.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let staging = self.gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(&format!("upload {id}")),
            size: padded_row as u64 * image.height as u64,
            usage: wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: true,
        });
        let bytes = bytes_of(data);
        {
            let mut mapped = staging
                .slice(..)
                .get_mapped_range_mut()
                .map_err(|e| EngineError::Gpu(format!("cannot stage the image of `{id}`: {e}")))?;
            if padded_row == row {
                mapped.copy_from_slice(bytes);
            } else {
                // Row by row straight into the mapped buffer, padding left as it is.
                for y in 0..image.height as usize {
                    let (src, dst) = (y * row as usize, y * padded_row as usize);
                    mapped
                        .slice(dst..dst + row as usize)
                        .copy_from_slice(&bytes[src..src + row as usize]);
                }
            }
        }
        staging.unmap();
        if !self.open_to_edits() {
            // Nothing will upload it again (a re-run after an unexpected edit reads the file
            // again): its pixels need not stay on the CPU beside their texture.
            self.forget_decoded(id);
        }
        Ok(Upload {
            texture,
            staging,
            padded_row,
        })
    }

    /// What reading `port`'s `texture` back takes: the copies themselves are made by
    /// [`Engine::finish_readbacks`], once the evaluation's work is done.
    pub(super) fn readback_of(&self, port: &PortRef, texture: Arc<GpuTexture>) -> Readback {
        let channels = self
            .graph
            .node(&port.node)
            .and_then(|node| self.library.kind(&node.kind))
            .and_then(|kind| kind.output(&port.port))
            .and_then(|output| output.ty.storage_format())
            .map_or(texture.desc.format.channels(), StorageFormat::channels);
        Readback {
            channels,
            port: port.clone(),
            texture,
        }
    }

    /// Reads the textures back into `report.images`, a band of rows at a time through one
    /// buffer of at most [`READBACK_BAND_BYTES`] shared by all of them: the CPU holds each
    /// output once, as the port's values, rather than also as a mapped copy of the whole
    /// texture.
    pub(super) fn finish_readbacks(
        &self,
        readbacks: Vec<Readback>,
        report: &mut Report,
    ) -> Result<(), EngineError> {
        // A texture's copy rows (padded as copies need) and how many of them a band takes.
        let bands = |desc: &TextureDesc| {
            let row = desc.width * 4 * desc.format.channels() as u32;
            let padded_row = row.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
                * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
            let band_rows =
                (READBACK_BAND_BYTES / padded_row as u64).clamp(1, desc.height as u64) as u32;
            (padded_row, band_rows)
        };
        let Some(buffer_bytes) = readbacks
            .iter()
            .map(|rb| {
                let (padded_row, band_rows) = bands(&rb.texture.desc);
                padded_row as u64 * band_rows as u64
            })
            .max()
        else {
            return Ok(());
        };
        let buffer = self.gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("warpgraph read-back"),
            size: buffer_bytes,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        for rb in readbacks {
            let desc = rb.texture.desc;
            let stored = desc.format.channels();
            let channels = rb.channels.min(stored);
            let row = desc.width as usize * stored * 4;
            let (padded_row, band_rows) = bands(&desc);
            let mut pixels =
                Vec::with_capacity(desc.width as usize * desc.height as usize * channels);
            for first in (0..desc.height).step_by(band_rows as usize) {
                let rows = band_rows.min(desc.height - first);
                let mut encoder =
                    self.gpu
                        .device
                        .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                            label: Some("warpgraph read-back"),
                        });
                encoder.copy_texture_to_buffer(
                    wgpu::TexelCopyTextureInfo {
                        texture: &rb.texture.texture,
                        mip_level: 0,
                        origin: wgpu::Origin3d {
                            x: 0,
                            y: first,
                            z: 0,
                        },
                        aspect: wgpu::TextureAspect::All,
                    },
                    wgpu::TexelCopyBufferInfo {
                        buffer: &buffer,
                        layout: wgpu::TexelCopyBufferLayout {
                            offset: 0,
                            bytes_per_row: Some(padded_row),
                            rows_per_image: Some(rows),
                        },
                    },
                    wgpu::Extent3d {
                        width: desc.width,
                        height: rows,
                        depth_or_array_layers: 1,
                    },
                );
                let deadline = self.deadline_from_now();
                let reading = [rb.port.node.clone()];
                let submission = self.submit_watched(encoder.finish(), deadline, &reading);
                let band = buffer.slice(..padded_row as u64 * rows as u64);
                band.map_async(wgpu::MapMode::Read, |_| {});
                self.wait_for_gpu(Some(submission), deadline, &reading)?;
                {
                    let view = band.get_mapped_range().map_err(|e| {
                        EngineError::Gpu(format!("cannot map the read-back of {}: {e}", rb.port))
                    })?;
                    for y in 0..rows as usize {
                        let start = y * padded_row as usize;
                        // The texels' first `channels` values: a wider stored format's extra
                        // channels are not part of the port's value.
                        pixels.extend(
                            view[start..start + row]
                                .chunks_exact(4 * stored)
                                .flat_map(|texel| texel.chunks_exact(4).take(channels))
                                .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
                        );
                    }
                }
                buffer.unmap();
            }
            report.images.insert(
                rb.port,
                ImageData {
                    width: desc.width,
                    height: desc.height,
                    channels,
                    pixels,
                },
            );
        }
        Ok(())
    }

    /// The files the graph's image-output nodes write, resolved inside the output folder
    /// ([`Engine::set_output_folder`]) and checked: none may leave it (unless allowed), none
    /// may be an input, a protected file ([`Engine::protect`]) or another sink's file.
    /// Sinks with no path are left out.
    pub fn sinks(&self) -> Result<Vec<Sink>, EngineError> {
        let mut protected: Vec<PathBuf> = self.input_files();
        protected.extend(self.protected.iter().cloned());
        resolve_sinks(
            &self.graph,
            &self.library,
            self.output_folder.as_deref().unwrap_or(&self.base_dir),
            self.allow_outside_output_folder,
            &protected,
        )
    }

    /// Writes the files of the sinks that ran, as [`Engine::sinks`] resolved them before
    /// the evaluation.
    pub(super) fn write_sinks(
        &self,
        sinks: &[Sink],
        ran: &[(String, PortRef)],
        report: &mut Report,
    ) -> Result<(), EngineError> {
        for (node_id, port) in ran {
            let Some(sink) = sinks.iter().find(|s| &s.node == node_id) else {
                continue;
            };
            let image = report.images.get(port).expect("sink inputs are read back");
            let ty = self.port_type(port).unwrap_or(PortType::Color);
            image_io::save_image(&sink.path, image, ty, sink.options).map_err(|error| {
                EngineError::Image {
                    node: node_id.clone(),
                    error,
                }
            })?;
            report.written.push(sink.path.clone());
        }
        Ok(())
    }
}

/// The files a graph's image-output nodes write: their paths resolved inside
/// `output_folder` and checked (see [`Engine::sinks`]). Needs no GPU, so a command can check
/// every path before it starts one.
pub fn resolve_sinks(
    graph: &warpgraph_graph::Graph,
    library: &crate::NodeLibrary,
    output_folder: &Path,
    allow_outside: bool,
    protected: &[PathBuf],
) -> Result<Vec<Sink>, EngineError> {
    let mut sinks: Vec<Sink> = Vec::new();
    for node in &graph.nodes {
        let Some(kind) = library.kind(&node.kind) else {
            continue;
        };
        if kind.host != Some(warpgraph_graph::HostKind::ImageOutput) {
            continue;
        }
        let params = resolve_params(kind, node);
        let Some(ParamValue::Path(text)) = params.get("path") else {
            continue;
        };
        if text.is_empty() {
            continue;
        }
        let path = warpgraph_files::paths::confine(output_folder, Path::new(text), allow_outside)
            .map_err(|escape| EngineError::SinkOutside {
            node: node.id.clone(),
            escape,
        })?;
        if !image_io::is_supported_output(&path) {
            return Err(EngineError::Image {
                node: node.id.clone(),
                error: image_io::ImageError::UnsupportedType { path },
            });
        }
        if let Some(p) = protected
            .iter()
            .find(|p| warpgraph_files::paths::same_file(p, &path))
        {
            return Err(EngineError::WouldOverwriteInput {
                node: node.id.clone(),
                path: p.clone(),
            });
        }
        if let Some(other) = sinks
            .iter()
            .find(|s| warpgraph_files::paths::same_file(&s.path, &path))
        {
            return Err(EngineError::SameSinkFile {
                node: node.id.clone(),
                other: other.node.clone(),
                path,
            });
        }
        let bits = match params.get("bits") {
            Some(ParamValue::Enum(b)) if b == "16" => 16,
            _ => 8,
        };
        let encoding = match params.get("encoding") {
            Some(ParamValue::Enum(e)) if e == "linear" => Encoding::Linear,
            _ => Encoding::Srgb,
        };
        let port = graph
            .edges
            .iter()
            .find(|e| e.to.node == node.id)
            .map(|e| e.from.clone());
        sinks.push(Sink {
            node: node.id.clone(),
            port,
            path,
            options: SaveOptions { bits, encoding },
        });
    }
    Ok(sinks)
}

/// A file an image-output node writes.
#[derive(Clone, Debug, PartialEq)]
pub struct Sink {
    /// The image-output node's id.
    pub node: String,
    /// The port feeding it (none when its input is not connected).
    pub port: Option<PortRef>,
    /// Where the file goes: the node's `path` resolved inside the output folder.
    pub path: PathBuf,
    /// The bit depth and encoding the node's parameters choose.
    pub options: SaveOptions,
}

pub(super) fn record_upload(encoder: &mut wgpu::CommandEncoder, upload: &Upload) {
    let desc = upload.texture.desc;
    encoder.copy_buffer_to_texture(
        wgpu::TexelCopyBufferInfo {
            buffer: &upload.staging,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(upload.padded_row),
                rows_per_image: Some(desc.height),
            },
        },
        wgpu::TexelCopyTextureInfo {
            texture: &upload.texture.texture,
            mip_level: 0,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        },
        wgpu::Extent3d {
            width: desc.width,
            height: desc.height,
            depth_or_array_layers: 1,
        },
    );
}

pub(super) fn bytes_of(data: &[f32]) -> &[u8] {
    // SAFETY: f32 has no padding and any byte pattern is a valid u8; the slice covers the
    // same memory.
    unsafe { std::slice::from_raw_parts(data.as_ptr().cast::<u8>(), size_of_val(data)) }
}
