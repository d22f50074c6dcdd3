//! The one-pass fast path for plain `v`/`vt`/`vn`/`f` lines: a line it accepts goes through
//! unchanged, and anything it is unsure of is left to the general code of the pre-pass.

use super::face::slashes_for;
use super::prepass::{FaceInfo, Pre};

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

impl Pre<'_, '_> {
    /// Handles the physical line at `pos` when it is a `v`/`vt`/`vn`/`f` line that goes
    /// through unchanged (LF-terminated, no comment, CR, continuation, tab-free faces, no
    /// leading or trailing blanks, nothing to diagnose) and returns where the next line
    /// starts. Anything else is left to [`Pre::line`]: `None`, with nothing changed.
    pub(super) fn fast_line(&mut self, bytes: &[u8], pos: usize) -> Option<usize> {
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
                // Only plain decimal numbers go through as written; anything else (nan, inf,
                // a letter) takes the general path, which checks each coordinate.
                _ if !(b.is_ascii_digit() || matches!(b, b'.' | b'-' | b'+' | b'e' | b'E')) => {
                    return None;
                }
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
            // 3 or 6 numbers go through as written; 4 (w) and malformed counts take the general path.
            0 if n == 3 || n == 6 => self.st.positions += 1,
            1 if n >= 2 => self.st.texcoords += 1,
            2 if n >= 3 => self.st.normals += 1,
            _ => return None,
        }
        Some(len)
    }

    /// A canonical face line (see [`fast_face`](super::face::fast_face)) with single spaces; `line` starts with `f `.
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
}
