//! Reading and writing files safely: atomic replacement and bounded reads of regular files
//! (docs/design.md §9).
//!
//! - [`write_atomic`] writes a file so that its path always holds either the old content or
//!   the complete new content, even when several threads or processes save to the same path
//!   at once or the process is killed mid-write.
//! - [`read_regular_file`] reads a file whose size is bounded by its format, refusing — without
//!   blocking — anything that is not a regular file (a FIFO, a device such as `/dev/zero`, a
//!   directory, a socket).
//!
//! Both return a [`FileError`] naming the path; it converts into [`crate::Error::Io`].
//!
//! ```
//! use ibsr_core::files::{read_regular_file, write_atomic};
//! use std::io::Write;
//!
//! let dir = std::env::temp_dir().join(format!("ibsr-files-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir)?;
//! let path = dir.join("greeting.txt");
//! write_atomic(&path, |w| w.write_all(b"hello"))?;
//! assert_eq!(read_regular_file(&path, 1024)?, b"hello");
//! // A directory is refused with an error, as are FIFOs and devices.
//! assert!(read_regular_file(&dir, 1024).is_err());
//! std::fs::remove_dir_all(&dir)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::fs::File;
use std::io::{BufWriter, Read, Write};
use std::path::{Path, PathBuf};

/// The suffix of the temporary files [`write_atomic`] creates.
///
/// A save of `dir/name` writes `dir/.name.XXXXXXXX.tmp` (a leading dot, the target's file
/// name, a dot, [`TEMP_RANDOM_CHARS`] random alphanumeric characters, then this suffix) and
/// renames it to `dir/name`. A save that is killed before the rename leaves such a file
/// behind: nothing in ibsr ever reads one (readers open the target path only), so it is
/// harmless and may be deleted at any time when no save is running.
pub const TEMP_SUFFIX: &str = ".tmp";

/// The number of random characters in a temporary file's name (see [`TEMP_SUFFIX`]): 62^8
/// names, so concurrent saves practically never retry, and when they collide the exclusive
/// creation (`O_EXCL`) makes one of them pick another name rather than share a file.
pub const TEMP_RANDOM_CHARS: usize = 8;

/// A file could not be read or written: what went wrong, and on which path.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FileError {
    /// The operating system reported an error.
    #[error("I/O error on `{}`: {source}", path.display())]
    Io {
        /// The file concerned.
        path: PathBuf,
        /// What the operating system said.
        #[source]
        source: std::io::Error,
    },
    /// The path names something other than a regular file.
    #[error("`{}` is not a regular file: it is {kind}", path.display())]
    NotRegularFile {
        /// The file concerned.
        path: PathBuf,
        /// What it is instead: `a directory`, `a FIFO`, `a character device`, ...
        kind: &'static str,
    },
    /// The file is larger than its format allows.
    #[error("`{}` is larger than the limit of {max_bytes} bytes for this kind of file", path.display())]
    TooLarge {
        /// The file concerned.
        path: PathBuf,
        /// The limit that was exceeded.
        max_bytes: u64,
    },
}

impl FileError {
    /// The path the error is about.
    pub fn path(&self) -> &Path {
        match self {
            FileError::Io { path, .. }
            | FileError::NotRegularFile { path, .. }
            | FileError::TooLarge { path, .. } => path,
        }
    }

    /// The error without its path: the operating system's message, or what the file is.
    pub fn reason(&self) -> String {
        match self {
            FileError::Io { source, .. } => source.to_string(),
            FileError::NotRegularFile { kind, .. } => format!("not a regular file: it is {kind}"),
            FileError::TooLarge { max_bytes, .. } => {
                format!("larger than the limit of {max_bytes} bytes for this kind of file")
            }
        }
    }
}

impl From<FileError> for crate::Error {
    fn from(e: FileError) -> Self {
        crate::Error::Io {
            path: e.path().display().to_string(),
            reason: e.reason(),
        }
    }
}

