//! Compiled pipelines kept between runs: wgpu's `PipelineCache` (Vulkan drivers fill it),
//! stored in the platform's cache folder (`~/.cache/warpgraph/pipelines/` on Linux) under a
//! name that identifies the adapter, so that a second run of a graph compiles nothing from
//! scratch. Where the adapter has no pipeline cache (OpenGL, Metal, DX12 drivers keep their
//! own), nothing is stored.
//!
//! The file is this program's: a header, the keys of the pipelines it holds (so a run can
//! say which pipelines came from it), then wgpu's data. A file that does not start with the
//! header, or that the driver refuses, is ignored and replaced.

use std::collections::BTreeSet;
use std::path::PathBuf;

use crate::gpu::GpuContext;

const MAGIC: &[u8; 8] = b"WGPCACH1";

/// The pipeline cache of one engine, with what it was loaded with.
pub struct PipelineStore {
    cache: Option<wgpu::PipelineCache>,
    path: Option<PathBuf>,
    /// Keys of the pipelines the file held when it was read.
    loaded: BTreeSet<u64>,
    /// The driver's data the file held then, in bytes.
    loaded_bytes: usize,
    /// Keys written to the file since.
    written: BTreeSet<u64>,
    /// Keys of the pipelines created since, with this cache.
    created: BTreeSet<u64>,
    /// Whether pipelines were created since the file was last written.
    dirty: bool,
}

/// How an engine's pipelines were made, for `--stats` and benchmarks.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PipelineCounts {
    /// Pipelines created by this engine.
    pub built: usize,
    /// Of those, the ones the cache file held when it was read.
    pub from_cache: usize,
    /// The driver's data the file held then, in bytes (some drivers, lavapipe among them,
    /// keep next to nothing, so the file gains them no time).
    pub cache_bytes: usize,
    /// Whether the adapter has a pipeline cache at all.
    pub cache_available: bool,
}

/// The folder pipeline caches are kept in: `$WARPGRAPH_CACHE_DIR` (set but empty: none, so
/// nothing is stored), else the platform's cache folder for warpgraph.
pub fn cache_folder() -> Option<PathBuf> {
    if let Some(dir) = std::env::var_os("WARPGRAPH_CACHE_DIR") {
        return (!dir.is_empty()).then(|| PathBuf::from(dir).join("pipelines"));
    }
    directories::ProjectDirs::from("", "", "warpgraph").map(|d| d.cache_dir().join("pipelines"))
}

impl PipelineStore {
    /// No cache: pipelines are compiled every time.
    pub fn none() -> PipelineStore {
        PipelineStore {
            cache: None,
            path: None,
            loaded: BTreeSet::new(),
            loaded_bytes: 0,
            written: BTreeSet::new(),
            created: BTreeSet::new(),
            dirty: false,
        }
    }

    /// The cache of `gpu`'s adapter, read from the cache folder when a file is there.
    pub fn open(gpu: &GpuContext) -> PipelineStore {
        if !gpu
            .device
            .features()
            .contains(wgpu::Features::PIPELINE_CACHE)
        {
            return PipelineStore::none();
        }
        let Some(key) = wgpu::util::pipeline_cache_key(&gpu.adapter.get_info()) else {
            return PipelineStore::none();
        };
        let path = cache_folder().map(|dir| dir.join(format!("{key}.bin")));
        let stored = path
            .as_deref()
            .filter(|p| p.is_file())
            .and_then(|p| warpgraph_files::read_bytes(p, warpgraph_files::FileRole::Cache).ok())
            .and_then(|bytes| parse(&bytes));
        let (loaded, data) = stored.unwrap_or_default();
        // SAFETY: the data is what `PipelineCache::get_data` gave a previous run of this
        // program for an adapter of the same key (the file starts with our header, which
        // only `save` writes); wgpu checks the driver's own header too, and with `fallback`
        // an unusable one gives an empty cache.
        let cache = unsafe {
            gpu.device
                .create_pipeline_cache(&wgpu::PipelineCacheDescriptor {
                    label: Some("warpgraph pipelines"),
                    data: (!data.is_empty()).then_some(data.as_slice()),
                    fallback: true,
                })
        };
        PipelineStore {
            cache: Some(cache),
            path,
            loaded_bytes: data.len(),
            written: loaded.clone(),
            loaded,
            created: BTreeSet::new(),
            dirty: false,
        }
    }

