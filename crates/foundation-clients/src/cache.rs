//! Content-addressed response cache, so a rerun costs no API call.
//!
//! Key = SHA-256 over the length-prefixed fields
//! `("hairgen-cache-v1", call kind, backend, model, params, prompt, input MIME, input bytes)`
//! ([`cache_key`]); [`BackendId::params`] carries every option that changes the answer. An entry is
//! two files under the cache dir, `<k[0..2]>/<k>.bin` (the response) and `<k>.json`
//! ([`CacheMeta`], which includes the response's SHA-256), each written to a temporary file in
//! the same directory and renamed into place (atomic on POSIX), the `.json` last, so a crash never
//! leaves a half entry that reads as valid. Entries whose bytes do not match their recorded hash
//! are treated as misses. Nothing secret is stored: the API key is not part of any field.
//!
//! Concurrent processes and threads may share one cache folder (the shards of a `hairgen
//! batch`): temporary names are unique, renames replace whole files, and when two writers store
//! different answers under one key, a reader that gets one writer's `.json` and the other's
//! `.bin` sees a hash mismatch, a miss. Such writers can also leave one's `.json` beside the
//! other's `.bin` for good: that entry reads as a miss until the next put (answers of one key
//! are normally the same bytes, and then every entry is whole).
//!
//! [`CachedEditor`] and [`CachedImageTo3d`] wrap any backend.

use std::io::Write;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::error::ClientError;
use crate::http::hex;
use crate::types::{
    BackendId, CacheStatus, EditOutcome, EditRequest, EditedImage, ImageEditor, ImageInput,
    ImageTo3d, MeshFormat, MeshOutput,
};
use crate::validate::{ImageChecks, expected_size, validate_image, validate_mesh};

/// Version tag hashed into every key; bump it when the entry layout changes.
pub const CACHE_KEY_VERSION: &str = "hairgen-cache-v1";

/// How the cache is used.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CacheMode {
    /// Serve hits; store misses (default).
    #[default]
    ReadWrite,
    /// Ignore existing entries, call the backend, overwrite (`--refresh-cache`).
    Refresh,
    /// Neither read nor write (`--no-cache`).
    Off,
}

/// Cache configuration.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
#[non_exhaustive]
pub struct CacheOptions {
    /// Directory holding the entries (created on first write). Default `.hairgen-cache`.
    pub dir: PathBuf,
    /// Mode (default [`CacheMode::ReadWrite`]).
    pub mode: CacheMode,
}

/// Default cache directory, relative to the working directory.
pub const DEFAULT_CACHE_DIR: &str = ".hairgen-cache";

impl Default for CacheOptions {
    fn default() -> Self {
        CacheOptions {
            dir: PathBuf::from(DEFAULT_CACHE_DIR),
            mode: CacheMode::ReadWrite,
        }
    }
}

impl CacheOptions {
    /// Sets [`Self::dir`].
    pub fn with_dir(mut self, dir: impl Into<PathBuf>) -> Self {
        self.dir = dir.into();
        self
    }
    /// Sets [`Self::mode`].
    pub fn with_mode(mut self, mode: CacheMode) -> Self {
        self.mode = mode;
        self
    }
}

/// Metadata stored next to a cached response.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct CacheMeta {
    /// Who produced it.
    pub backend: BackendId,
    /// `image/png`, ... for images; the mesh extension (`glb`, ...) for meshes.
    pub content: String,
    /// SHA-256 of the `.bin` file, hex.
    pub sha256: String,
    /// Size of the `.bin` file.
    ///
    /// # Units
    /// bytes.
    pub len: u64,
    /// Provider task id, if any.
    pub task_id: Option<String>,
}

/// The key of one call: hex SHA-256 (see the module docs).
pub fn cache_key(kind: &str, id: &BackendId, prompt: &str, mime: &str, input: &[u8]) -> String {
    let mut h = Sha256::new();
    for field in [
        CACHE_KEY_VERSION.as_bytes(),
        kind.as_bytes(),
        id.backend.as_bytes(),
        id.model.as_bytes(),
        id.params.as_bytes(),
        prompt.as_bytes(),
        mime.as_bytes(),
        input,
    ] {
        h.update((field.len() as u64).to_le_bytes());
        h.update(field);
    }
    hex(&h.finalize())
}

/// A content-addressed store of responses.
#[derive(Debug, Clone)]
pub struct Cache {
    opts: CacheOptions,
}

impl Cache {
    /// A cache with `opts` (nothing touches the disk until the first get/put).
    pub fn new(opts: CacheOptions) -> Self {
        Cache { opts }
    }

    /// The mode.
    pub fn mode(&self) -> CacheMode {
        self.opts.mode
    }

