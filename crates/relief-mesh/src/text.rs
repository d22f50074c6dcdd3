//! Text normalisation and the OBJ pre-pass.
//!
//! `tobj` rejects or misreads whole files for reasons that have nothing to do with geometry
//! (a BOM, CR-only line ends, `\` continuations, an empty `usemtl`, a stray non-UTF-8 byte).
//! Every OBJ and MTL text goes through [`logical_lines`] first. The OBJ pre-pass then rewrites
//! the text into a form `tobj` reads faithfully: absolute, validated face indices; no `l`/`p`
//! primitives; no `w` components; and it records, per face, what `tobj` would otherwise hide
//! (which corners had `vt`/`vn`, the smoothing group, the source line).

use std::borrow::Cow;
use std::path::Path;

use crate::error::MeshError;

/// What the text normaliser had to repair (all counts are reported).
#[derive(Debug, Default, Clone)]
pub(crate) struct TextFixes {
    pub bom: bool,
    pub invalid_utf8: bool,
    pub cr_line_ends: usize,
    pub continuations: usize,
}

/// Decodes `bytes` leniently (lossy UTF-8, BOM stripped) and calls `f(line_number, line)` for
/// every logical line: CR, CRLF and LF all end a line, and a line ending in `\` is joined with
/// the next one. `line_number` is 1-based and names the first physical line.
pub(crate) fn logical_lines<E>(
    bytes: &[u8],
    mut f: impl FnMut(usize, &str) -> Result<(), E>,
) -> Result<TextFixes, E> {
    let mut fixes = TextFixes::default();
    let text: Cow<'_, str> = String::from_utf8_lossy(bytes);
    if matches!(text, Cow::Owned(_)) {
        fixes.invalid_utf8 = true;
    }
    let mut s: &str = &text;
    if let Some(rest) = s.strip_prefix('\u{feff}') {
        fixes.bom = true;
        s = rest;
    }
    let bytes = s.as_bytes();
    let mut pos = 0usize;
    let mut line_no = 0usize;
    let mut joined = String::new();
    let mut joined_start = 0usize;
    while pos < bytes.len() {
        line_no += 1;
        let end = bytes[pos..]
            .iter()
            .position(|&b| b == b'\n' || b == b'\r')
            .map_or(bytes.len(), |p| pos + p);
        let line = &s[pos..end];
        // Advance past the line ending.
        pos = end;
        if pos < bytes.len() {
            if bytes[pos] == b'\r' {
                fixes.cr_line_ends += 1;
                pos += 1;
                if pos < bytes.len() && bytes[pos] == b'\n' {
                    pos += 1;
                }
            } else {
                pos += 1;
            }
        }
        let trimmed_end = line.trim_end();
        if let Some(head) = trimmed_end.strip_suffix('\\') {
            if joined.is_empty() {
                joined_start = line_no;
            }
            fixes.continuations += 1;
            joined.push_str(head);
            joined.push(' ');
            continue;
        }
        if joined.is_empty() {
            f(line_no, line)?;
        } else {
            joined.push_str(line);
            f(joined_start, &joined)?;
            joined.clear();
        }
    }
    if !joined.is_empty() {
        f(joined_start, &joined)?;
    }
    Ok(fixes)
}

/// Cuts a `#` comment off a line. A `#` only starts a comment at the start of the line or
/// after whitespace, so `1.#IND` survives to be diagnosed.
pub(crate) fn strip_comment(line: &str) -> &str {
    if !line.contains('#') {
        return line;
    }
    let b = line.as_bytes();
    for (i, &c) in b.iter().enumerate() {
        if c == b'#' && (i == 0 || b[i - 1].is_ascii_whitespace()) {
            return &line[..i];
        }
    }
    line
}

/// What the pre-pass learnt about one face (`f` line), in file order.
#[derive(Debug, Clone, Copy)]
pub(crate) struct FaceInfo {
    /// Smoothing group (`s`), 0 = off.
    pub smoothing: u32,
    /// Every corner had a valid `vt`.
    pub has_vt: bool,
    /// Every corner had a valid `vn`.
    pub has_vn: bool,
}

