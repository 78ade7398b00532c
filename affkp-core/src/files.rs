//! File access shared by every affkp reader and writer: reads bounded by a
//! size limit, JSON files, and atomic writes.
//!
//! An output file is written to a temporary file in the same folder
//! (`.NAME.tmp-PID-N`), flushed to disk and renamed over the target, so a
//! reader (or a failed re-run) sees either the old complete file or the new
//! complete one, never a truncated one. A target that exists and is not a
//! regular file (`/dev/stdout`, a FIFO) is written directly.
//!
//! ```
//! use std::io::Write;
//! let dir = tempfile::tempdir()?;
//! let path = dir.path().join("out.txt");
//! affkp_core::write_atomic(&path, |w| w.write_all(b"hello"))?;
//! assert_eq!(std::fs::read(&path)?, b"hello");
//! // A failing writer leaves the previous content (and no temporary file).
//! let err = affkp_core::write_atomic(&path, |w| {
//!     w.write_all(b"half")?;
//!     Err(std::io::Error::other("disk full"))
//! });
//! assert!(err.is_err());
//! assert_eq!(std::fs::read(&path)?, b"hello");
//! assert_eq!(std::fs::read_dir(dir.path())?.count(), 1);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::fs::File;
use std::io::{BufWriter, Read, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use serde::de::DeserializeOwned;

use crate::error::{CoreError, Result};

/// Largest JSON file any affkp reader accepts (256 MiB): a data set's
/// keypoint files and a whole evaluation's predictions are far smaller, and
/// the parsed value of a JSON file takes a few times its size in memory.
pub const MAX_JSON_BYTES: u64 = 256 << 20;

/// Largest binary array or image file any affkp reader accepts (2 GiB).
pub const MAX_DATA_BYTES: u64 = 2 << 30;

/// Reads a whole file of at most `max_bytes` bytes.
///
/// # Errors
/// [`CoreError::Io`] when the file cannot be read, [`CoreError::FileTooLarge`]
/// when it is longer than `max_bytes` (checked before anything is read).
pub fn read_limited(path: impl AsRef<Path>, max_bytes: u64) -> Result<Vec<u8>> {
    let path = path.as_ref();
    let file = File::open(path).map_err(|e| CoreError::io(path, e))?;
    let len = file.metadata().map_err(|e| CoreError::io(path, e))?.len();
    if len > max_bytes {
        return Err(CoreError::FileTooLarge {
            path: path.to_owned(),
            bytes: len,
            max: max_bytes,
        });
    }
    // `take` also bounds a file that grows (or a device that claims 0).
    let mut buf = Vec::with_capacity(len as usize);
    file.take(max_bytes + 1)
        .read_to_end(&mut buf)
        .map_err(|e| CoreError::io(path, e))?;
    if buf.len() as u64 > max_bytes {
        return Err(CoreError::FileTooLarge {
            path: path.to_owned(),
            bytes: buf.len() as u64,
            max: max_bytes,
        });
    }
    Ok(buf)
}

/// Reads and parses a JSON file of at most [`MAX_JSON_BYTES`].
///
/// # Errors
/// [`CoreError::Io`] or [`CoreError::FileTooLarge`] as [`read_limited`];
/// [`CoreError::Json`] naming the file when it is not valid JSON of type `T`
/// (serde's message says where and what, e.g. an unknown field and the
/// allowed ones).
pub fn read_json<T: DeserializeOwned>(path: impl AsRef<Path>) -> Result<T> {
    let path = path.as_ref();
    let bytes = read_limited(path, MAX_JSON_BYTES)?;
    serde_json::from_slice(&bytes).map_err(|source| CoreError::Json {
        path: path.to_owned(),
        source,
    })
}

/// Writes `value` as pretty JSON, atomically (see [`write_atomic`]).
///
/// # Errors
/// [`CoreError::Write`] when the file cannot be written.
pub fn write_json<T: serde::Serialize + ?Sized>(path: impl AsRef<Path>, value: &T) -> Result<()> {
    write_atomic(path, |w| {
        serde_json::to_writer_pretty(&mut *w, value).map_err(std::io::Error::other)?;
        w.write_all(b"\n")
    })
}

static COUNTER: AtomicU64 = AtomicU64::new(0);

fn temp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    path.with_file_name(format!(".{name}.tmp-{}-{n}", std::process::id()))
}

/// Writes a file atomically: `write` fills a buffered temporary file in the
/// target's folder, which is flushed, synced and renamed over `path`. On
/// any failure the temporary file is removed and `path` keeps its previous
/// content. A `path` that exists and is not a regular file is written
/// directly.
///
/// # Errors
/// [`CoreError::Write`] naming `path` with the underlying error.
pub fn write_atomic(
    path: impl AsRef<Path>,
    write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<()> {
    let path = path.as_ref();
    let err = |source| CoreError::Write {
        path: path.to_owned(),
        source,
    };
    if std::fs::metadata(path).is_ok_and(|m| !m.is_file()) {
        let mut w = BufWriter::new(File::create(path).map_err(err)?);
        write(&mut w).map_err(err)?;
        return w.flush().map_err(err);
    }
    let tmp = temp_path(path);
    let result = (|| {
        let file = File::create_new(&tmp)?;
        let mut w = BufWriter::new(file);
        write(&mut w)?;
        let file = w.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        drop(file);
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(err)
}

/// Writes `bytes` atomically (see [`write_atomic`]).
///
/// # Errors
/// As [`write_atomic`].
pub fn write_bytes(path: impl AsRef<Path>, bytes: &[u8]) -> Result<()> {
    write_atomic(path, |w| w.write_all(bytes))
}
