//! `ibsr_core::files`: atomic replacement under concurrent writers, no temporary file left
//! behind, and bounded reads that refuse FIFOs, devices and directories without blocking.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use ibsr_core::Error;
use ibsr_core::files::{
    FileError, TEMP_RANDOM_CHARS, TEMP_SUFFIX, read_regular_file, write_atomic,
};

/// A fresh directory per test, so that listing it shows only what the test made.
fn temp_dir(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ibsr-files-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn entries(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

#[test]
fn write_then_read_round_trips_and_replaces() {
    let dir = temp_dir("round-trip");
    let path = dir.join("a.bin");
    write_atomic(&path, |w| w.write_all(b"first version")).unwrap();
    assert_eq!(read_regular_file(&path, 1 << 20).unwrap(), b"first version");
    write_atomic(&path, |w| w.write_all(b"2nd")).unwrap();
    assert_eq!(std::fs::read(&path).unwrap(), b"2nd");
    assert_eq!(entries(&dir), ["a.bin"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_failing_writer_leaves_the_old_file_and_no_temporary() {
    let dir = temp_dir("failing-writer");
    let path = dir.join("keep.txt");
    std::fs::write(&path, b"old").unwrap();
    let err = write_atomic(&path, |w| {
        w.write_all(b"partial new content")?;
        Err(std::io::Error::other("the writer gave up"))
    })
    .unwrap_err();
    assert!(
        matches!(&err, FileError::Io { path: p, .. } if p == &path),
        "{err:?}"
    );
    assert!(err.to_string().contains("the writer gave up"), "{err}");
    assert_eq!(std::fs::read(&path).unwrap(), b"old");
    assert_eq!(entries(&dir), ["keep.txt"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_missing_directory_is_an_io_error_naming_the_path() {
    let dir = temp_dir("missing-dir");
    let path = dir.join("no-such-dir").join("x");
    let err = write_atomic(&path, |w| w.write_all(b"x")).unwrap_err();
    assert_eq!(err.path(), path);
    let core: Error = err.into();
    assert!(
        matches!(&core, Error::Io { path: p, .. } if p == &path.display().to_string()),
        "{core:?}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_path_without_file_name_is_refused() {
    let err = write_atomic(Path::new("/"), |w| w.write_all(b"x")).unwrap_err();
    assert!(err.to_string().contains("file name"), "{err}");
}

/// Threads saving different contents to one path: every save succeeds, the file always
/// holds one complete content (checked by readers during the saves too), and no
/// temporary file remains.
#[test]
fn concurrent_saves_to_one_path_never_corrupt_or_fail() {
    let dir = temp_dir("concurrent");
    let path = dir.join("shared.bin");
    // Distinct lengths and fill bytes: a mix of two saves is recognisable.
    let content = |t: usize| vec![b'a' + t as u8; 10_000 + 997 * t];
    write_atomic(&path, |w| w.write_all(&content(0))).unwrap();
    let n_threads = 6;
    std::thread::scope(|scope| {
        for t in 0..n_threads {
            let path = &path;
            scope.spawn(move || {
                for _ in 0..40 {
                    // Written in small pieces, so that a shared file would interleave.
                    write_atomic(path, |w| {
                        for chunk in content(t).chunks(100) {
                            w.write_all(chunk)?;
                        }
                        Ok(())
                    })
                    .unwrap();
                }
            });
        }
        let path = &path;
        scope.spawn(move || {
            for _ in 0..200 {
                let bytes = read_regular_file(path, 1 << 20).unwrap();
                let t = (bytes[0] - b'a') as usize;
                assert_eq!(bytes, content(t), "a reader saw a mixed file");
            }
        });
    });
    let bytes = std::fs::read(&path).unwrap();
    let t = (bytes[0] - b'a') as usize;
    assert!(t < n_threads);
    assert_eq!(bytes, content(t));
    assert_eq!(entries(&dir), ["shared.bin"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A killed save leaves `.name.XXXXXXXX.tmp`: it has the documented pattern, and the next
/// save and load of `name` ignore it.
#[test]
fn leftover_temporaries_follow_the_documented_pattern_and_are_ignored() {
    let dir = temp_dir("leftover");
    let path = dir.join("agent.ibsr");
    let mut seen = None;
    // Look at the temporary file while the save is in progress (as a kill would leave it).
    write_atomic(&path, |w| {
        let names = entries(&dir);
        assert_eq!(names.len(), 1, "{names:?}");
        seen = Some(names[0].clone());
        w.write_all(b"complete")
    })
    .unwrap();
    let tmp = seen.unwrap();
    let random = tmp
        .strip_prefix(".agent.ibsr.")
        .and_then(|r| r.strip_suffix(TEMP_SUFFIX))
        .unwrap_or_else(|| panic!("unexpected temporary name {tmp}"));
    assert_eq!(random.len(), TEMP_RANDOM_CHARS, "{tmp}");
    assert!(random.chars().all(|c| c.is_ascii_alphanumeric()), "{tmp}");
    // Simulate the kill: put a stale temporary of that name back and save again.
    std::fs::write(dir.join(&tmp), b"stale half-written").unwrap();
    write_atomic(&path, |w| w.write_all(b"newer")).unwrap();
    assert_eq!(read_regular_file(&path, 100).unwrap(), b"newer");
    assert_eq!(
        std::fs::read(dir.join(&tmp)).unwrap(),
        b"stale half-written"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[cfg(unix)]
#[test]
fn saved_files_get_the_permissions_of_a_newly_created_file() {
    use std::os::unix::fs::PermissionsExt;
    let dir = temp_dir("permissions");
    let reference = dir.join("created");
    std::fs::File::create(&reference).unwrap();
    let path = dir.join("saved");
    write_atomic(&path, |w| w.write_all(b"x")).unwrap();
    let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode(&path), mode(&reference));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn reads_are_bounded_by_the_limit() {
    let dir = temp_dir("limit");
    let path = dir.join("ten");
    std::fs::write(&path, b"0123456789").unwrap();
    assert_eq!(read_regular_file(&path, 10).unwrap(), b"0123456789");
    let err = read_regular_file(&path, 9).unwrap_err();
    assert!(
        matches!(&err, FileError::TooLarge { path: p, max_bytes: 9 } if p == &path),
        "{err:?}"
    );
    assert!(err.to_string().contains("limit of 9 bytes"), "{err}");
    let empty = dir.join("empty");
    std::fs::write(&empty, b"").unwrap();
    assert_eq!(read_regular_file(&empty, 0).unwrap(), b"");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_missing_file_is_an_io_error() {
    let dir = temp_dir("missing-file");
    let path = dir.join("absent");
    let err = read_regular_file(&path, 10).unwrap_err();
    assert!(
        matches!(&err, FileError::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound),
        "{err:?}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_directory_is_not_a_regular_file() {
    let dir = temp_dir("directory");
    let err = read_regular_file(&dir, 10).unwrap_err();
    assert!(
        matches!(
            &err,
            FileError::NotRegularFile {
                kind: "a directory",
                ..
            }
        ),
        "{err:?}"
    );
    let core: Error = err.into();
    assert!(core.to_string().contains("not a regular file"), "{core}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Runs `f` on another thread and fails if it does not finish within 10 s (a hang).
#[cfg(unix)]
fn within_seconds<T: Send + 'static>(f: impl FnOnce() -> T + Send + 'static) -> T {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || tx.send(f()).unwrap());
    let start = Instant::now();
    let out = rx
        .recv_timeout(Duration::from_secs(10))
        .expect("read_regular_file blocked");
    assert!(start.elapsed() < Duration::from_secs(10));
    out
}

#[cfg(unix)]
#[test]
fn a_fifo_is_refused_without_blocking() {
    let dir = temp_dir("fifo");
    let fifo = dir.join("pipe");
    let c_path = std::ffi::CString::new(fifo.as_os_str().as_encoded_bytes()).unwrap();
    // SAFETY: a valid NUL-terminated path; mkfifo only creates a directory entry.
    assert_eq!(unsafe { libc::mkfifo(c_path.as_ptr(), 0o600) }, 0);
    let path = fifo.clone();
    let err = within_seconds(move || read_regular_file(&path, 1 << 20).unwrap_err());
    assert!(
        matches!(&err, FileError::NotRegularFile { kind: "a FIFO", path } if path == &fifo),
        "{err:?}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[cfg(unix)]
#[test]
fn devices_are_refused_without_reading() {
    for device in ["/dev/zero", "/dev/null", "/dev/urandom"] {
        if !Path::new(device).exists() {
            continue;
        }
        let err = within_seconds(move || read_regular_file(device, 1 << 20).unwrap_err());
        assert!(
            matches!(
                &err,
                FileError::NotRegularFile {
                    kind: "a character device",
                    ..
                }
            ),
            "{device}: {err:?}"
        );
    }
}
