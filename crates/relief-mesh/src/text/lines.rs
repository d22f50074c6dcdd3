//! Decoding (lossy UTF-8, BOM) and logical lines (CR/CRLF/LF ends, `\` continuations), and
//! `#` comments.

use std::borrow::Cow;
use std::ops::Range;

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
pub(super) fn logical_lines<E>(
    bytes: &[u8],
    mut f: impl FnMut(usize, &str) -> Result<(), E>,
) -> Result<TextFixes, E> {
    let mut fixes = TextFixes::default();
    let text = decode(bytes, &mut fixes);
    let s = strip_bom(&text, &mut fixes);
    for_each_line(s, &mut fixes, |n, line, _| f(n, line))?;
    Ok(fixes)
}

pub(super) fn decode<'a>(bytes: &'a [u8], fixes: &mut TextFixes) -> Cow<'a, str> {
    // `from_utf8` has an ASCII fast path that `from_utf8_lossy` lacks; the result is the same.
    match std::str::from_utf8(bytes) {
        Ok(s) => Cow::Borrowed(s),
        Err(_) => {
            fixes.invalid_utf8 = true;
            Cow::Owned(String::from_utf8_lossy(bytes).into_owned())
        }
    }
}

pub(super) fn strip_bom<'s>(s: &'s str, fixes: &mut TextFixes) -> &'s str {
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
pub(super) struct LineReader<'s> {
    s: &'s str,
    /// Start of the next physical line.
    pub(super) pos: usize,
    /// Physical lines read so far.
    pub(super) line_no: usize,
    // Without CRs, the end of a line is the next LF, which `find` locates with `memchr`.
    has_cr: bool,
    joined: String,
}

impl<'s> LineReader<'s> {
    pub(super) fn new(s: &'s str) -> Self {
        LineReader {
            s,
            pos: 0,
            line_no: 0,
            has_cr: s.as_bytes().contains(&b'\r'),
            joined: String::new(),
        }
    }

    pub(super) fn done(&self) -> bool {
        self.pos >= self.s.len()
    }

    /// Reads the next logical line (joining continuations) and hands it to `f`.
    pub(super) fn next<E>(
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
pub(super) fn strip_comment(line: &str) -> &str {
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