    /// Paths `(bin, json)` of entry `key`.
    pub fn entry_paths(&self, key: &str) -> (PathBuf, PathBuf) {
        let dir = self.opts.dir.join(&key[..2.min(key.len())]);
        (
            dir.join(format!("{key}.bin")),
            dir.join(format!("{key}.json")),
        )
    }

    /// The entry for `key`, when the mode reads and a consistent entry exists. A cache that
    /// cannot be read is a miss (logged as a warning), never an error: it must not block a run.
    pub fn get(&self, key: &str) -> Option<(Vec<u8>, CacheMeta)> {
        if self.opts.mode != CacheMode::ReadWrite {
            return None;
        }
        let (bin, json) = self.entry_paths(key);
        let read = |path: &Path| match std::fs::read(path) {
            Ok(b) => Some(b),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
            Err(e) => {
                tracing::warn!(path = %path.display(), error = %e, "cache unreadable, treating as a miss");
                None
            }
        };
        let meta: CacheMeta = match serde_json::from_slice(&read(&json)?) {
            Ok(m) => m,
            Err(e) => {
                tracing::warn!(path = %json.display(), error = %e, "ignoring unreadable cache entry");
                return None;
            }
        };
        let bytes = read(&bin)?;
        if hex(&Sha256::digest(&bytes)) != meta.sha256 {
            tracing::warn!(path = %bin.display(), "ignoring cache entry whose bytes do not match its hash");
            return None;
        }
        Some((bytes, meta))
    }

    /// Stores an entry (no-op when the mode is [`CacheMode::Off`]).
    ///
    /// # Errors
    /// [`ClientError::Io`] when the directory or files cannot be written.
    pub fn put(
        &self,
        key: &str,
        bytes: &[u8],
        backend: &BackendId,
        content: &str,
        task_id: Option<&str>,
    ) -> Result<(), ClientError> {
        if self.opts.mode == CacheMode::Off {
            return Ok(());
        }
        let (bin, json) = self.entry_paths(key);
        let meta = CacheMeta {
            backend: backend.clone(),
            content: content.to_owned(),
            sha256: hex(&Sha256::digest(bytes)),
            len: bytes.len() as u64,
            task_id: task_id.map(str::to_owned),
        };
        let meta_json =
            serde_json::to_vec_pretty(&meta).map_err(|e| ClientError::Internal(e.to_string()))?;
        write_atomic(&bin, bytes)?;
        write_atomic(&json, &meta_json)?;
        Ok(())
    }
}

/// Writes `bytes` to `path` through a temporary file in the same directory + rename.
///
/// # Errors
/// [`ClientError::Io`].
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ClientError> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    std::fs::create_dir_all(&dir).map_err(|e| ClientError::io("creating directory", &dir, e))?;
    let mut tmp = tempfile::NamedTempFile::new_in(&dir)
        .map_err(|e| ClientError::io("creating temporary file in", &dir, e))?;
    tmp.write_all(bytes)
        .and_then(|()| tmp.as_file().sync_all())
        .map_err(|e| ClientError::io("writing", tmp.path().to_path_buf(), e))?;
    tmp.persist(path)
        .map_err(|e| ClientError::io("renaming into", path, e.error))?;
    Ok(())
}

/// An [`ImageEditor`] that consults a [`Cache`] before calling `inner`.
///
/// Hits are re-validated against the request (size, blackness) before they are returned.
/// [`EditOutcome::NoEvidence`] is never cached. A failure to *write* the cache is logged as a
/// warning and the (paid-for) answer is still returned.
#[derive(Debug)]
pub struct CachedEditor<E> {
    inner: E,
    cache: Cache,
    checks: ImageChecks,
}

impl<E: ImageEditor> CachedEditor<E> {
    /// Wraps `inner`.
    pub fn new(inner: E, cache: Cache) -> Self {
        CachedEditor {
            inner,
            cache,
            checks: ImageChecks::default(),
        }
    }

    /// Sets the checks applied to cache hits.
    pub fn with_checks(mut self, checks: ImageChecks) -> Self {
        self.checks = checks;
        self
    }

    /// The wrapped backend.
    pub fn inner(&self) -> &E {
        &self.inner
    }
}

impl<E: ImageEditor> ImageEditor for CachedEditor<E> {
    fn id(&self) -> BackendId {
        self.inner.id()
    }

