//! The OBJ pre-pass (the general code, with a diagnostic for every problem) and the MTL
//! normalisation.

use std::borrow::Cow;
use std::ops::Range;
use std::path::Path;

use super::face::fast_face;
use super::lines::{LineReader, TextFixes, decode, logical_lines, strip_bom, strip_comment};
use crate::error::MeshError;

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

/// The rewritten OBJ text plus what `tobj` cannot tell us. The text borrows the input when
/// no line needed rewriting.
pub(crate) struct PreObj<'a> {
    pub text: Cow<'a, str>,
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
    if let Ok(digits) = std::str::from_utf8(&buf[i..]) {
        out.push_str(digits);
    }
}

/// Builds the pre-pass output. Most lines of a typical file come out exactly as they went in,
/// so runs of such lines are remembered as spans of the source and copied in one go, and a
/// file with nothing to rewrite is not copied at all.
pub(super) struct Emit<'s> {
    src: &'s str,
    out: Option<String>,
    run: Range<usize>,
}

impl<'s> Emit<'s> {
    fn new(src: &'s str) -> Self {
        Emit {
            src,
            out: None,
            run: 0..0,
        }
    }

    /// The source span (a line and its terminator) goes to the output unchanged.
    pub(super) fn keep(&mut self, span: Range<usize>) {
        if self.run.is_empty() {
            self.run = span;
        } else if self.run.end == span.start {
            self.run.end = span.end;
        } else {
            self.flush();
            self.run = span;
        }
    }

    fn flush(&mut self) {
        if self.run.is_empty() {
            return;
        }
        let src = self.src;
        let run = std::mem::replace(&mut self.run, 0..0);
        self.out
            .get_or_insert_with(|| String::with_capacity(src.len() + src.len() / 8))
            .push_str(src.get(run).unwrap_or_default());
    }

    /// The buffer to write a rewritten line into (after everything kept so far).
    fn buf(&mut self) -> &mut String {
        self.flush();
        let cap = self.src.len() + self.src.len() / 8;
        self.out.get_or_insert_with(|| String::with_capacity(cap))
    }

    /// Writes `line` + LF, or keeps the source when that is what it holds already (`line` is
    /// a trimmed slice of `raw`, so equal lengths mean equal text).
    fn line(&mut self, span: Option<Range<usize>>, raw: &str, line: &str) {
        match span {
            Some(sp) if line.len() == raw.len() => self.keep(sp),
            _ => {
                let b = self.buf();
                b.push_str(line);
                b.push('\n');
            }
        }
    }

    /// Writes `text` + LF, or keeps the source when `raw` is exactly `text`.
    fn text(&mut self, span: Option<Range<usize>>, raw: &str, text: &str) {
        match span {
            Some(sp) if raw == text => self.keep(sp),
            _ => {
                let b = self.buf();
                b.push_str(text);
                b.push('\n');
            }
        }
    }

    fn finish(mut self) -> Cow<'s, str> {
        match self.out {
            None => Cow::Borrowed(self.src.get(self.run).unwrap_or_default()),
            Some(_) => {
                self.flush();
                Cow::Owned(self.out.unwrap_or_default())
            }
        }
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
pub(super) fn split_mtllib(rest: &str, base_dir: &Path) -> Vec<String> {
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
pub(crate) fn preprocess_obj<'a>(
    bytes: &'a [u8],
    path: &Path,
    base_dir: &Path,
) -> Result<PreObj<'a>, MeshError> {
    preprocess(bytes, path, base_dir, true)
}

/// `fast = false` turns off the verbatim copies and the happy-path parsers, leaving the
/// general code alone; tests compare the two.
pub(super) fn preprocess<'a>(
    bytes: &'a [u8],
    path: &Path,
    base_dir: &Path,
    fast: bool,
) -> Result<PreObj<'a>, MeshError> {
    check_encoding(bytes, path)?;
    let mut fixes = TextFixes::default();
    match decode(bytes, &mut fixes) {
        Cow::Borrowed(s) => preprocess_str(s, fixes, path, base_dir, fast),
        Cow::Owned(s) => {
            let p = preprocess_str(&s, fixes, path, base_dir, fast)?;
            Ok(PreObj {
                text: Cow::Owned(p.text.into_owned()),
                faces: p.faces,
                stats: p.stats,
            })
        }
    }
}

