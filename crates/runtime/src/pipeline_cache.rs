//! Compiled pipelines kept between runs: wgpu's `PipelineCache` (Vulkan drivers fill it),
//! stored in the platform's cache folder (`~/.cache/warpgraph/pipelines/` on Linux) under a
//! name that identifies the adapter, so that a second run of a graph compiles nothing from
//! scratch. Where the adapter has no pipeline cache (OpenGL, Metal, DX12 drivers keep their
//! own), nothing is stored.
//!
//! The file is this program's: a header, a blake3 hash of the rest, the keys of the
//! pipelines it holds (so a run can say which pipelines came from it), then wgpu's data.
//! Its bytes go to the driver, which trusts them: a file whose hash does not match (cut
//! short, corrupted, or not written by us), one that another user owns (planted in a shared
//! cache folder), or one the driver refuses, is ignored and replaced.

use std::collections::BTreeSet;
use std::path::PathBuf;

use crate::gpu::GpuContext;

const MAGIC: &[u8; 8] = b"WGPCACH2";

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
            .filter(|p| p.is_file() && owned_by_this_user(p))
            .and_then(|p| warpgraph_files::read_bytes(p, warpgraph_files::FileRole::Cache).ok())
            .and_then(|bytes| parse(&bytes));
        let (loaded, data) = stored.unwrap_or_default();
        // SAFETY: the data is what `PipelineCache::get_data` gave a previous run of this
        // program for an adapter of the same key: the file is this user's, starts with our
        // header and matches its hash, which only `save` writes; wgpu checks the driver's
        // own header too, and with `fallback` an unusable one gives an empty cache.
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
        let bytes = encode(&keys, &data);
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

/// Whether the file at `path` belongs to the user running this program (always, where
/// files have no owner).
fn owned_by_this_user(path: &std::path::Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        // SAFETY: geteuid has no preconditions and cannot fail.
        let me = unsafe { libc::geteuid() };
        let owned = std::fs::metadata(path).is_ok_and(|m| m.uid() == me);
        if !owned {
            tracing::warn!(path = %path.display(), "pipeline cache ignored: another user owns it");
        }
        owned
    }
    #[cfg(not(unix))]
    {
        let _ = path;
        true
    }
}

/// A cache file's bytes: the header, the hash of what follows, the keys, the data.
fn encode(keys: &BTreeSet<u64>, data: &[u8]) -> Vec<u8> {
    let mut body = Vec::with_capacity(data.len() + 8 + 8 * keys.len());
    body.extend_from_slice(&(keys.len() as u64).to_le_bytes());
    for key in keys {
        body.extend_from_slice(&key.to_le_bytes());
    }
    body.extend_from_slice(data);
    let mut bytes = Vec::with_capacity(body.len() + 40);
    bytes.extend_from_slice(MAGIC);
    bytes.extend_from_slice(blake3::hash(&body).as_bytes());
    bytes.extend_from_slice(&body);
    bytes
}

/// The keys and wgpu's data of a cache file; `None` when it is not one of ours, whole.
fn parse(bytes: &[u8]) -> Option<(BTreeSet<u64>, Vec<u8>)> {
    let rest = bytes.strip_prefix(MAGIC.as_slice())?;
    let (hash, rest) = rest.split_at_checked(32)?;
    if blake3::hash(rest).as_bytes() != hash {
        return None;
    }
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
    fn only_whole_files_with_the_header_and_a_matching_hash_parse() {
        let keys: BTreeSet<u64> = [7, 9].into();
        let bytes = encode(&keys, b"driver data");
        // Laid out as the module says: header, hash, count, keys, data.
        assert_eq!(&bytes[..8], MAGIC);
        assert_eq!(&bytes[8..40], blake3::hash(&bytes[40..]).as_bytes());
        assert_eq!(bytes[40..48], 2u64.to_le_bytes());
        let (read, data) = parse(&bytes).expect("ours");
        assert_eq!(read, keys);
        assert_eq!(data, b"driver data");
        assert!(parse(b"not a cache").is_none());
        // One byte of the driver's data changed, or the file cut short: refused. (The old
        // format was trusted on its header alone.)
        let mut flipped = bytes.clone();
        *flipped.last_mut().unwrap() ^= 1;
        assert!(parse(&flipped).is_none());
        assert!(parse(&bytes[..bytes.len() - 1]).is_none());
        // A count larger than the file, or one that overflows, is refused even when the
        // hash matches.
        let mut body = u64::MAX.to_le_bytes().to_vec();
        body.extend_from_slice(b"x");
        let mut lying = MAGIC.to_vec();
        lying.extend_from_slice(blake3::hash(&body).as_bytes());
        lying.extend_from_slice(&body);
        assert!(parse(&lying).is_none());
    }

    #[cfg(unix)]
    #[test]
    fn a_cache_file_of_another_user_is_not_read() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("cache.bin");
        std::fs::write(&path, encode(&BTreeSet::new(), b"x")).unwrap();
        assert!(owned_by_this_user(&path));
        // Handing a file to another user takes root; elsewhere the check is what a
        // non-owner file would meet, tried on a file root owns.
        // SAFETY: geteuid has no preconditions.
        if unsafe { libc::geteuid() } == 0 {
            std::os::unix::fs::chown(&path, Some(65534), Some(65534)).unwrap();
            assert!(!owned_by_this_user(&path));
        } else {
            assert!(!owned_by_this_user(std::path::Path::new("/etc/hostname")));
        }
    }
}