    fn edit_image(&self, request: &EditRequest<'_>) -> Result<EditOutcome, ClientError> {
        let id = self.inner.id();
        let key = cache_key(
            "edit",
            &id,
            request.prompt,
            request.image.mime,
            request.image.bytes,
        );
        if let Some((bytes, meta)) = self.cache.get(&key) {
            let expected = expected_size(request.size, request.image.bytes)?;
            let what = format!("cached {} answer {key}", id.backend);
            let (width, height) = validate_image(&bytes, expected, &self.checks, &what)?;
            tracing::info!(backend = %id.backend, key = %key, "cache hit");
            let mut info = crate::CallInfo::new(id);
            info.cache = CacheStatus::Hit;
            info.task_id = meta.task_id;
            return Ok(EditOutcome::Image(EditedImage {
                bytes,
                mime: meta.content,
                width,
                height,
                info,
            }));
        }
        let outcome = self.inner.edit_image(request)?;
        match outcome {
            EditOutcome::Image(mut img) => {
                let stored = self.cache.put(
                    &key,
                    &img.bytes,
                    &id,
                    &img.mime,
                    img.info.task_id.as_deref(),
                );
                if let Err(e) = stored {
                    // The answer was paid for: keep it, and only warn that it is not cached.
                    tracing::warn!(error = %e, "could not store the answer in the cache");
                }
                img.info.cache = cache_status(self.cache.mode());
                Ok(EditOutcome::Image(img))
            }
            none => Ok(none),
        }
    }
}

fn cache_status(mode: CacheMode) -> CacheStatus {
    match mode {
        CacheMode::Off => CacheStatus::NotUsed,
        _ => CacheStatus::Miss,
    }
}

/// An [`ImageTo3d`] that consults a [`Cache`] before calling `inner`. Hits are re-validated.
#[derive(Debug)]
pub struct CachedImageTo3d<M> {
    inner: M,
    cache: Cache,
}

impl<M: ImageTo3d> CachedImageTo3d<M> {
    /// Wraps `inner`.
    pub fn new(inner: M, cache: Cache) -> Self {
        CachedImageTo3d { inner, cache }
    }

    /// The wrapped backend.
    pub fn inner(&self) -> &M {
        &self.inner
    }
}

impl<M: ImageTo3d> ImageTo3d for CachedImageTo3d<M> {
    fn id(&self) -> BackendId {
        self.inner.id()
    }

    fn image_to_3d(&self, image: ImageInput<'_>) -> Result<MeshOutput, ClientError> {
        let id = self.inner.id();
        let key = cache_key("mesh", &id, "", image.mime, image.bytes);
        if let Some((bytes, meta)) = self.cache.get(&key)
            && let Some(format) = MeshFormat::from_extension(&meta.content)
        {
            validate_mesh(&bytes, format, &format!("cached {} mesh {key}", id.backend))?;
            tracing::info!(backend = %id.backend, key = %key, "cache hit");
            let mut info = crate::CallInfo::new(id);
            info.cache = CacheStatus::Hit;
            info.task_id = meta.task_id;
            return Ok(MeshOutput {
                bytes,
                format,
                info,
            });
        }
        let mut out = self.inner.image_to_3d(image)?;
        let stored = self.cache.put(
            &key,
            &out.bytes,
            &id,
            out.format.extension(),
            out.info.task_id.as_deref(),
        );
        if let Err(e) = stored {
            tracing::warn!(error = %e, "could not store the mesh in the cache");
        }
        out.info.cache = cache_status(self.cache.mode());
        Ok(out)
    }
}

impl<T: ImageEditor + ?Sized> ImageEditor for Box<T> {
    fn id(&self) -> BackendId {
        (**self).id()
    }
    fn edit_image(&self, request: &EditRequest<'_>) -> Result<EditOutcome, ClientError> {
        (**self).edit_image(request)
    }
}