    /// The cache to create pipelines with, if the adapter has one.
    pub fn cache(&self) -> Option<&wgpu::PipelineCache> {
        self.cache.as_ref()
    }

    /// Notes that the pipeline `key` was created.
    pub fn created(&mut self, key: u64) {
        // Counted on every adapter; stored only where there is a cache.
        if self.created.insert(key) && self.cache.is_some() {
            self.dirty = true;
        }
    }

    /// Pipelines built and how many the cache file held.
    pub fn counts(&self) -> PipelineCounts {
        PipelineCounts {
            built: self.created.len(),
            from_cache: self.created.intersection(&self.loaded).count(),
            cache_bytes: self.loaded_bytes,
            cache_available: self.cache.is_some(),
        }
    }

    /// Writes the cache (atomically) when pipelines were created since it was read or last
    /// written. A failure costs only the next run's start-up: it is logged, not returned.
    pub fn save(&mut self) {
        if !self.dirty {
            return;
        }
        let (Some(cache), Some(path)) = (&self.cache, &self.path) else {
            return;
        };
        let Some(data) = cache.get_data() else {
            return;
        };
        self.dirty = false;
        let keys: BTreeSet<u64> = self.written.union(&self.created).copied().collect();
        let mut bytes = Vec::with_capacity(data.len() + 16 + 8 * keys.len());
        bytes.extend_from_slice(MAGIC);
        bytes.extend_from_slice(&(keys.len() as u64).to_le_bytes());
        for key in &keys {
            bytes.extend_from_slice(&key.to_le_bytes());
        }
        bytes.extend_from_slice(&data);
        let written = path
            .parent()
            .map_or(Ok(()), std::fs::create_dir_all)
            .map_err(|e| e.to_string())
            .and_then(|()| warpgraph_files::write_atomic(path, &bytes).map_err(|e| e.to_string()));
        match written {
            Ok(()) => {
                self.written = keys;
                tracing::debug!(path = %path.display(), bytes = bytes.len(), "pipeline cache written");
            }
            Err(error) => tracing::warn!(%error, "the pipeline cache could not be written"),
        }
    }
}

/// The keys and wgpu's data of a cache file; `None` when it is not one of ours.
fn parse(bytes: &[u8]) -> Option<(BTreeSet<u64>, Vec<u8>)> {
    let rest = bytes.strip_prefix(MAGIC.as_slice())?;
    let count = u64::from_le_bytes(rest.get(..8)?.try_into().ok()?) as usize;
    let keys_end = 8usize.checked_add(count.checked_mul(8)?)?;
    let keys = rest
        .get(8..keys_end)?
        .chunks_exact(8)
        .map(|k| u64::from_le_bytes(k.try_into().expect("8 bytes")))
        .collect();
    Some((keys, rest[keys_end..].to_vec()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_files_with_the_header_and_whole_keys_parse() {
        let mut bytes = MAGIC.to_vec();
        bytes.extend_from_slice(&2u64.to_le_bytes());
        bytes.extend_from_slice(&7u64.to_le_bytes());
        bytes.extend_from_slice(&9u64.to_le_bytes());
        bytes.extend_from_slice(b"driver data");
        let (keys, data) = parse(&bytes).expect("ours");
        assert_eq!(keys.into_iter().collect::<Vec<_>>(), [7, 9]);
        assert_eq!(data, b"driver data");
        assert!(parse(b"not a cache").is_none());
        // A count larger than the file, or one that overflows, is refused.
        let mut lying = MAGIC.to_vec();
        lying.extend_from_slice(&u64::MAX.to_le_bytes());
        assert!(parse(&lying).is_none());
    }
}