/// Counters of the pre-pass, all reported.
#[derive(Debug, Default, Clone)]
pub(crate) struct PreStats {
    pub text: TextFixes,
    pub lines_stripped: usize,
    pub points_stripped: usize,
    pub w_components_stripped: usize,
    pub empty_usemtl: usize,
    pub empty_faces: usize,
    pub mixed_vt_faces: usize,
    pub mixed_vn_faces: usize,
    pub bad_vt_refs: usize,
    pub bad_vn_refs: usize,
    pub short_vt_padded: usize,
    pub positions: usize,
    pub texcoords: usize,
    pub normals: usize,
    pub warnings: Vec<String>,
}

/// The rewritten OBJ text plus what `tobj` cannot tell us.
pub(crate) struct PreObj {
    pub text: String,
    pub faces: Vec<FaceInfo>,
    pub stats: PreStats,
}

const MAX_WARNINGS_PER_KIND: usize = 5;

fn push_uint(out: &mut String, mut n: u64) {
    let mut buf = [0u8; 20];
    let mut i = buf.len();
    loop {
        i -= 1;
        buf[i] = b'0' + (n % 10) as u8;
        n /= 10;
        if n == 0 {
            break;
        }
    }
    for &c in &buf[i..] {
        out.push(c as char);
    }
}

/// Resolves one index of a face corner against the number of elements defined so far.
/// Returns the 1-based absolute index, or `None` when it is out of range.
fn resolve(index: i64, count: usize) -> Option<u64> {
    if index > 0 {
        let i = index as u64;
        (i <= count as u64).then_some(i)
    } else if index < 0 {
        let r = count as i64 + index + 1;
        (r >= 1).then_some(r as u64)
    } else {
        None
    }
}

/// Splits an `mtllib` argument into file names: the whole argument if such a file exists,
/// else whitespace-separated names where `\ ` escapes a space.
pub(crate) fn split_mtllib(rest: &str, base_dir: &Path) -> Vec<String> {
    let rest = rest.trim();
    if rest.is_empty() {
        return Vec::new();
    }
    if base_dir.join(rest).is_file() {
        return vec![rest.to_owned()];
    }
    let mut names = Vec::new();
    let mut cur = String::new();
    let mut chars = rest.chars().peekable();
    while let Some(c) = chars.next() {
        if c == '\\' && chars.peek().is_some_and(|n| n.is_whitespace()) {
            if let Some(n) = chars.next() {
                cur.push(n);
            }
        } else if c.is_whitespace() {
            if !cur.is_empty() {
                names.push(std::mem::take(&mut cur));
            }
        } else {
            cur.push(c);
        }
    }
    if !cur.is_empty() {
        names.push(cur);
    }
    names
}

