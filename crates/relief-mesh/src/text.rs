//! Text normalisation and the OBJ pre-pass.
//!
//! `tobj` rejects or misreads whole files for reasons that have nothing to do with geometry
//! (a BOM, CR-only line ends, `\` continuations, an empty `usemtl`, a stray non-UTF-8 byte).
//! Every OBJ and MTL text goes through [`logical_lines`] first. The OBJ pre-pass then rewrites
//! the text into a form `tobj` reads faithfully: absolute, validated face indices; no `l`/`p`
//! primitives; no `w` components; and it records, per face, what `tobj` would otherwise hide
//! (which corners had `vt`/`vn`, the smoothing group, the source line).

use std::borrow::Cow;
use std::ops::Range;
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
    let text = decode(bytes, &mut fixes);
    let s = strip_bom(&text, &mut fixes);
    for_each_line(s, &mut fixes, |n, line, _| f(n, line))?;
    Ok(fixes)
}

fn decode<'a>(bytes: &'a [u8], fixes: &mut TextFixes) -> Cow<'a, str> {
    // `from_utf8` has an ASCII fast path that `from_utf8_lossy` lacks; the result is the same.
    match std::str::from_utf8(bytes) {
        Ok(s) => Cow::Borrowed(s),
        Err(_) => {
            fixes.invalid_utf8 = true;
            Cow::Owned(String::from_utf8_lossy(bytes).into_owned())
        }
    }
}

fn strip_bom<'s>(s: &'s str, fixes: &mut TextFixes) -> &'s str {
    match s.strip_prefix('\u{feff}') {
        Some(rest) => {
            fixes.bom = true;
            rest
        }
        None => s,
    }
}

/// The line loop of [`logical_lines`] on decoded text. Besides the line, `f` gets the span of
/// `s` that holds it with its terminator when that span could stand for `line + "\n"` in a
/// rewritten text: the line is a plain slice of `s` ended by LF or by the end of the text
/// (line-based readers such as `tobj` cannot tell a missing final LF apart).
fn for_each_line<E>(
    s: &str,
    fixes: &mut TextFixes,
    mut f: impl FnMut(usize, &str, Option<Range<usize>>) -> Result<(), E>,
) -> Result<(), E> {
    let mut rd = LineReader::new(s);
    while !rd.done() {
        rd.next(fixes, &mut f)?;
    }
    Ok(())
}

/// Reads logical lines one at a time, so a caller can skip over simple lines itself (moving
/// `pos` on and counting them in `line_no`) between calls.
struct LineReader<'s> {
    s: &'s str,
    /// Start of the next physical line.
    pos: usize,
    /// Physical lines read so far.
    line_no: usize,
    // Without CRs, the end of a line is the next LF, which `find` locates with `memchr`.
    has_cr: bool,
    joined: String,
}

impl<'s> LineReader<'s> {
    fn new(s: &'s str) -> Self {
        LineReader {
            s,
            pos: 0,
            line_no: 0,
            has_cr: s.as_bytes().contains(&b'\r'),
            joined: String::new(),
        }
    }

    fn done(&self) -> bool {
        self.pos >= self.s.len()
    }

