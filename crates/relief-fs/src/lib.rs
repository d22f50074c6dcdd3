//! Bounded file reads: the one way relief's crates read a user's file.
//!
//! It owns refusing, *before reading*, what is not a regular file (a directory, a FIFO that would
//! block forever, a device such as `/dev/zero` that never ends, a socket) and what is larger
//! than the limit for its kind, naming the file, its size and the limit. It must never know what
//! the bytes mean: parsing belongs to the crate that asked.
//!
//! Limits default to [`Limit::default_bytes`] per kind and can all be raised or lowered at once
//! with the environment variable `RELIEF_MAX_FILE_BYTES` (a byte count), documented in
//! `docs/limits.md`.

use std::io::Read as _;
use std::path::{Path, PathBuf};

/// What kind of file is read, which sets its size limit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Limit {
    /// A mesh file: OBJ, glTF (`.gltf`) or binary glTF (`.glb`).
    Mesh,
    /// A glTF file's external binary buffer (`.bin`).
    Buffer,
    /// An MTL material library.
    MaterialLibrary,
    /// An image (albedo, normal or height map).
    Image,
    /// A key map or other small TOML file.
    Config,
    /// A WGSL shader file.
    Shader,
    /// A scene file or a method table (`results.json`).
    Scene,
}

impl Limit {
    /// The default limit in bytes.
    pub fn default_bytes(self) -> u64 {
        const MIB: u64 = 1 << 20;
        match self {
            Self::Mesh => 2048 * MIB,
            Self::Buffer => 2048 * MIB,
            Self::MaterialLibrary => 64 * MIB,
            Self::Image => 1024 * MIB,
            Self::Config => MIB,
            Self::Shader => 4 * MIB,
            // Parsed, a TOML scene takes some 50 times its bytes: 8 MiB stays under half a
            // gigabyte, and a scene of 10 000 copies is well under 1 MiB.
            Self::Scene => 8 * MIB,
        }
    }

    /// The limit in force: `RELIEF_MAX_FILE_BYTES` when set to a number, else the default.
    pub fn bytes(self) -> u64 {
        std::env::var("RELIEF_MAX_FILE_BYTES")
            .ok()
            .and_then(|value| value.trim().parse().ok())
            .unwrap_or_else(|| self.default_bytes())
    }
}

/// Why a file was not read.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReadError {
    /// Nothing is at the path.
    #[error("{}: no such file", path.display())]
    NotFound {
        /// The path.
        path: PathBuf,
    },
    /// Something is there, but not a regular file.
    #[error("{}: not a regular file (it is {kind})", path.display())]
    NotRegular {
        /// The path.
        path: PathBuf,
        /// What it is: "a directory", "a FIFO", "a character device", "a socket" ([`kind_of`]).
        kind: &'static str,
    },
    /// The file is larger than the limit for its kind.
    #[error(
        "{}: {size} bytes is larger than the {limit}-byte limit for this kind of file (set RELIEF_MAX_FILE_BYTES to change it)",
        path.display()
    )]
    TooLarge {
        /// The path.
        path: PathBuf,
        /// Its size (or at least this many bytes, for a file that grew while read).
        size: u64,
        /// The limit in force.
        limit: u64,
    },
    /// The operating system refused.
    #[error("{}: {source}", path.display())]
    Io {
        /// The path.
        path: PathBuf,
        /// What it said.
        #[source]
        source: std::io::Error,
    },
}

impl ReadError {
    /// Whether nothing was at the path.
    pub fn is_not_found(&self) -> bool {
        matches!(self, Self::NotFound { .. })
    }

    /// The message without the leading path, for callers that name the file themselves.
    pub fn reason(&self) -> String {
        let text = self.to_string();
        let path = match self {
            Self::NotFound { path }
            | Self::NotRegular { path, .. }
            | Self::TooLarge { path, .. }
            | Self::Io { path, .. } => path,
        };
        text.strip_prefix(&format!("{}: ", path.display()))
            .map_or_else(|| text.clone(), str::to_owned)
    }
}

/// Why the metadata of `path` could not be read, as a [`ReadError`]: a link that leads nowhere
/// or in a circle is named as such, not as a missing file.
fn metadata_error(path: &Path, source: std::io::Error) -> ReadError {
    let is_link = std::fs::symlink_metadata(path).is_ok_and(|m| m.file_type().is_symlink());
    if is_link && source.kind() == std::io::ErrorKind::NotFound {
        return ReadError::NotRegular {
            path: path.to_owned(),
            kind: "a symlink to a file that does not exist",
        };
    }
    // ELOOP: too many levels of symbolic links.
    #[cfg(target_os = "linux")]
    if is_link && source.raw_os_error() == Some(40) {
        return ReadError::NotRegular {
            path: path.to_owned(),
            kind: "a symlink loop",
        };
    }
    if source.kind() == std::io::ErrorKind::NotFound {
        ReadError::NotFound {
            path: path.to_owned(),
        }
    } else {
        ReadError::Io {
            path: path.to_owned(),
            source,
        }
    }
}

