//! Plain corner parsing for `f` lines, shared by the fast path and the pre-pass's general
//! code: it knows indices and slashes, not the pre-pass's state.

/// What [`fast_face`] learnt beyond the corners.
pub(super) struct FastFace {
    /// The line could be the canonical form: single spaces between corners, and every corner
    /// written with the same parts and slashes (see [`slashes_for`]).
    pub(super) shape: Option<(u32, u8)>,
}

/// The slashes a canonical corner with parts `mask` (1 = v, 2 = vt, 4 = vn) has.
pub(super) fn slashes_for(mask: u8) -> u32 {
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
pub(super) fn fast_face(
    rest: &[u8],
    counts: [usize; 3],
    corners: &mut Vec<[u64; 3]>,
) -> Option<FastFace> {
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