    /// Reads the next logical line (joining continuations) and hands it to `f`.
    fn next<E>(
        &mut self,
        fixes: &mut TextFixes,
        f: impl FnOnce(usize, &str, Option<Range<usize>>) -> Result<(), E>,
    ) -> Result<(), E> {
        let s = self.s;
        let bytes = s.as_bytes();
        let mut joined_start = 0usize;
        self.joined.clear();
        while self.pos < bytes.len() {
            self.line_no += 1;
            let start = self.pos;
            let pos = start;
            let end = if self.has_cr {
                bytes[pos..]
                    .iter()
                    .position(|&b| b == b'\n' || b == b'\r')
                    .map_or(bytes.len(), |p| pos + p)
            } else {
                s[pos..].find('\n').map_or(bytes.len(), |p| pos + p)
            };
            let line = &s[pos..end];
            // Advance past the line ending.
            let mut pos = end;
            let mut plain_end = true;
            if pos < bytes.len() {
                if bytes[pos] == b'\r' {
                    fixes.cr_line_ends += 1;
                    plain_end = false;
                    pos += 1;
                    if pos < bytes.len() && bytes[pos] == b'\n' {
                        pos += 1;
                    }
                } else {
                    pos += 1;
                }
            }
            self.pos = pos;
            let trimmed_end = line.trim_end();
            if let Some(head) = trimmed_end.strip_suffix('\\') {
                if self.joined.is_empty() {
                    joined_start = self.line_no;
                }
                fixes.continuations += 1;
                self.joined.push_str(head);
                self.joined.push(' ');
                continue;
            }
            if self.joined.is_empty() {
                return f(self.line_no, line, plain_end.then_some(start..pos));
            }
            self.joined.push_str(line);
            return f(joined_start, &self.joined, None);
        }
        if !self.joined.is_empty() {
            return f(joined_start, &self.joined, None);
        }
        Ok(())
    }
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
struct Emit<'s> {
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
    fn keep(&mut self, span: Range<usize>) {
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

const C_BAD: u8 = 0;
const C_LF: u8 = 1;
const C_BLANK: u8 = 2;
const C_TOKEN: u8 = 3;

/// Byte classes for [`Pre::fast_line`]: a byte that could need a diagnostic or a rewrite
/// (`#`, `\`, CR, other controls, non-ASCII) is `C_BAD` and sends the line to the general code.
static CLASS: [u8; 256] = {
    let mut t = [C_BAD; 256];
    let mut b = 0x21;
    while b < 0x7f {
        t[b] = C_TOKEN;
        b += 1;
    }
    t[b'#' as usize] = C_BAD;
    t[b'\\' as usize] = C_BAD;
    t[b' ' as usize] = C_BLANK;
    t[b'\t' as usize] = C_BLANK;
    t[b'\n' as usize] = C_LF;
    t
};

/// Number of whitespace-separated tokens (as `split_ascii_whitespace` counts them).
fn count_tokens(s: &[u8]) -> usize {
    let mut n = 0;
    let mut in_tok = false;
    for &b in s {
        let ws = b.is_ascii_whitespace();
        n += usize::from(!ws && !in_tok);
        in_tok = !ws;
    }
    n
}

/// What [`fast_face`] learnt beyond the corners.
struct FastFace {
    /// The line could be the canonical form: single spaces between corners, and every corner
    /// written with the same parts and slashes (see [`slashes_for`]).
    shape: Option<(u32, u8)>,
}

/// The slashes a canonical corner with parts `mask` (1 = v, 2 = vt, 4 = vn) has.
fn slashes_for(mask: u8) -> u32 {
    if mask & 4 != 0 {
        2
    } else if mask & 2 != 0 {
        1
    } else {
        0
    }
}

/// Parses the corners of an `f` line when they are all plain, in range, absolute indices
/// without leading zeros. Anything else (relative or zero indices, signs, other characters,
/// out-of-range references, a 4th index) gives `None`, and the caller's general parser
/// handles the line with its diagnostics. On `Some`, `corners` holds what the general
/// parser would have produced.
fn fast_face(rest: &[u8], counts: [usize; 3], corners: &mut Vec<[u64; 3]>) -> Option<FastFace> {
    corners.clear();
    let mut shape: Option<(u32, u8)> = None;
    let mut uniform = true;
    let mut i = 0;
    let n = rest.len();
    let mut first = true;
    while i < n {
        // Separator run.
        let ws_start = i;
        while i < n && rest[i].is_ascii_whitespace() {
            i += 1;
        }
        if i == n {
            break;
        }
        let single_space = i - ws_start == 1 && rest[ws_start] == b' ';
        if !first && !single_space {
            uniform = false;
        }
        first = false;
        let mut c = [0u64; 3];
        let mut slot = 0usize;
        let mut slashes = 0u32;
        let mut mask = 0u8;
        loop {
            let d0 = i;
            let mut v = 0u64;
            while i < n && rest[i].is_ascii_digit() {
                v = v * 10 + u64::from(rest[i] - b'0');
                i += 1;
                if i - d0 > 18 {
                    return None;
                }
            }
            if i > d0 {
                if slot > 2 || rest[d0] == b'0' || v > counts[slot] as u64 {
                    return None;
                }
                c[slot] = v;
                mask |= 1 << slot;
            }
            if i < n && rest[i] == b'/' {
                i += 1;
                slot += 1;
                slashes += 1;
                continue;
            }
            if i < n && !rest[i].is_ascii_whitespace() {
                return None;
            }
            break;
        }
        if c[0] == 0 {
            return None;
        }
        corners.push(c);
        match shape {
            None => shape = Some((slashes, mask)),
            Some(s) if s != (slashes, mask) => uniform = false,
            Some(_) => {}
        }
    }
    Some(FastFace {
        shape: shape.filter(|&(sl, m)| uniform && sl == slashes_for(m)),
    })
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
pub(crate) fn preprocess_obj<'a>(
    bytes: &'a [u8],
    path: &Path,
    base_dir: &Path,
) -> Result<PreObj<'a>, MeshError> {
    preprocess(bytes, path, base_dir, true)
}

/// `fast = false` turns off the verbatim copies and the happy-path parsers, leaving the
/// general code alone; tests compare the two.
fn preprocess<'a>(
    bytes: &'a [u8],
    path: &Path,
    base_dir: &Path,
    fast: bool,
) -> Result<PreObj<'a>, MeshError> {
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
struct Pre<'s, 'p> {
    em: Emit<'s>,
    faces: Vec<FaceInfo>,
    st: PreStats,
    /// Current smoothing group.
    smoothing: u32,
    /// Scratch buffer for the corners of one face: (v, vt, vn), 0 = absent.
    corners: Vec<[u64; 3]>,
    path: &'p Path,
    base_dir: &'p Path,
    fast: bool,
}

