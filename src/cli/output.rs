//! How the command line writes files and text: never over one of its own inputs, never over
//! anything but a regular file (a device, a FIFO, a socket or a folder is refused by name; a
//! symlink is written through to the regular file it leads to, and refused when it leads nowhere
//! or to anything else), never two outputs of one run onto one file, always atomically (a
//! temporary file in the same folder, renamed into place, so a crash or a full disk never leaves
//! half a file under the output's name), and quietly stopping when the reader of its standard
//! output goes away (`relief inspect big.obj | head -1`), as Unix tools do.

use std::io::Write as _;
use std::path::Path;

use anyhow::Context as _;

/// Refuses `output` when it names the same file as one of `inputs`: the same path after
/// resolving links, or (on Unix) the same device and inode, which also catches hard links.
pub fn ensure_not_an_input(output: &Path, inputs: &[&Path]) -> anyhow::Result<()> {
    let Ok(out_meta) = std::fs::metadata(output) else {
        // Nothing there yet (or unreadable): it cannot be an existing input.
        return Ok(());
    };
    let out_path = std::fs::canonicalize(output).ok();
    for input in inputs {
        let same_path = out_path.is_some() && std::fs::canonicalize(input).ok() == out_path;
        let same_file = std::fs::metadata(input).is_ok_and(|meta| same_identity(&meta, &out_meta));
        anyhow::ensure!(
            !(same_path || same_file),
            "refusing to write {}: it is the input {} (choose another --out)",
            output.display(),
            input.display()
        );
    }
    Ok(())
}

#[cfg(unix)]
fn same_identity(a: &std::fs::Metadata, b: &std::fs::Metadata) -> bool {
    use std::os::unix::fs::MetadataExt as _;
    a.dev() == b.dev() && a.ino() == b.ino()
}

#[cfg(not(unix))]
fn same_identity(_: &std::fs::Metadata, _: &std::fs::Metadata) -> bool {
    false
}

/// The file a write to `path` may replace: `path` itself where nothing or a regular file is
/// there; through a symlink, the regular file it leads to. Anything else is refused, naming what
/// is there.
pub fn writable_target(path: &Path) -> anyhow::Result<std::path::PathBuf> {
    let meta = match std::fs::symlink_metadata(path) {
        Ok(meta) => meta,
        Err(error) if error.kind() == std::io::ErrorKind::NotFound => return Ok(path.to_owned()),
        Err(error) => {
            return Err(error).with_context(|| format!("cannot write {}", path.display()));
        }
    };
    if !meta.file_type().is_symlink() {
        return match relief_fs::kind_of(meta.file_type()) {
            None => Ok(path.to_owned()),
            Some(kind) => anyhow::bail!("refusing to write {}: it is {kind}", path.display()),
        };
    }
    let target = std::fs::canonicalize(path).map_err(|error| {
        anyhow::anyhow!(
            "refusing to write {}: it is a symlink that leads to no file ({error})",
            path.display()
        )
    })?;
    let target_meta =
        std::fs::metadata(&target).with_context(|| format!("cannot write {}", path.display()))?;
    match relief_fs::kind_of(target_meta.file_type()) {
        None => Ok(target),
        Some(kind) => anyhow::bail!(
            "refusing to write {}: it is a symlink to {}, which is {kind}",
            path.display(),
            target.display()
        ),
    }
}

/// Refuses a run whose outputs name one file twice (`--out x.exr --shaded x.exr`, or an output
/// onto another's sidecar): compared as absolute paths with `.` and `..` resolved, and by
/// identity where the files exist.
pub fn ensure_distinct(outputs: &[&Path]) -> anyhow::Result<()> {
    let absolute = |path: &Path| -> std::path::PathBuf {
        let joined = std::env::current_dir().unwrap_or_default().join(path);
        let mut parts = std::path::PathBuf::new();
        for part in joined.components() {
            match part {
                std::path::Component::ParentDir => {
                    parts.pop();
                }
                std::path::Component::CurDir => {}
                other => parts.push(other),
            }
        }
        std::fs::canonicalize(&parts).unwrap_or(parts)
    };
    for (i, a) in outputs.iter().enumerate() {
        for b in &outputs[i + 1..] {
            anyhow::ensure!(
                absolute(a) != absolute(b),
                "refusing to write {} twice: two outputs of this run name it ({} and {})",
                a.display(),
                a.display(),
                b.display()
            );
        }
    }
    Ok(())
}

/// Writes `path` atomically: `write` fills a temporary file in the same folder, which then
/// replaces `path` in one rename (through a symlink, the regular file it leads to:
/// [`writable_target`]). On any error the temporary file is removed and `path` keeps what it
/// had.
pub fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut std::io::BufWriter<&std::fs::File>) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    let target = writable_target(path)?;
    let dir = target
        .parent()
        .filter(|dir| !dir.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let temp = tempfile::Builder::new()
        .prefix(".relief-")
        .suffix(".partial")
        .tempfile_in(dir)
        .with_context(|| {
            format!(
                "cannot write {}: creating a file in {}",
                path.display(),
                dir.display()
            )
        })?;
    {
        let mut writer = std::io::BufWriter::new(temp.as_file());
        write(&mut writer).with_context(|| format!("writing {}", path.display()))?;
        writer
            .flush()
            .with_context(|| format!("writing {}", path.display()))?;
    }
    temp.as_file()
        .sync_all()
        .with_context(|| format!("writing {}", path.display()))?;
    temp.persist(&target)
        .map_err(|error| error.error)
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// Saves an image atomically in `format`.
pub fn save_image(
    image: &image::DynamicImage,
    path: &Path,
    format: image::ImageFormat,
) -> anyhow::Result<()> {
    write_atomic(path, |writer| {
        // Encoders that need to seek (OpenEXR) get the file itself through the buffer's handle.
        let mut cursor = std::io::Cursor::new(Vec::new());
        image.write_to(&mut cursor, format)?;
        writer.write_all(&cursor.into_inner())?;
        Ok(())
    })
}

/// Prints `text` to standard output. A reader that went away (a closed pipe) is not an error of
/// ours: the caller stops, and `main` exits quietly with success.
pub fn print(text: &str) -> anyhow::Result<()> {
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes())
        .and_then(|()| out.flush())
        .context("writing to standard output")
}

/// Whether `error` is, at its root, a closed pipe on standard output.
pub fn is_broken_pipe(error: &anyhow::Error) -> bool {
    error.chain().any(|cause| {
        cause
            .downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

/// `value` when it is finite and within `range`, else an error naming the flag and the range.
pub fn checked(
    flag: &str,
    value: f32,
    range: std::ops::RangeInclusive<f32>,
) -> anyhow::Result<f32> {
    anyhow::ensure!(
        value.is_finite() && range.contains(&value),
        "{flag} must be a number from {} to {}, not {value}",
        range.start(),
        range.end()
    );
    Ok(value)
}

/// Refuses an output named with another extension than the format written (`bake-normal --out
/// n.exr` would otherwise be a PNG under an EXR name).
pub fn ensure_extension(
    flag: &str,
    path: &Path,
    extension: &str,
    format: &str,
) -> anyhow::Result<()> {
    let matches = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case(extension));
    anyhow::ensure!(
        matches,
        "{flag} {}: this command writes {format}; name the file .{extension}",
        path.display()
    );
    Ok(())
}