/// Refuses what is not 8-bit text, saying what it is: UTF-16 (by its byte-order mark, or by
/// NUL bytes in every other position), or binary data (a NUL byte, reported at its own line and
/// column). Lossy decoding would otherwise turn these into "no faces" or a bad-index message.
fn check_encoding(bytes: &[u8], path: &Path) -> Result<(), MeshError> {
    let utf16_hint =
        "the file is UTF-16 text; convert it to UTF-8 (for example `iconv -f UTF-16 -t UTF-8`)";
    let head = &bytes[..bytes.len().min(512)];
    let bom16 = head.starts_with(&[0xFF, 0xFE]) || head.starts_with(&[0xFE, 0xFF]);
    let pairs = head.len() / 2;
    let odd_nuls = head.iter().skip(1).step_by(2).filter(|&&b| b == 0).count();
    let even_nuls = head.iter().step_by(2).filter(|&&b| b == 0).count();
    if bom16 || (pairs >= 4 && (odd_nuls * 10 >= pairs * 9 || even_nuls * 10 >= pairs * 9)) {
        return Err(MeshError::Syntax {
            path: path.to_owned(),
            line: 1,
            message: utf16_hint.to_owned(),
        });
    }
    if let Some(at) = bytes.iter().position(|&b| b == 0) {
        let line = bytes[..at].iter().filter(|&&b| b == b'\n').count() + 1;
        let column = at
            - bytes[..at]
                .iter()
                .rposition(|&b| b == b'\n')
                .map_or(0, |p| p + 1)
            + 1;
        return Err(MeshError::Syntax {
            path: path.to_owned(),
            line,
            message: format!(
                "a NUL byte at column {column}: the file holds binary data, not OBJ text"
            ),
        });
    }
    Ok(())
}

fn preprocess_str<'s>(
    text: &'s str,
    mut fixes: TextFixes,
    path: &Path,
    base_dir: &Path,
    fast: bool,
) -> Result<PreObj<'s>, MeshError> {
    let src = strip_bom(text, &mut fixes);
    let mut pre = Pre {
        em: Emit::new(src),
        faces: Vec::new(),
        st: PreStats::default(),
        smoothing: 0,
        corners: Vec::with_capacity(8),
        path,
        base_dir,
        fast,
    };
    let mut rd = LineReader::new(src);
    while !rd.done() {
        if fast {
            while let Some(next) = pre.fast_line(src.as_bytes(), rd.pos) {
                rd.pos = next;
                rd.line_no += 1;
            }
            if rd.done() {
                break;
            }
        }
        rd.next(&mut fixes, |n, raw, span| pre.line(n, raw, span))?;
    }
    pre.st.text = fixes;
    Ok(PreObj {
        text: pre.em.finish(),
        faces: pre.faces,
        stats: pre.st,
    })
}

/// The state of the OBJ pre-pass.
pub(super) struct Pre<'s, 'p> {
    pub(super) em: Emit<'s>,
    pub(super) faces: Vec<FaceInfo>,
    pub(super) st: PreStats,
    /// Current smoothing group.
    pub(super) smoothing: u32,
    /// Scratch buffer for the corners of one face: (v, vt, vn), 0 = absent.
    corners: Vec<[u64; 3]>,
    path: &'p Path,
    base_dir: &'p Path,
    fast: bool,
}

/// One logical line as the general code sees it: `raw` as read, `line` without its comment and
/// outer blanks, `key` and `rest` split at the first blank, and where `raw` lies in the input
/// when the fast path may keep it as it is.
struct Logical<'l> {
    no: usize,
    raw: &'l str,
    line: &'l str,
    key: &'l str,
    rest: &'l str,
    span: Option<Range<usize>>,
}

impl Pre<'_, '_> {
    fn syntax(&self, line: usize, message: String) -> MeshError {
        MeshError::Syntax {
            path: self.path.to_path_buf(),
            line,
            message,
        }
    }

