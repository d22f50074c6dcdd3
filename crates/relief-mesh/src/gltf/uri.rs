//! glTF URIs: `data:` URIs decoded in place, and relative file names resolved inside the
//! glTF file's folder. Anything else (an absolute path, a `..` step, another scheme such as
//! `http:` or `file:`) is refused, so a downloaded model cannot make relief read files beside
//! or above it.

use std::path::{Path, PathBuf};

use base64::Engine as _;

use crate::MeshError;

/// Where a URI's bytes are.
pub(crate) enum Resolved {
    /// Decoded from a `data:` URI.
    Bytes(Vec<u8>),
    /// A file inside the glTF file's folder (not read yet).
    File(PathBuf),
}

/// The URI as an error message shows it: a `data:` URI only by its head.
pub(crate) fn shown(uri: &str) -> String {
    if uri.len() > 48 {
        let cut = (0..=48)
            .rev()
            .find(|&i| uri.is_char_boundary(i))
            .unwrap_or(0);
        format!("{}…", &uri[..cut])
    } else {
        uri.to_owned()
    }
}

fn has_scheme(uri: &str) -> bool {
    let Some((scheme, _)) = uri.split_once(':') else {
        return false;
    };
    let mut chars = scheme.chars();
    chars.next().is_some_and(|c| c.is_ascii_alphabetic())
        && chars.all(|c| c.is_ascii_alphanumeric() || matches!(c, '+' | '-' | '.'))
}

/// `%XX` escapes decoded (glTF URIs are percent-encoded: a space is `%20`).
fn percent_decode(text: &str) -> Option<String> {
    let bytes = text.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = std::str::from_utf8(bytes.get(i + 1..i + 3)?).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

/// Resolves `uri` of `what` ("buffer 0", "image 2") named by the glTF file at `path`.
pub(crate) fn resolve(path: &Path, what: &str, uri: &str) -> Result<Resolved, MeshError> {
    let fail = |problem: &str| MeshError::GltfUri {
        path: path.to_owned(),
        what: what.to_owned(),
        uri: shown(uri),
        problem: problem.to_owned(),
    };
    if let Some(rest) = uri.strip_prefix("data:") {
        let Some((head, payload)) = rest.split_once(',') else {
            return Err(fail("a data: URI without a comma before its data"));
        };
        if !head.ends_with(";base64") {
            return Err(fail("only base64 data: URIs are read"));
        }
        return base64::engine::general_purpose::STANDARD
            .decode(payload.trim())
            .map(Resolved::Bytes)
            .map_err(|error| fail(&format!("bad base64 data: {error}")));
    }
    if has_scheme(uri) {
        return Err(fail(
            "refused: only relative file names and data: URIs are read",
        ));
    }
    let Some(name) = percent_decode(uri) else {
        return Err(fail("a malformed %-escape"));
    };
    let name = name.replace('\\', "/");
    if name.is_empty() {
        return Err(fail("an empty file name"));
    }
    if name.starts_with('/') {
        return Err(fail(
            "refused: an absolute path (files are read from the glTF file's folder only)",
        ));
    }
    if name.split('/').any(|step| step == "..") {
        return Err(fail(
            "refused: a '..' step leads outside the glTF file's folder",
        ));
    }
    let dir = path.parent().unwrap_or(Path::new(""));
    Ok(Resolved::File(dir.join(name)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn refused(uri: &str) -> String {
        match resolve(Path::new("/models/a.gltf"), "buffer 0", uri) {
            Ok(_) => panic!("{uri} was accepted"),
            Err(error) => error.to_string(),
        }
    }

    #[test]
    fn escapes_absolute_paths_and_schemes_are_refused_by_name() {
        assert!(refused("../secret.bin").contains("'..' step"));
        assert!(refused("a/../../b.bin").contains("'..' step"));
        assert!(refused("..\\b.bin").contains("'..' step"));
        assert!(refused("/etc/passwd").contains("absolute path"));
        assert!(refused("file:///etc/passwd").contains("only relative file names"));
        assert!(refused("http://example.invalid/a.bin").contains("only relative"));
        assert!(refused("data:application/octet-stream,abc").contains("base64"));
        let text = refused("data:application/octet-stream;base64,@@@");
        assert!(
            text.starts_with("/models/a.gltf: buffer 0 \"data:") && text.contains("bad base64"),
            "{text}"
        );
    }

    #[test]
    fn relative_names_and_data_uris_resolve() {
        let at = |uri: &str| match resolve(Path::new("/m/a.gltf"), "image 0", uri) {
            Ok(Resolved::File(file)) => file,
            _ => panic!("{uri}"),
        };
        assert_eq!(at("tex/a%20b.png"), PathBuf::from("/m/tex/a b.png"));
        assert_eq!(at("./c.bin"), PathBuf::from("/m/./c.bin"));
        match resolve(Path::new("a.gltf"), "buffer 0", "data:;base64,AAEC") {
            Ok(Resolved::Bytes(bytes)) => assert_eq!(bytes, [0, 1, 2]),
            _ => panic!("data URI"),
        }
    }
}
