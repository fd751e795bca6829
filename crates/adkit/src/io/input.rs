//! Opening and reading input files with bounds: every file adkit reads
//! (the scenario, a sweep spec, a Monte Carlo shard's `stats.json`, an AEM,
//! the measurement CSVs) is opened through [`open_regular`], and the ones
//! read whole through [`read_text`].
//!
//! - **Regular files only.** The file is opened without blocking
//!   (`O_NONBLOCK`, so a FIFO with no writer cannot hang the open) and then
//!   checked on the open handle (`fstat`): a FIFO, a device such as
//!   `/dev/zero`, a socket or a folder is refused before a byte is read.
//!   `/dev/stdin` is refused unless standard input is itself redirected
//!   from a regular file.
//! - **Size caps.** A file read whole may hold at most its kind's number
//!   of bytes ([`MAX_SCENARIO_BYTES`], [`MAX_SWEEP_SPEC_BYTES`],
//!   [`MAX_SHARD_STATS_BYTES`], the AEM reader's own
//!   [`super::aem::MAX_AEM_BYTES`]); a larger one is refused from its size
//!   on the handle, before it is read, and the read itself stops one byte
//!   past the cap in case the file grows. The streamed measurement files
//!   are capped at [`MAX_MEASUREMENT_BYTES`] (they bound no memory, but
//!   their size bounds the time a replay takes).
//! - **Bounded TOML.** [`check_toml_shape`] counts, before parsing, the
//!   table headers and inline tables of a TOML text with a lexical scan and
//!   refuses more than [`MAX_TOML_TABLES`], so that the parser's memory
//!   stays bounded by a small multiple of the capped size.

use std::fs::File;
use std::io::Read;
use std::path::Path;

use crate::message::show_path;

/// Largest scenario file, bytes (8 MiB: the largest legitimate scenario,
/// 10 000 schedule segments and 32 cases of 1000 outages, is about 3 MB).
pub const MAX_SCENARIO_BYTES: u64 = 8 * 1024 * 1024;
/// Largest sweep spec file, bytes (8 MiB: 100 000 designs of two zipped
/// keys written out as lists are about 3 MB).
pub const MAX_SWEEP_SPEC_BYTES: u64 = 8 * 1024 * 1024;
/// Largest `stats.json` of a Monte Carlo shard, bytes (1 GiB: the
/// statistics of the longest run the resource bounds allow).
pub const MAX_SHARD_STATS_BYTES: u64 = 1024 * 1024 * 1024;
/// Largest measurement CSV (gyro or tracker), bytes (64 GiB: some two
/// billion gyro rows, years of 10 Hz data).
pub const MAX_MEASUREMENT_BYTES: u64 = 64 * 1024 * 1024 * 1024;
/// Most tables (`[table]`, `[[array]]` headers and `{ inline }` tables) in
/// one TOML input: the largest scenario the entry limits allow has about
/// 43 000 (10 000 schedule segments, 32 cases of 1000 outages). At the cap
/// and the size cap together, parsing and refusing take about 500 MB.
pub const MAX_TOML_TABLES: usize = 50_000;

/// Why an input file cannot be read. The message names what the file is
/// (`scenario file`, `sweep spec`, `AEM file`) and its path.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum InputFileError {
    /// The system refused to open or read it.
    #[error("cannot read {what} {path}: {reason}")]
    Read {
        /// What the file is, for messages.
        what: String,
        /// The file, as shown in messages.
        path: String,
        /// What the system said.
        reason: String,
    },
    /// Not a regular file.
    #[error("{what} {path} is {kind}, not a regular file: adkit reads its inputs from regular files only")]
    NotRegular {
        /// What the file is, for messages.
        what: String,
        /// The file, as shown in messages.
        path: String,
        /// What it is (`a FIFO (named pipe)`, `a character device`, ...).
        kind: &'static str,
    },
    /// Larger than its kind's cap.
    #[error("{what} {path} holds {bytes} bytes, more than the {max} bytes allowed")]
    TooLarge {
        /// What the file is, for messages.
        what: String,
        /// The file, as shown in messages.
        path: String,
        /// Its size (or at least this many bytes when it grew while read).
        bytes: u64,
        /// The cap.
        max: u64,
    },
    /// Not UTF-8 text.
    #[error("{what} {path} is not UTF-8 text (invalid byte at offset {offset})")]
    NotUtf8 {
        /// What the file is, for messages.
        what: String,
        /// The file, as shown in messages.
        path: String,
        /// Byte offset of the first invalid sequence.
        offset: usize,
    },
    /// A TOML text with more tables than [`MAX_TOML_TABLES`].
    #[error("{origin}: holds {count} or more tables, more than the {max} any adkit input needs; refused before parsing")]
    TooManyTables {
        /// The origin named in messages.
        origin: String,
        /// Tables counted before the scan stopped.
        count: usize,
        /// The cap.
        max: usize,
    },
}