/// Runs the OBJ pre-pass. `path` names the file in errors; `base_dir` is where `mtllib`
/// names are looked up.
pub(crate) fn preprocess_obj(
    bytes: &[u8],
    path: &Path,
    base_dir: &Path,
) -> Result<PreObj, MeshError> {
    let mut out = String::with_capacity(bytes.len() + bytes.len() / 8);
    let mut faces: Vec<FaceInfo> = Vec::new();
    let mut st = PreStats::default();
    let mut smoothing = 0u32;
    // Scratch buffer for the corners of one face: (v, vt, vn), 0 = absent.
    let mut corners: Vec<[u64; 3]> = Vec::with_capacity(8);

    let syntax = |line: usize, message: String| MeshError::Syntax {
        path: path.to_path_buf(),
        line,
        message,
    };

    let fixes = logical_lines(bytes, |line_no, raw| -> Result<(), MeshError> {
        let line = strip_comment(raw).trim();
        if line.is_empty() {
            return Ok(());
        }
        let (key, rest) = match line.find(|c: char| c.is_ascii_whitespace()) {
            Some(i) => (&line[..i], line[i..].trim_start()),
            None => (line, ""),
        };
        match key {
            "v" | "vt" | "vn" => {
                let mut n = 0usize;
                for tok in rest.split_ascii_whitespace() {
                    if tok.contains('#') {
                        return Err(syntax(
                            line_no,
                            format!(
                                "coordinate '{tok}' is not a number (MSVC-style NaN/infinity \
                                 spellings like 1.#IND are not supported)"
                            ),
                        ));
                    }
                    n += 1;
                }
                match key {
                    "v" => {
                        if n < 3 {
                            return Err(syntax(
                                line_no,
                                format!("a position needs 3 numbers, found {n}"),
                            ));
                        }
                        st.positions += 1;
                        if n == 4 {
                            // `v x y z w`: tobj would divide xyz by w; a rational weight has
                            // no meaning for a polygon mesh, so it is dropped.
                            st.w_components_stripped += 1;
                            out.push('v');
                            for tok in rest.split_ascii_whitespace().take(3) {
                                out.push(' ');
                                out.push_str(tok);
                            }
                            out.push('\n');
                            return Ok(());
                        }
                    }
                    "vt" => {
                        if n == 0 {
                            return Err(syntax(
                                line_no,
                                "a texture coordinate needs 2 numbers, found 0".into(),
                            ));
                        }
                        st.texcoords += 1;
                        if n == 1 {
                            st.short_vt_padded += 1;
                            out.push_str(line);
                            out.push_str(" 0\n");
                            return Ok(());
                        }
                    }
                    _ => {
                        if n < 3 {
                            return Err(syntax(
                                line_no,
                                format!("a normal needs 3 numbers, found {n}"),
                            ));
                        }
                        st.normals += 1;
                    }
                }
                out.push_str(line);
                out.push('\n');
            }
            "f" => {
                corners.clear();
                for tok in rest.split_ascii_whitespace() {
                    let mut c = [0u64; 3];
                    for (slot, part) in tok.split('/').enumerate() {
                        if part.is_empty() {
                            continue;
                        }
                        if slot > 2 {
                            return Err(syntax(line_no, format!("bad face corner '{tok}'")));
                        }
                        let idx: i64 = part.parse().map_err(|_| {
                            syntax(
                                line_no,
                                format!("bad face corner '{tok}': '{part}' is not an index"),
                            )
                        })?;
                        if idx == 0 {
                            return Err(syntax(
                                line_no,
                                format!(
                                    "face corner '{tok}' uses index 0 (OBJ indices start at 1)"
                                ),
                            ));
                        }
                        let count = [st.positions, st.texcoords, st.normals][slot];
                        match resolve(idx, count) {
                            Some(a) => c[slot] = a,
                            None if slot == 0 => {
                                return Err(MeshError::IndexOutOfRange {
                                    path: path.to_path_buf(),
                                    line: line_no,
                                    index: idx,
                                    count,
                                });
                            }
                            None => {
                                let (what, counter) = if slot == 1 {
                                    ("texture coordinate", &mut st.bad_vt_refs)
                                } else {
                                    ("normal", &mut st.bad_vn_refs)
                                };
                                *counter += 1;
                                if *counter <= MAX_WARNINGS_PER_KIND {
                                    st.warnings.push(format!(
                                        "line {line_no}: {what} index {idx} out of range ({count} defined); ignored"
                                    ));
                                }
                            }
                        }
                    }
                    if c[0] == 0 {
                        return Err(syntax(
                            line_no,
                            format!("face corner '{tok}' has no position index"),
                        ));
                    }
                    corners.push(c);
                }
                if corners.is_empty() {
                    st.empty_faces += 1;
                    return Ok(());
                }
                let with_vt = corners.iter().filter(|c| c[1] != 0).count();
                let with_vn = corners.iter().filter(|c| c[2] != 0).count();
                let has_vt = with_vt == corners.len();
                let has_vn = with_vn == corners.len();
                if with_vt != 0 && !has_vt {
                    st.mixed_vt_faces += 1;
                }
                if with_vn != 0 && !has_vn {
                    st.mixed_vn_faces += 1;
                }
                out.push('f');
                for c in &corners {
                    out.push(' ');
                    push_uint(&mut out, c[0]);
                    if has_vt {
                        out.push('/');
                        push_uint(&mut out, c[1]);
                    }
                    if has_vn {
                        out.push_str(if has_vt { "/" } else { "//" });
                        push_uint(&mut out, c[2]);
                    }
                }
                out.push('\n');
                faces.push(FaceInfo {
                    smoothing,
                    has_vt,
                    has_vn,
                });
            }
            "l" => st.lines_stripped += 1,
            "p" => st.points_stripped += 1,
            "s" => {
                let arg = rest.split_ascii_whitespace().next().unwrap_or("off");
                smoothing = if arg.eq_ignore_ascii_case("off") {
                    0
                } else {
                    arg.parse::<u32>().unwrap_or(1)
                };
            }
            "usemtl" => {
                if rest.is_empty() {
                    st.empty_usemtl += 1;
                    st.warnings
                        .push(format!("line {line_no}: empty 'usemtl' ignored"));
                } else {
                    out.push_str("usemtl ");
                    out.push_str(rest);
                    out.push('\n');
                }
            }
            "mtllib" => {
                for name in split_mtllib(rest, base_dir) {
                    out.push_str("mtllib ");
                    out.push_str(&name);
                    out.push('\n');
                }
            }
            _ => {
                out.push_str(line);
                out.push('\n');
            }
        }
        Ok(())
    })?;
    st.text = fixes;
    Ok(PreObj {
        text: out,
        faces,
        stats: st,
    })
}

