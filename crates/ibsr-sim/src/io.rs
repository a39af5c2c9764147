//! Reading and writing the simulator's files through `ibsr_core::files` — bounded reads of
//! regular files only, atomic writes — with errors naming the file and showing none of its
//! content.

use std::path::Path;

use ibsr_core::files::{self, FileError};

use crate::error::{Result, SimError};

/// The largest scene file (bytes): [`crate::scene::MAX_OBSTACLES`] obstacles of about a
/// hundred characters each, and room to spare.
pub(crate) const MAX_SCENE_FILE_BYTES: u64 = 64 << 20;
/// The largest ROS map YAML file (bytes): seven short keys.
pub(crate) const MAX_MAP_YAML_BYTES: u64 = 1 << 20;

/// The [`SimError::Io`] of a file error.
pub(crate) fn file_error(e: FileError) -> SimError {
    SimError::Io {
        origin: e.path().display().to_string(),
        message: e.reason(),
    }
}

/// The [`SimError::Io`] of an operating-system error on `path`.
pub(crate) fn io_error(path: &Path) -> impl Fn(std::io::Error) -> SimError + '_ {
    move |e| SimError::Io {
        origin: path.display().to_string(),
        message: e.to_string(),
    }
}

/// The bytes of the regular file at `path`, at most `max_bytes` of them (a FIFO, a device or
/// a directory is refused at once, never read).
pub(crate) fn read_bytes(path: &Path, max_bytes: u64) -> Result<Vec<u8>> {
    files::read_regular_file(path, max_bytes).map_err(file_error)
}

/// The UTF-8 text of the regular file at `path`, at most `max_bytes` long.
pub(crate) fn read_text(path: &Path, max_bytes: u64) -> Result<String> {
    String::from_utf8(read_bytes(path, max_bytes)?).map_err(|e| SimError::Io {
        origin: path.display().to_string(),
        message: format!(
            "not UTF-8 text (invalid byte at offset {})",
            e.utf8_error().valid_up_to()
        ),
    })
}

/// Writes `bytes` to `path` atomically (a uniquely named temporary file in the same
/// directory, synced, then renamed into place), so that a reader never sees a half-written
/// file and concurrent writers never share a temporary file.
pub(crate) fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    files::write_atomic(path, |w| w.write_all(bytes)).map_err(file_error)
}