impl Pre<'_, '_> {
    /// Handles the physical line at `pos` when it is a `v`/`vt`/`vn`/`f` line that goes
    /// through unchanged (LF-terminated, no comment, CR, continuation, tab-free faces, no
    /// leading or trailing blanks, nothing to diagnose) and returns where the next line
    /// starts. Anything else is left to [`Pre::line`]: `None`, with nothing changed.
    fn fast_line(&mut self, bytes: &[u8], pos: usize) -> Option<usize> {
        let rest = bytes.get(pos..)?;
        match rest {
            [b'v', b' ', ..] => self.fast_vertex(rest, 2, 0),
            [b'v', b't', b' ', ..] => self.fast_vertex(rest, 3, 1),
            [b'v', b'n', b' ', ..] => self.fast_vertex(rest, 3, 2),
            [b'f', b' ', ..] => self.fast_face_line(rest),
            _ => None,
        }
        .map(|n| {
            self.em.keep(pos..pos + n);
            pos + n
        })
    }

    /// `kind`: 0 = `v`, 1 = `vt`, 2 = `vn`; `line` starts with the key and one space.
    fn fast_vertex(&mut self, line: &[u8], key_len: usize, kind: u8) -> Option<usize> {
        let mut n = 0usize;
        let mut in_tok = false;
        let mut len = line.len();
        for (i, &b) in line.iter().enumerate().skip(key_len) {
            match CLASS[usize::from(b)] {
                C_LF => {
                    len = i + 1;
                    break;
                }
                C_BLANK => in_tok = false,
                C_BAD => return None,
                _ => {
                    n += usize::from(!in_tok);
                    in_tok = true;
                }
            }
        }
        // A trailing blank would be trimmed off, so the line would not go through as it is.
        if !in_tok {
            return None;
        }
        match kind {
            0 if n >= 3 && n != 4 => self.st.positions += 1,
            1 if n >= 2 => self.st.texcoords += 1,
            2 if n >= 3 => self.st.normals += 1,
            _ => return None,
        }
        Some(len)
    }

    /// A canonical face line (see [`fast_face`]) with single spaces; `line` starts with `f `.
    fn fast_face_line(&mut self, line: &[u8]) -> Option<usize> {
        let counts = [self.st.positions, self.st.texcoords, self.st.normals];
        let mut i = 2;
        let mut shape: Option<(u32, u8)> = None;
        loop {
            let mut slot = 0usize;
            let mut slashes = 0u32;
            let mut mask = 0u8;
            loop {
                let d0 = i;
                let mut v = 0u64;
                while let Some(&b) = line.get(i)
                    && b.is_ascii_digit()
                {
                    v = v.wrapping_mul(10).wrapping_add(u64::from(b - b'0'));
                    i += 1;
                }
                if i > d0 {
                    // Up to 18 digits cannot have wrapped.
                    if i - d0 > 18 || slot > 2 || line[d0] == b'0' || v > counts[slot] as u64 {
                        return None;
                    }
                    mask |= 1 << slot;
                }
                if line.get(i) == Some(&b'/') {
                    i += 1;
                    slot += 1;
                    slashes += 1;
                    continue;
                }
                break;
            }
            if mask & 1 == 0 {
                return None;
            }
            match shape {
                None => shape = Some((slashes, mask)),
                Some(sh) if sh != (slashes, mask) => return None,
                Some(_) => {}
            }
            match line.get(i) {
                Some(b' ') if line.get(i + 1).is_some_and(u8::is_ascii_digit) => i += 1,
                Some(b'\n') => {
                    i += 1;
                    break;
                }
                None => break,
                _ => return None,
            }
        }
        let (slashes, mask) = shape?;
        if slashes != slashes_for(mask) {
            return None;
        }
        self.faces.push(FaceInfo {
            smoothing: self.smoothing,
            has_vt: mask & 2 != 0,
            has_vn: mask & 4 != 0,
        });
        Some(i)
    }