/// Normalises MTL text (same line rules as OBJ, comments stripped, empty lines dropped).
pub(crate) fn normalise_mtl(bytes: &[u8]) -> (String, TextFixes) {
    let mut out = String::with_capacity(bytes.len());
    let fixes = logical_lines::<()>(bytes, |_, raw| {
        let line = strip_comment(raw).trim();
        if !line.is_empty() {
            out.push_str(line);
            out.push('\n');
        }
        Ok(())
    })
    .unwrap_or_default();
    (out, fixes)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lines(bytes: &[u8]) -> (Vec<(usize, String)>, TextFixes) {
        let mut v = Vec::new();
        let f = logical_lines::<()>(bytes, |n, l| {
            v.push((n, l.to_owned()));
            Ok(())
        })
        .unwrap_or_default();
        (v, f)
    }

    #[test]
    fn line_endings_bom_continuations() {
        let (v, f) = lines(b"\xEF\xBB\xBFa\rb\r\nc\\\nd\ne\xFF");
        assert!(f.bom);
        assert!(f.invalid_utf8);
        assert_eq!(f.cr_line_ends, 2);
        assert_eq!(f.continuations, 1);
        let got: Vec<_> = v.iter().map(|(n, l)| (*n, l.as_str())).collect();
        assert_eq!(got, vec![(1, "a"), (2, "b"), (3, "c d"), (5, "e\u{fffd}")]);
    }

    #[test]
    fn comments_keep_msvc_nan() {
        assert_eq!(strip_comment("Ka 0 0 0 # hi"), "Ka 0 0 0 ");
        assert_eq!(strip_comment("v 1.#IND 0 0"), "v 1.#IND 0 0");
        assert_eq!(strip_comment("# all"), "");
    }

    #[test]
    fn mtllib_split() {
        let d = Path::new("/nonexistent-dir");
        assert_eq!(
            split_mtllib("a.mtl  b\\ c.mtl", d),
            vec!["a.mtl", "b c.mtl"]
        );
    }

    #[test]
    fn faces_rewritten_absolute() {
        let p = Path::new("t.obj");
        let pre = preprocess_obj(
            b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf -3/1 -2/1 -1/1\nl 1 2\n",
            p,
            p,
        )
        .expect("valid");
        assert!(pre.text.contains("f 1/1 2/1 3/1\n"), "{}", pre.text);
        assert!(!pre.text.contains("\nl "));
        assert_eq!(pre.stats.lines_stripped, 1);
        assert_eq!(pre.faces.len(), 1);
        assert!(pre.faces[0].has_vt && !pre.faces[0].has_vn);
    }

    #[test]
    fn relative_vt_before_start_is_reported() {
        let p = Path::new("t.obj");
        let pre = preprocess_obj(
            b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/-2 2/-1 3/-1\n",
            p,
            p,
        )
        .expect("valid");
        assert_eq!(pre.stats.bad_vt_refs, 1);
        assert!(!pre.faces[0].has_vt);
        assert_eq!(pre.stats.mixed_vt_faces, 1);
    }
}