/// Writes the file at `path` atomically: `write` fills a new temporary file in the same
/// directory (named as [`TEMP_SUFFIX`] describes, created exclusively), which is flushed,
/// synced to disk and renamed over `path`; then the directory is synced so that the rename
/// itself survives a crash.
///
/// `path` always holds either its previous content or everything `write` wrote, never a
/// mix: concurrent saves to one path each use their own temporary file, and the last rename
/// wins. On any error (including one returned by `write`) the temporary file is removed and
/// `path` is untouched. The new file gets the permissions a newly created file gets
/// (`0o666` minus the umask on Unix), like [`File::create`].
pub fn write_atomic(
    path: impl AsRef<Path>,
    write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<(), FileError> {
    let path = path.as_ref();
    let io = |source| FileError::Io {
        path: path.to_path_buf(),
        source,
    };
    let file_name = path.file_name().ok_or_else(|| {
        io(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "the path does not end in a file name",
        ))
    })?;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let mut prefix = std::ffi::OsString::from(".");
    prefix.push(file_name);
    prefix.push(".");
    let mut builder = tempfile::Builder::new();
    builder
        .prefix(&prefix)
        .suffix(TEMP_SUFFIX)
        .rand_bytes(TEMP_RANDOM_CHARS);
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        // tempfile's default is 0o600; a saved agent or scene is an ordinary file.
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    // Dropping `tmp` on an error path deletes the temporary file.
    let mut tmp = builder.tempfile_in(dir).map_err(io)?;
    {
        let mut out = BufWriter::new(tmp.as_file_mut());
        write(&mut out).map_err(io)?;
        out.flush().map_err(io)?;
    }
    tmp.as_file().sync_all().map_err(io)?;
    tmp.persist(path).map_err(|e| io(e.error))?;
    sync_dir(dir).map_err(io)
}

/// Makes a rename in `dir` durable (Unix; elsewhere the rename is as durable as it gets).
fn sync_dir(dir: &Path) -> std::io::Result<()> {
    #[cfg(unix)]
    File::open(dir)?.sync_all()?;
    #[cfg(not(unix))]
    let _ = dir;
    Ok(())
}

/// Opens `path` for reading without blocking on a FIFO whose other end nobody holds.
fn open_no_block(path: &Path) -> std::io::Result<File> {
    let mut options = std::fs::OpenOptions::new();
    options.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        options.custom_flags(libc::O_NONBLOCK);
    }
    options.open(path)
}

/// What a file that is not a regular file is, for error messages.
fn kind_of(file_type: std::fs::FileType) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if file_type.is_fifo() {
            return "a FIFO";
        }
        if file_type.is_char_device() {
            return "a character device";
        }
        if file_type.is_block_device() {
            return "a block device";
        }
        if file_type.is_socket() {
            return "a socket";
        }
    }
    if file_type.is_dir() {
        "a directory"
    } else {
        "not a regular file"
    }
}

/// The content of the regular file at `path`, at most `max_bytes` long.
///
/// The file type is checked on the open file descriptor before anything is read, and the
/// open does not block (`O_NONBLOCK` on Unix), so a FIFO, a device, a directory or a socket
/// is a [`FileError::NotRegularFile`] at once, never a hang or an endless read. A file longer
/// than `max_bytes` — or one that grows past it while being read — is a
/// [`FileError::TooLarge`]; memory is reserved for the file's actual length, never for
/// `max_bytes`. Symbolic links are followed.
pub fn read_regular_file(path: impl AsRef<Path>, max_bytes: u64) -> Result<Vec<u8>, FileError> {
    let path = path.as_ref();
    let io = |source| FileError::Io {
        path: path.to_path_buf(),
        source,
    };
    #[cfg(not(unix))]
    {
        // Without O_NONBLOCK, look before opening (Windows has no FIFOs to block on).
        let file_type = std::fs::metadata(path).map_err(io)?.file_type();
        if !file_type.is_file() {
            return Err(FileError::NotRegularFile {
                path: path.to_path_buf(),
                kind: kind_of(file_type),
            });
        }
    }
    let file = open_no_block(path).map_err(io)?;
    let metadata = file.metadata().map_err(io)?;
    if !metadata.file_type().is_file() {
        return Err(FileError::NotRegularFile {
            path: path.to_path_buf(),
            kind: kind_of(metadata.file_type()),
        });
    }
    let too_large = || FileError::TooLarge {
        path: path.to_path_buf(),
        max_bytes,
    };
    if metadata.len() > max_bytes {
        return Err(too_large());
    }
    let mut bytes = Vec::new();
    let expected = usize::try_from(metadata.len()).map_err(|_| too_large())?;
    bytes.try_reserve_exact(expected).map_err(|_| {
        io(std::io::Error::new(
            std::io::ErrorKind::OutOfMemory,
            format!("{expected} bytes do not fit in memory"),
        ))
    })?;
    // One byte past the limit tells a file that grew beyond it from one that ends there.
    file.take(max_bytes.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(io)?;
    if bytes.len() as u64 > max_bytes {
        return Err(too_large());
    }
    Ok(bytes)
}