    /// The general handling of one logical line.
    fn line(
        &mut self,
        line_no: usize,
        raw: &str,
        span: Option<Range<usize>>,
    ) -> Result<(), MeshError> {
        let span = if self.fast { span } else { None };
        let has_hash = raw.as_bytes().contains(&b'#');
        let line = if has_hash { strip_comment(raw) } else { raw }.trim();
        if line.is_empty() {
            return Ok(());
        }
        let (key, rest) = match line.bytes().position(|c| c.is_ascii_whitespace()) {
            Some(i) => (&line[..i], line[i..].trim_start()),
            None => (line, ""),
        };
        let l = Logical {
            no: line_no,
            raw,
            line,
            key,
            rest,
            span,
        };
        match key {
            "v" | "vt" | "vn" => self.vertex_line(l)?,
            "f" => self.face_line(l)?,
            "l" => self.st.lines_stripped += 1,
            "p" => self.st.points_stripped += 1,
            "s" => {
                let arg = rest.split_ascii_whitespace().next().unwrap_or("off");
                self.smoothing = if arg.eq_ignore_ascii_case("off") {
                    0
                } else {
                    arg.parse::<u32>().unwrap_or(1)
                };
            }
            "usemtl" => self.usemtl_line(l),
            "mtllib" => self.mtllib_line(l),
            _ => self.em.line(l.span, raw, line),
        }
        Ok(())
    }

    /// How many numbers a `v`/`vt`/`vn` line has, refusing one that is not a number.
    fn coordinates(&self, l: &Logical<'_>) -> Result<usize, MeshError> {
        let mut n = 0usize;
        for tok in l.rest.split_ascii_whitespace() {
            if !tok.contains('#') && tok.parse::<f32>().is_err() {
                // tobj would say "position parse error", naming no line.
                return Err(self.syntax(l.no, format!("coordinate '{tok}' is not a number")));
            }
            if tok.contains('#') {
                return Err(self.syntax(
                    l.no,
                    format!(
                        "coordinate '{tok}' is not a number (MSVC-style NaN/infinity \
                     spellings like 1.#IND are not supported)"
                    ),
                ));
            }
            n += 1;
        }
        Ok(n)
    }

    /// A `v`, `vt` or `vn` line: counted, checked, and rewritten where tobj would misread it.
    fn vertex_line(&mut self, l: Logical<'_>) -> Result<(), MeshError> {
        let n = self.coordinates(&l)?;
        match l.key {
            "v" => {
                if n < 3 {
                    return Err(self.syntax(l.no, format!("a position needs 3 numbers, found {n}")));
                }
                if n == 5 || n > 6 {
                    // tobj would call this a "color parse error", naming no line.
                    return Err(self.syntax(
                        l.no,
                        format!(
                            "a position takes 3 numbers (x y z), 4 (x y z w) or 6 (x y z r g b), found {n}"
                        ),
                    ));
                }
                self.st.positions += 1;
                if n == 4 {
                    // `v x y z w`: tobj would divide xyz by w; a rational weight has
                    // no meaning for a polygon mesh, so it is dropped.
                    self.st.w_components_stripped += 1;
                    let out = self.em.buf();
                    out.push('v');
                    for tok in l.rest.split_ascii_whitespace().take(3) {
                        out.push(' ');
                        out.push_str(tok);
                    }
                    out.push('\n');
                    return Ok(());
                }
            }
            "vt" => {
                if n == 0 {
                    return Err(
                        self.syntax(l.no, "a texture coordinate needs 2 numbers, found 0".into())
                    );
                }
                self.st.texcoords += 1;
                if n == 1 {
                    self.st.short_vt_padded += 1;
                    let out = self.em.buf();
                    out.push_str(l.line);
                    out.push_str(" 0\n");
                    return Ok(());
                }
            }
            _ => {
                if n < 3 {
                    return Err(self.syntax(l.no, format!("a normal needs 3 numbers, found {n}")));
                }
                self.st.normals += 1;
            }
        }
        self.em.line(l.span, l.raw, l.line);
        Ok(())
    }

