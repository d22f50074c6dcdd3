//! A private runtime directory where the environment gives none.
//!
//! Mesa's Vulkan drivers look for a Wayland display at device creation and print
//! `XDG_RUNTIME_DIR is invalid or not set in the environment` twice per device where the variable
//! is missing or names no private folder (a headless server, a container, `sudo`). The message is
//! harmless, but it is the first thing a new user sees. Where no valid one is set, relief points
//! the variable at a folder of its own (`relief-runtime-UID` in the temporary directory, mode
//! 0700, owned by the user) before anything else runs; a valid one is never replaced, and no
//! other output is hidden.

use std::path::Path;

/// Whether `dir` is a runtime directory the drivers accept: a folder owned by this user that no
/// one else may enter.
#[cfg(unix)]
fn is_private(dir: &Path, uid: u32) -> bool {
    use std::os::unix::fs::{MetadataExt, PermissionsExt};
    std::fs::symlink_metadata(dir)
        .is_ok_and(|m| m.is_dir() && m.uid() == uid && m.permissions().mode() & 0o077 == 0)
}

/// This process's user id, read from a folder it owns by definition.
#[cfg(unix)]
fn current_uid() -> Option<u32> {
    use std::os::unix::fs::MetadataExt;
    std::fs::metadata("/proc/self").ok().map(|m| m.uid())
}

/// Points `XDG_RUNTIME_DIR` at a private folder where it names none (see the module
/// documentation). Call first thing in `main`, before any thread starts.
pub fn ensure_private_runtime_dir() {
    #[cfg(unix)]
    {
        let Some(uid) = current_uid() else { return };
        if std::env::var_os("XDG_RUNTIME_DIR").is_some_and(|dir| is_private(Path::new(&dir), uid)) {
            return;
        }
        let dir = std::env::temp_dir().join(format!("relief-runtime-{uid}"));
        if !is_private(&dir, uid) {
            use std::os::unix::fs::DirBuilderExt;
            // Someone else's folder of that name (or a file) is left alone: no variable then.
            if std::fs::DirBuilder::new().mode(0o700).create(&dir).is_err()
                || !is_private(&dir, uid)
            {
                return;
            }
        }
        // SAFETY: called at the start of `main`, before any thread exists, so no other thread
        // can read the environment while it changes.
        #[allow(unsafe_code)]
        unsafe {
            std::env::set_var("XDG_RUNTIME_DIR", &dir);
        }
    }
}