impl<T: ImageTo3d + ?Sized> ImageTo3d for Box<T> {
    fn id(&self) -> BackendId {
        (**self).id()
    }
    fn image_to_3d(&self, image: ImageInput<'_>) -> Result<MeshOutput, ClientError> {
        (**self).image_to_3d(image)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Asserts that the folder of the entry file `bin` holds only entries (`.bin`, `.json`).
    fn assert_no_temporaries(bin: &std::path::Path) {
        let leftovers: Vec<_> = std::fs::read_dir(bin.parent().unwrap())
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .filter(|n| !n.ends_with(".bin") && !n.ends_with(".json"))
            .collect();
        assert!(leftovers.is_empty(), "{leftovers:?}");
    }

    fn id(model: &str) -> BackendId {
        BackendId {
            backend: "b".into(),
            model: model.into(),
            params: "{}".into(),
        }
    }

    #[test]
    fn key_depends_on_every_field() {
        let base = cache_key("edit", &id("m"), "p", "image/png", b"abc");
        assert_eq!(base.len(), 64);
        assert_eq!(base, cache_key("edit", &id("m"), "p", "image/png", b"abc"));
        let others = [
            cache_key("mesh", &id("m"), "p", "image/png", b"abc"),
            cache_key("edit", &id("m2"), "p", "image/png", b"abc"),
            cache_key("edit", &id("m"), "p2", "image/png", b"abc"),
            cache_key("edit", &id("m"), "p", "image/jpeg", b"abc"),
            cache_key("edit", &id("m"), "p", "image/png", b"abd"),
            // length prefixes: moving bytes between fields changes the key
            cache_key("edit", &id("m"), "pa", "image/png", b"bc"),
        ];
        for o in others {
            assert_ne!(o, base);
        }
    }

    #[test]
    fn put_get_roundtrip_and_corruption_is_a_miss() {
        let dir = tempfile::tempdir().unwrap();
        let cache = Cache::new(CacheOptions::default().with_dir(dir.path()));
        let key = cache_key("edit", &id("m"), "p", "image/png", b"x");
        assert!(cache.get(&key).is_none());
        cache
            .put(&key, b"hello", &id("m"), "image/png", Some("t1"))
            .unwrap();
        let (bytes, meta) = cache.get(&key).unwrap();
        assert_eq!(bytes, b"hello");
        assert_eq!(meta.task_id.as_deref(), Some("t1"));
        assert_eq!(meta.len, 5);
        let (bin, _) = cache.entry_paths(&key);
        std::fs::write(&bin, b"HELLO").unwrap();
        assert!(cache.get(&key).is_none(), "hash mismatch is a miss");
        // no temporary files left behind
        assert_no_temporaries(&bin);
    }

    #[test]
    fn modes() {
        let dir = tempfile::tempdir().unwrap();
        let off = Cache::new(
            CacheOptions::default()
                .with_dir(dir.path())
                .with_mode(CacheMode::Off),
        );
        off.put("abcd", b"x", &id("m"), "image/png", None).unwrap();
        assert_eq!(
            std::fs::read_dir(dir.path()).unwrap().count(),
            0,
            "Off writes nothing"
        );
        let refresh = Cache::new(
            CacheOptions::default()
                .with_dir(dir.path())
                .with_mode(CacheMode::Refresh),
        );
        refresh
            .put("abcd", b"x", &id("m"), "image/png", None)
            .unwrap();
        assert!(refresh.get("abcd").is_none(), "Refresh never reads");
        let rw = Cache::new(CacheOptions::default().with_dir(dir.path()));
        assert!(rw.get("abcd").is_some(), "Refresh wrote");
    }

    /// Writers of different answers for the same keys and readers, all at once: a reader gets
    /// a miss or a whole entry (bytes one writer wrote, matching the recorded hash), never a
    /// mix, and no temporary file is left.
    #[test]
    fn concurrent_puts_and_gets_never_read_a_torn_entry() {
        let dir = tempfile::tempdir().unwrap();
        let keys: Vec<String> = (0..3)
            .map(|k| cache_key("edit", &id("m"), &format!("p{k}"), "image/png", b"x"))
            .collect();
        // Large enough that a torn write would be visible.
        let payload = |writer: u8, round: usize| vec![writer.wrapping_add(round as u8); 64 * 1024];
        std::thread::scope(|s| {
            for w in 0..4u8 {
                let (dir, keys) = (dir.path(), &keys);
                s.spawn(move || {
                    let cache = Cache::new(CacheOptions::default().with_dir(dir));
                    for round in 0..40 {
                        let key = &keys[round % keys.len()];
                        cache
                            .put(key, &payload(w, round), &id("m"), "image/png", None)
                            .unwrap();
                        if let Some((bytes, meta)) = cache.get(key) {
                            assert_eq!(bytes.len(), 64 * 1024);
                            assert!(bytes.iter().all(|&b| b == bytes[0]), "torn entry");
                            assert_eq!(meta.len, bytes.len() as u64);
                        }
                    }
                });
            }
            for _ in 0..2 {
                let (dir, keys) = (dir.path(), &keys);
                s.spawn(move || {
                    let cache = Cache::new(CacheOptions::default().with_dir(dir));
                    for round in 0..200 {
                        if let Some((bytes, _)) = cache.get(&keys[round % keys.len()]) {
                            assert_eq!(bytes.len(), 64 * 1024);
                            assert!(bytes.iter().all(|&b| b == bytes[0]), "torn entry");
                        }
                    }
                });
            }
        });
        let cache = Cache::new(CacheOptions::default().with_dir(dir.path()));
        for key in &keys {
            // Two writers of different answers may leave one's `.json` beside the other's
            // `.bin`: a miss (never a torn read), made whole by the next put.
            if cache.get(key).is_none() {
                cache
                    .put(key, &payload(9, 0), &id("m"), "image/png", None)
                    .unwrap();
            }
            assert!(cache.get(key).is_some(), "every key ends whole after a put");
            let (bin, _) = cache.entry_paths(key);
            assert_no_temporaries(&bin);
        }
    }
}