    /// An `f` line: its corners validated and written absolute, and what tobj would hide about
    /// the face recorded.
    fn face_line(&mut self, l: Logical<'_>) -> Result<(), MeshError> {
        let counts = [self.st.positions, self.st.texcoords, self.st.normals];
        let quick = if self.fast {
            fast_face(l.rest.as_bytes(), counts, &mut self.corners)
        } else {
            None
        };
        if quick.is_none() {
            parse_face(
                l.rest,
                counts,
                l.no,
                self.path,
                &mut self.st,
                &mut self.corners,
            )?;
        }
        if self.corners.is_empty() {
            self.st.empty_faces += 1;
            return Ok(());
        }
        let with_vt = self.corners.iter().filter(|c| c[1] != 0).count();
        let with_vn = self.corners.iter().filter(|c| c[2] != 0).count();
        let has_vt = with_vt == self.corners.len();
        let has_vn = with_vn == self.corners.len();
        if with_vt != 0 && !has_vt {
            self.st.mixed_vt_faces += 1;
        }
        if with_vn != 0 && !has_vn {
            self.st.mixed_vn_faces += 1;
        }
        // The canonical form is `f` and the corners, one space apart: a line already
        // in it goes through as it is.
        let canonical = quick.is_some_and(|q| q.shape.is_some())
            && l.line.len() == l.raw.len()
            && l.line.len() == l.rest.len() + 2
            && l.line.as_bytes()[1] == b' ';
        match l.span {
            Some(sp) if canonical => self.em.keep(sp),
            _ => {
                let out = self.em.buf();
                out.push('f');
                for c in &self.corners {
                    out.push(' ');
                    push_uint(out, c[0]);
                    if has_vt {
                        out.push('/');
                        push_uint(out, c[1]);
                    }
                    if has_vn {
                        out.push_str(if has_vt { "/" } else { "//" });
                        push_uint(out, c[2]);
                    }
                }
                out.push('\n');
            }
        }
        self.faces.push(FaceInfo {
            smoothing: self.smoothing,
            has_vt,
            has_vn,
        });
        Ok(())
    }

    /// A `usemtl` line: an empty one is dropped with a warning (tobj would refuse the file).
    fn usemtl_line(&mut self, l: Logical<'_>) {
        if l.rest.is_empty() {
            self.st.empty_usemtl += 1;
            self.st
                .warnings
                .push(format!("line {}: empty 'usemtl' ignored", l.no));
            return;
        }
        let canonical = l.line.len() == l.raw.len()
            && l.line.len() == l.rest.len() + 7
            && l.line.as_bytes()[6] == b' ';
        match l.span {
            Some(sp) if canonical => self.em.keep(sp),
            _ => {
                let out = self.em.buf();
                out.push_str("usemtl ");
                out.push_str(l.rest);
                out.push('\n');
            }
        }
    }

    /// An `mtllib` line: one `mtllib` per library, so names with spaces survive tobj.
    fn mtllib_line(&mut self, l: Logical<'_>) {
        let names = split_mtllib(l.rest, self.base_dir);
        if let [name] = names.as_slice() {
            self.em.text(l.span, l.raw, &format!("mtllib {name}"));
        } else {
            let out = self.em.buf();
            for name in names {
                out.push_str("mtllib ");
                out.push_str(&name);
                out.push('\n');
            }
        }
    }
}

/// The general corner parser of an `f` line: validates every index and resolves relative
/// ones, with a diagnostic for each kind of problem.
fn parse_face(
    rest: &str,
    counts: [usize; 3],
    line_no: usize,
    path: &Path,
    st: &mut PreStats,
    corners: &mut Vec<[u64; 3]>,
) -> Result<(), MeshError> {
    let syntax = |message: String| MeshError::Syntax {
        path: path.to_path_buf(),
        line: line_no,
        message,
    };
    corners.clear();
    for tok in rest.split_ascii_whitespace() {
        let mut c = [0u64; 3];
        for (slot, part) in tok.split('/').enumerate() {
            if part.is_empty() {
                continue;
            }
            if slot > 2 {
                return Err(syntax(format!("bad face corner '{tok}'")));
            }
            let idx: i64 = part.parse().map_err(|_| {
                syntax(format!("bad face corner '{tok}': '{part}' is not an index"))
            })?;
            if idx == 0 {
                return Err(syntax(format!(
                    "face corner '{tok}' uses index 0 (OBJ indices start at 1)"
                )));
            }
            let count = counts[slot];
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
            return Err(syntax(format!("face corner '{tok}' has no position index")));
        }
        corners.push(c);
    }
    Ok(())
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
