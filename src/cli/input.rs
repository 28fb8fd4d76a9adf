//! Reading the files a user names (`--config FILE`, a study file, a shard's
//! `shard.json`): regular files only, and at most [`MAX_INPUT_BYTES`].
//!
//! Without both checks a path such as `/dev/zero` fills memory (it never
//! ends) and a FIFO with no writer blocks the open forever. The file is
//! opened with `O_NONBLOCK`, which makes opening a FIFO return at once, and
//! its type is taken from the open descriptor (`fstat`), so what is checked
//! is what is read. The size is enforced while reading too: a file that
//! grows, or one whose reported size is 0 (`/proc`), still stops at the cap.

use super::args::UsageError;
use hybridsim::models::registry::short;
use std::fs::{File, FileType};
use std::io::Read;
use std::path::Path;

/// Largest input file read: 16 MiB. A config or study file is a few
/// kilobytes; the largest legitimate one, a study listing the most values
/// its two axes allow ([`hybridsim::study::spec::MAX_AXIS_VALUES`] each, at
/// most 25 bytes a value), is half a megabyte.
pub const MAX_INPUT_BYTES: u64 = 16 << 20;

/// Read the text file `path`, named `what` in messages (`config file`).
///
/// # Errors
/// [`UsageError`] (exit 2), one line naming the file: it cannot be opened or
/// read, it is not a regular file (a directory, a FIFO, a device), it is
/// larger than [`MAX_INPUT_BYTES`], or it is not UTF-8.
pub fn read_text(path: &Path, what: &str) -> Result<String, UsageError> {
    read_text_capped(path, what, MAX_INPUT_BYTES)
}

fn read_text_capped(path: &Path, what: &str, cap: u64) -> Result<String, UsageError> {
    let fail = |why: String| UsageError(format!("cannot read {what} {}: {why}", path.display()));
    let file = open_nonblocking(path).map_err(|e| fail(e.to_string()))?;
    let meta = file.metadata().map_err(|e| fail(e.to_string()))?;
    if !meta.is_file() {
        return Err(fail(format!(
            "it is {}; expected a regular file",
            kind(&meta.file_type())
        )));
    }
    let too_large = |size: Option<u64>| {
        let size = size.map_or_else(String::new, |n| format!(" ({n} bytes)"));
        fail(format!(
            "it is larger than the limit of {}{size}",
            size_text(cap)
        ))
    };
    if meta.len() > cap {
        return Err(too_large(Some(meta.len())));
    }
    let mut bytes = Vec::with_capacity(usize::try_from(meta.len()).unwrap_or(0));
    file.take(cap + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| fail(e.to_string()))?;
    if bytes.len() as u64 > cap {
        // Grown since, or a file that reports no size: its size is unknown.
        return Err(too_large(None));
    }
    String::from_utf8(bytes).map_err(|e| {
        fail(format!(
            "it is not UTF-8 text (invalid byte at offset {})",
            e.utf8_error().valid_up_to()
        ))
    })
}

/// Open for reading without blocking on a FIFO that has no writer.
fn open_nonblocking(path: &Path) -> std::io::Result<File> {
    let mut options = std::fs::OpenOptions::new();
    options.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        options.custom_flags(libc::O_NONBLOCK);
    }
    options.open(path)
}

/// What a non-regular file is, in words.
fn kind(t: &FileType) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return "a FIFO";
        }
        if t.is_char_device() {
            return "a character device";
        }
        if t.is_block_device() {
            return "a block device";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    if t.is_dir() {
        "a directory"
    } else {
        "not a regular file"
    }
}

/// A byte count in MiB or KiB when whole, else in bytes: `16 MiB`.
fn size_text(bytes: u64) -> String {
    if bytes >= 1 << 20 && bytes % (1 << 20) == 0 {
        format!("{} MiB", bytes >> 20)
    } else if bytes >= 1 << 10 && bytes % (1 << 10) == 0 {
        format!("{} KiB", bytes >> 10)
    } else {
        format!("{} bytes", short(bytes as f64))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    #[test]
    fn a_file_at_the_cap_is_read_and_one_byte_more_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("c.toml");
        std::fs::write(&path, "k_p = 1\n").unwrap();
        assert_eq!(
            read_text_capped(&path, "config file", 8).unwrap(),
            "k_p = 1\n"
        );
        let err = read_text_capped(&path, "config file", 7).unwrap_err().0;
        assert!(
            err.contains("larger than the limit of 7 bytes (8 bytes)"),
            "{err}"
        );
        assert!(err.starts_with("cannot read config file "), "{err}");
    }

    #[test]
    fn a_file_that_reports_no_size_still_stops_at_the_cap() {
        // /proc files report a length of 0 but have content.
        let path = Path::new("/proc/self/status");
        if !path.exists() {
            return;
        }
        let err = read_text_capped(path, "config file", 16).unwrap_err().0;
        assert!(
            err.ends_with("it is larger than the limit of 16 bytes"),
            "{err}"
        );
    }

    #[test]
    fn directories_devices_and_fifos_are_refused_without_blocking() {
        let dir = tempfile::tempdir().unwrap();
        let err = read_text(dir.path(), "study file").unwrap_err().0;
        assert!(
            err.ends_with("it is a directory; expected a regular file"),
            "{err}"
        );
        let err = read_text(Path::new("/dev/zero"), "study file")
            .unwrap_err()
            .0;
        assert!(
            err.ends_with("it is a character device; expected a regular file"),
            "{err}"
        );
        let fifo = dir.path().join("pipe");
        let c = std::ffi::CString::new(fifo.as_os_str().as_encoded_bytes()).unwrap();
        // SAFETY: `mkfifo` reads the NUL-terminated path only.
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
        let err = read_text(&fifo, "study file").unwrap_err().0;
        assert!(
            err.ends_with("it is a FIFO; expected a regular file"),
            "{err}"
        );
    }

    #[test]
    fn invalid_utf8_is_named_with_its_offset() {
        let mut f = tempfile::NamedTempFile::new().unwrap();
        f.write_all(b"k_p = 1\n\xff").unwrap();
        let err = read_text(f.path(), "config file").unwrap_err().0;
        assert!(
            err.ends_with("it is not UTF-8 text (invalid byte at offset 8)"),
            "{err}"
        );
    }

    #[test]
    fn sizes_are_written_in_the_largest_whole_unit() {
        assert_eq!(size_text(MAX_INPUT_BYTES), "16 MiB");
        assert_eq!(size_text(4096), "4 KiB");
        assert_eq!(size_text(1000), "1000 bytes");
    }
}