/// What a file that is not a regular file is, in words ("a directory", "a FIFO", "a character
/// device", …); `None` for a regular file. The command line's output checks name what they
/// refuse with the same words.
pub fn kind_of(file_type: std::fs::FileType) -> Option<&'static str> {
    if file_type.is_file() {
        return None;
    }
    if file_type.is_dir() {
        return Some("a directory");
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt as _;
        if file_type.is_fifo() {
            return Some("a FIFO");
        }
        if file_type.is_socket() {
            return Some("a socket");
        }
        if file_type.is_char_device() {
            return Some("a character device");
        }
        if file_type.is_block_device() {
            return Some("a block device");
        }
    }
    Some("not a file")
}

/// Checks that `path` is a regular file within `limit` and returns its size, without opening it.
pub fn check(path: &Path, limit: Limit) -> Result<u64, ReadError> {
    let metadata = std::fs::metadata(path).map_err(|source| metadata_error(path, source))?;
    if let Some(kind) = kind_of(metadata.file_type()) {
        return Err(ReadError::NotRegular {
            path: path.to_owned(),
            kind,
        });
    }
    let limit = limit.bytes();
    if metadata.len() > limit {
        return Err(ReadError::TooLarge {
            path: path.to_owned(),
            size: metadata.len(),
            limit,
        });
    }
    Ok(metadata.len())
}

/// Reads a whole regular file of at most `limit` bytes.
pub fn read(path: &Path, limit: Limit) -> Result<Vec<u8>, ReadError> {
    let size = check(path, limit)?;
    let io = |source| ReadError::Io {
        path: path.to_owned(),
        source,
    };
    let file = std::fs::File::open(path).map_err(io)?;
    let cap = limit.bytes();
    let mut bytes = Vec::with_capacity(usize::try_from(size.min(cap)).unwrap_or(0));
    // A file that grows while read (a log, /proc) is still cut at the limit.
    file.take(cap.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(io)?;
    if bytes.len() as u64 > cap {
        return Err(ReadError::TooLarge {
            path: path.to_owned(),
            size: bytes.len() as u64,
            limit: cap,
        });
    }
    Ok(bytes)
}

/// [`read`] as UTF-8 text.
pub fn read_text(path: &Path, limit: Limit) -> Result<String, ReadError> {
    String::from_utf8(read(path, limit)?).map_err(|error| ReadError::Io {
        path: path.to_owned(),
        source: std::io::Error::new(std::io::ErrorKind::InvalidData, error.utf8_error()),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn special_files_are_refused_before_reading_and_named() {
        let dir = tempfile::tempdir().expect("temp dir");
        let error = read(dir.path(), Limit::Config).expect_err("a directory");
        assert!(
            error
                .to_string()
                .contains("not a regular file (it is a directory)"),
            "{error}"
        );
        let error = read(Path::new("/dev/zero"), Limit::Mesh).expect_err("a device");
        assert!(
            error
                .to_string()
                .contains("/dev/zero: not a regular file (it is a character device)"),
            "{error}"
        );
        let fifo = dir.path().join("fifo");
        let status = std::process::Command::new("mkfifo").arg(&fifo).status();
        if status.is_ok_and(|s| s.success()) {
            // Opening a FIFO for reading would block forever; the check must not open it.
            let error = read(&fifo, Limit::Config).expect_err("a FIFO");
            assert!(error.to_string().contains("it is a FIFO"), "{error}");
        }
        let missing = read(&dir.path().join("absent.obj"), Limit::Mesh).expect_err("missing");
        assert!(missing.is_not_found() && missing.to_string().contains("absent.obj"));
    }

    #[test]
    fn a_file_over_its_limit_is_refused_with_its_size() {
        let dir = tempfile::tempdir().expect("temp dir");
        let big = dir.path().join("big.toml");
        std::fs::write(
            &big,
            vec![b'#'; (Limit::Config.default_bytes() + 1) as usize],
        )
        .expect("write");
        let error = read(&big, Limit::Config).expect_err("too large");
        let text = error.to_string();
        assert!(
            text.contains(&format!("{} bytes", Limit::Config.default_bytes() + 1)),
            "{text}"
        );
        assert!(text.contains("RELIEF_MAX_FILE_BYTES"), "{text}");
        let small = dir.path().join("small.toml");
        std::fs::write(&small, b"[bindings]\n").expect("write");
        assert_eq!(
            read_text(&small, Limit::Config).expect("reads"),
            "[bindings]\n"
        );
    }
}