impl InputFileError {
    /// What is wrong, without the file's kind and path: the reason a reader
    /// whose own error names the file quotes (`it is a FIFO (named pipe),
    /// not a regular file`).
    pub fn reason(&self) -> String {
        match self {
            InputFileError::Read { reason, .. } => reason.clone(),
            InputFileError::NotRegular { kind, .. } => format!("it is {kind}, not a regular file"),
            InputFileError::TooLarge { bytes, max, .. } => {
                format!("it holds {bytes} bytes, more than the {max} allowed")
            }
            InputFileError::NotUtf8 { offset, .. } => format!("not UTF-8 text (byte {offset})"),
            InputFileError::TooManyTables { .. } => self.to_string(),
        }
    }
}

/// What a file that is not regular is, for messages.
fn kind_of(ft: std::fs::FileType) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if ft.is_fifo() {
            return "a FIFO (named pipe)";
        }
        if ft.is_char_device() {
            return "a character device";
        }
        if ft.is_block_device() {
            return "a block device";
        }
        if ft.is_socket() {
            return "a socket";
        }
    }
    if ft.is_dir() {
        "a folder"
    } else {
        "not a regular file"
    }
}

/// Opens `path` (`what` names it in messages: `gyro file`) for reading
/// if it is a regular file, with its size. The open does not block (a FIFO
/// is refused, not waited on) and the check is made on the open handle, so
/// the file cannot be swapped between check and read. Links are followed
/// (a link to a regular file is a regular file).
pub fn open_regular(path: &Path, what: &str) -> Result<(File, u64), InputFileError> {
    let read_err = |e: std::io::Error| InputFileError::Read {
        what: what.to_string(),
        path: show_path(path),
        reason: e.to_string(),
    };
    let mut opts = std::fs::OpenOptions::new();
    opts.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        opts.custom_flags(libc::O_NONBLOCK);
    }
    let file = opts.open(path).map_err(read_err)?;
    let meta = file.metadata().map_err(read_err)?;
    if !meta.is_file() {
        return Err(InputFileError::NotRegular {
            what: what.to_string(),
            path: show_path(path),
            kind: kind_of(meta.file_type()),
        });
    }
    #[cfg(unix)]
    clear_nonblocking(&file);
    Ok((file, meta.len()))
}

/// Regular files ignore `O_NONBLOCK`; it is cleared anyway so that the
/// handle behaves as an ordinary one.
#[cfg(unix)]
fn clear_nonblocking(file: &File) {
    use std::os::unix::io::AsRawFd;
    let fd = file.as_raw_fd();
    // SAFETY: `fd` is a valid open descriptor owned by `file` for the
    // duration of these calls; F_GETFL/F_SETFL only read and set its flags.
    unsafe {
        let flags = libc::fcntl(fd, libc::F_GETFL);
        if flags >= 0 {
            libc::fcntl(fd, libc::F_SETFL, flags & !libc::O_NONBLOCK);
        }
    }
}

