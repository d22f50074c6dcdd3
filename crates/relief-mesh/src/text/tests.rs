use std::path::Path;

use super::lines::{TextFixes, logical_lines, strip_comment};
use super::prepass::{PreObj, preprocess, preprocess_obj, split_mtllib};
use crate::error::MeshError;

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