    /// The general handling of one logical line.
    fn line(
        &mut self,
        line_no: usize,
        raw: &str,
        span: Option<Range<usize>>,
    ) -> Result<(), MeshError> {
        let path = self.path;
        let syntax = |line: usize, message: String| MeshError::Syntax {
            path: path.to_path_buf(),
            line,
            message,
        };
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
        match key {
            "v" | "vt" | "vn" => {
                let n = if self.fast && !has_hash {
                    count_tokens(rest.as_bytes())
                } else {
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
                    n
                };
                match key {
                    "v" => {
                        if n < 3 {
                            return Err(syntax(
                                line_no,
                                format!("a position needs 3 numbers, found {n}"),
                            ));
                        }
                        self.st.positions += 1;
                        if n == 4 {
                            // `v x y z w`: tobj would divide xyz by w; a rational weight has
                            // no meaning for a polygon mesh, so it is dropped.
                            self.st.w_components_stripped += 1;
                            let out = self.em.buf();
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
                        self.st.texcoords += 1;
                        if n == 1 {
                            self.st.short_vt_padded += 1;
                            let out = self.em.buf();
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
                        self.st.normals += 1;
                    }
                }
                self.em.line(span, raw, line);
            }
            "f" => {
                let counts = [self.st.positions, self.st.texcoords, self.st.normals];
                let quick = if self.fast {
                    fast_face(rest.as_bytes(), counts, &mut self.corners)
                } else {
                    None
                };
                if quick.is_none() {
                    parse_face(rest, counts, line_no, path, &mut self.st, &mut self.corners)?;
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
                    && line.len() == raw.len()
                    && line.len() == rest.len() + 2
                    && line.as_bytes()[1] == b' ';
                match span {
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
            }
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
            "usemtl" => {
                if rest.is_empty() {
                    self.st.empty_usemtl += 1;
                    self.st
                        .warnings
                        .push(format!("line {line_no}: empty 'usemtl' ignored"));
                } else {
                    let canonical = line.len() == raw.len()
                        && line.len() == rest.len() + 7
                        && line.as_bytes()[6] == b' ';
                    match span {
                        Some(sp) if canonical => self.em.keep(sp),
                        _ => {
                            let out = self.em.buf();
                            out.push_str("usemtl ");
                            out.push_str(rest);
                            out.push('\n');
                        }
                    }
                }
            }
            "mtllib" => {
                let names = split_mtllib(rest, self.base_dir);
                if let [name] = names.as_slice() {
                    self.em.text(span, raw, &format!("mtllib {name}"));
                } else {
                    let out = self.em.buf();
                    for name in names {
                        out.push_str("mtllib ");
                        out.push_str(&name);
                        out.push('\n');
                    }
                }
            }
            _ => self.em.line(span, raw, line),
        }
        Ok(())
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

    /// The fast paths must give exactly what the general code gives (the text may only lack
    /// the final LF, which line readers cannot see).
    fn same_as_general(bytes: &[u8]) {
        let p = Path::new("/nonexistent/t.obj");
        let d = Path::new("/nonexistent");
        let show = |r: Result<PreObj<'_>, MeshError>| match r {
            Ok(pre) => {
                let mut text = pre.text.into_owned();
                if !text.is_empty() && !text.ends_with('\n') {
                    text.push('\n');
                }
                format!("{text}\n{:?}\n{:?}", pre.faces, pre.stats)
            }
            Err(e) => format!("error: {e}"),
        };
        let fast = show(preprocess(bytes, p, d, true));
        let general = show(preprocess(bytes, p, d, false));
        assert_eq!(fast, general, "input: {:?}", String::from_utf8_lossy(bytes));
    }

    #[test]
    fn fast_paths_match_general_code_on_edge_cases() {
        for text in [
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\r\n",
            "# c\nv 0 0 0\nv 1 0 0\nv 0 1 0\n\nf 1 2 3\n",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\nf 1/1/1 2/1/1 3/1/1\n",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\nf 1//1 2//1 3//1\n",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/1\nf 1/1/ 2/1/ 3/1/\n",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3\nf 1//1 2 3\n",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/2 2/1 3/1\n",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 01 2 3\nf 1  2 3\nf 1\t2 3\nf\t1 2 3\n",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3 \nf  1 2 3\n f 1 2 3\nf 1 2 3 # c\n",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\nf +1 2 3\n",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 0\n",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/1/1/1 2 3\n",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/// 2 3\nf /1 2 3\nf 1 2 x\n",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 99999999999999999999 2 3\n",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1234567890123456789 2 3\n",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\\\n 1\nf\n",
            "v 0 0 0 1\nv 1 0 0\nv 0 1 0\nvt 0\nvt 0 0 0\nl 1 2\np 1\ns 1\nf 1 2 3\n",
            "v 1.#IND 0 0\n",
            "v 1 2\n",
            "vn 1 2\n",
            "vt\n",
            "v 0 0 0 # x#\nv  1 0 0\nv\t0 1 0\nf 1 2 3\n",
            "mtllib a.mtl\nusemtl m\nusemtl  m\nusemtl\tm\nusemtl\nmtllib a b\nmtllib\n",
            "o x\ng  y\no z \n",
            "\u{feff}v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
            "v 0 0 0\t\nv 1 0 0 \nv 0\t1 0\nv 1 1 0 0 0 1\nv 2 2\x0c0\nvt 1\nvn 0 0\nf 1 2 3 4\n",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\\\nf 1 2 3\n f 1 2 3\nf 3 2 1\n",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/1 \nf 1/1 2/1 3/1/\nf 1/1 2/1  3/1\n",
            "\n\n",
            "",
        ] {
            same_as_general(text.as_bytes());
        }
        same_as_general(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\no \xff\n");
    }

    #[test]
    fn fast_paths_match_general_code_on_test_data() {
        fn walk(d: &Path, out: &mut Vec<std::path::PathBuf>) {
            let Ok(rd) = std::fs::read_dir(d) else { return };
            for e in rd.flatten() {
                let p = e.path();
                if p.is_dir() {
                    walk(&p, out);
                } else if p.extension().is_some_and(|x| x.eq_ignore_ascii_case("obj")) {
                    out.push(p);
                }
            }
        }
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/testdata");
        let mut files = Vec::new();
        walk(&root, &mut files);
        for f in files {
            if let Ok(bytes) = std::fs::read(&f) {
                same_as_general(&bytes);
            }
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig { cases: 512, ..Default::default() })]
        #[test]
        fn fast_paths_match_general_code_on_random_lines(
            lines in proptest::collection::vec(
                proptest::sample::select(vec![
                    "v 0 0 0", "v 1 0 0 1", "vt 0 0", "vt 1", "vn 0 0 1", "f 1 2 3",
                    "f 1/1 2/2 3/3", "f 1/1/1 2/2/2 3/3/3", "f 1//1 2//2 3//3", "f 1/1/1 2 3",
                    "f -1 -2 -3", "f 1/-1 2/1 3/1", "f 1  2 3", "f 1 2 3 # c", "# c", "",
                    "s 1", "s off", "usemtl m", "l 1 2", "f 4 5 6", "f 1/1/ 2/2/ 3/3/",
                    "o obj", "f 10 2 3", "f 1/9 2/1 3/1", "f 1//9 2//1 3//1", " v 0 1 0",
                ]),
                0..24,
            ),
            ends in proptest::collection::vec(proptest::sample::select(vec!["\n", "\r\n", "\r", " \\\n"]), 24),
            last_end in proptest::prelude::any::<bool>(),
        ) {
            let mut text = String::new();
            for (i, l) in lines.iter().enumerate() {
                text.push_str(l);
                if i + 1 < lines.len() || last_end {
                    text.push_str(ends[i]);
                }
            }
            same_as_general(text.as_bytes());
        }
    }
}