/// Reads the regular file at `path` whole as bytes, refusing more than
/// `max_bytes` (`what` names the file in messages: `scenario file`).
pub fn read_bytes(path: &Path, max_bytes: u64, what: &str) -> Result<Vec<u8>, InputFileError> {
    let (file, len) = open_regular(path, what)?;
    let too_large = |bytes| InputFileError::TooLarge {
        what: what.to_string(),
        path: show_path(path),
        bytes,
        max: max_bytes,
    };
    if len > max_bytes {
        return Err(too_large(len));
    }
    let read_err = |reason: String| InputFileError::Read {
        what: what.to_string(),
        path: show_path(path),
        reason,
    };
    let mut bytes = Vec::new();
    bytes
        .try_reserve_exact(len as usize)
        .map_err(|e| read_err(format!("cannot reserve {len} bytes: {e}")))?;
    file.take(max_bytes + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| read_err(e.to_string()))?;
    if bytes.len() as u64 > max_bytes {
        return Err(too_large(bytes.len() as u64));
    }
    Ok(bytes)
}

/// Reads the regular file at `path` whole as UTF-8 text, refusing more
/// than `max_bytes` (`what` names the file in messages).
pub fn read_text(path: &Path, max_bytes: u64, what: &str) -> Result<String, InputFileError> {
    let bytes = read_bytes(path, max_bytes, what)?;
    String::from_utf8(bytes).map_err(|e| InputFileError::NotUtf8 {
        what: what.to_string(),
        path: show_path(path),
        offset: e.utf8_error().valid_up_to(),
    })
}

/// Refuses a TOML text (from `origin`) holding more than
/// [`MAX_TOML_TABLES`] tables, counted lexically before parsing: lines
/// whose first non-blank character is `[` (table and array-of-tables
/// headers) and every `{` (inline tables). The count may include such
/// characters inside strings, so it is an upper bound; the cap is more than
/// twice what any legitimate input holds.
pub fn check_toml_shape(origin: &str, text: &str) -> Result<(), InputFileError> {
    let mut count = 0usize;
    for line in text.lines() {
        if line.trim_start().starts_with('[') {
            count += 1;
        }
        count += line.bytes().filter(|&b| b == b'{').count();
        if count > MAX_TOML_TABLES {
            return Err(InputFileError::TooManyTables {
                origin: origin.to_string(),
                count,
                max: MAX_TOML_TABLES,
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regular_files_are_read_and_others_refused_without_blocking() {
        let tmp = tempfile::tempdir().unwrap();
        let d = tmp.path().to_path_buf();
        let f = d.join("a.toml");
        std::fs::write(&f, "x = 1\n").unwrap();
        assert_eq!(read_text(&f, 100, "test file").unwrap(), "x = 1\n");
        let e = read_text(&f, 3, "test file").unwrap_err();
        assert!(
            matches!(
                e,
                InputFileError::TooLarge {
                    bytes: 6,
                    max: 3,
                    ..
                }
            ),
            "{e}"
        );
        let e = read_text(&d, 100, "test file").unwrap_err();
        assert!(
            e.to_string().contains("is a folder, not a regular file"),
            "{e}"
        );
        #[cfg(target_os = "linux")]
        {
            let e = read_text(Path::new("/dev/zero"), 100, "test file").unwrap_err();
            assert!(e.to_string().contains("a character device"), "{e}");
            // A FIFO with no writer: refused at once, not waited on.
            let fifo = d.join("fifo");
            let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
            // SAFETY: a valid NUL-terminated path.
            assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
            let e = read_text(&fifo, 100, "test file").unwrap_err();
            assert!(e.to_string().contains("a FIFO (named pipe)"), "{e}");
        }
        std::fs::write(&f, [0x66, 0xff, 0x66]).unwrap();
        let e = read_text(&f, 100, "test file").unwrap_err();
        assert_eq!(
            e,
            InputFileError::NotUtf8 {
                what: "test file".into(),
                path: show_path(&f),
                offset: 1
            }
        );
    }

    #[test]
    fn too_many_tables_are_refused_before_parsing() {
        let ok = "[[a]]\nx = { y = 1 }\n".repeat(MAX_TOML_TABLES / 2);
        assert!(check_toml_shape("f", &ok).is_ok());
        let bad = format!("{ok}[[a]]\n");
        let e = check_toml_shape("f", &bad).unwrap_err();
        assert!(
            e.to_string().starts_with("f: holds 50001 or more tables"),
            "{e}"
        );
    }
}
