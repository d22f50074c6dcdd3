//! The `relief` command line: inspect and bake-normal, on real files and on bad input.

use std::process::Command;

use super::obj_scenes::testdata;
use super::support::{finish_within, scratch};

fn relief(args: &[&str]) -> (bool, String, String) {
    let output = Command::new(env!("CARGO_BIN_EXE_relief"))
        .args(args)
        .output()
        .expect("relief runs");
    (
        output.status.success(),
        String::from_utf8_lossy(&output.stdout).into_owned(),
        String::from_utf8_lossy(&output.stderr).into_owned(),
    )
}

#[test]
fn inspect_prints_the_cornell_box_report_as_json() {
    let Some(path) = testdata("tinyobjloader/models/cornell_box.obj") else {
        return;
    };
    let (ok, stdout, stderr) = relief(&["inspect", path.to_str().expect("utf-8 path"), "--json"]);
    assert!(ok, "{stderr}");
    let report: serde_json::Value = serde_json::from_str(&stdout).expect("the report is JSON");
    assert_eq!(report["triangle_count"], 36);
    assert_eq!(report["vertex_count"], 72);
    assert_eq!(report["meshes"].as_array().map(Vec::len), Some(8));
}

#[test]
fn inspect_names_a_missing_file() {
    let (ok, _, stderr) = relief(&["inspect", "no/such/model.obj"]);
    assert!(!ok);
    assert!(stderr.contains("no/such/model.obj"), "{stderr}");
}

#[test]
fn bake_normal_turns_a_16_bit_height_ramp_into_a_tilted_normal_map() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("cli-bake");
    std::fs::create_dir_all(&dir).expect("temp dir");
    let height_path = dir.join("ramp.png");
    // Rising to the right by 1/64 per texel over 64 texels: one full height step across the
    // texture's width, so with strength 1 the slope is 1 and n = (−1, 0, 1)/√2.
    let ramp = image::ImageBuffer::from_fn(64, 32, |x, _| image::Luma([(x * 1024) as u16]));
    image::DynamicImage::ImageLuma16(ramp)
        .save(&height_path)
        .expect("write height");
    let normal_path = dir.join("ramp_normal.png");
    let (ok, _, stderr) = relief(&[
        "bake-normal",
        height_path.to_str().expect("utf-8"),
        "--out",
        normal_path.to_str().expect("utf-8"),
        "--no-wrap",
        "--strength",
        "1",
    ]);
    assert!(ok, "{stderr}");
    let normal = image::open(&normal_path)
        .expect("the normal map decodes")
        .to_rgb8();
    assert_eq!(normal.dimensions(), (64, 32));
    let centre = normal.get_pixel(32, 16);
    assert!(
        centre[0] < 120 && (120..=136).contains(&centre[1]) && centre[2] > 128,
        "{centre:?}"
    );

    let (ok, _, stderr) = relief(&["bake-normal", "missing-height.png", "--out", "x.png"]);
    assert!(!ok && stderr.contains("missing-height.png"), "{stderr}");
}

/// The README and docs/methods.md embed the method table between markers; it must be the table
/// the code generates, so a new row or a changed label cannot leave the docs behind.
#[test]
fn the_docs_embed_the_current_method_table() {
    let table = relief::render::method::markdown_table();
    for doc in ["README.md", "docs/methods.md"] {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(doc);
        let text = std::fs::read_to_string(&path).expect("the doc exists");
        let begin = "<!-- method-table:begin -->\n";
        let start = text
            .find(begin)
            .map(|i| i + begin.len())
            .expect("begin marker");
        let end = text.find("<!-- method-table:end -->").expect("end marker");
        assert_eq!(
            &text[start..end],
            table,
            "{doc} is stale: paste the output of `relief methods --markdown` between its markers"
        );
    }
    let output = std::process::Command::new(env!("CARGO_BIN_EXE_relief"))
        .args(["methods", "--markdown"])
        .output()
        .expect("relief runs");
    assert_eq!(String::from_utf8_lossy(&output.stdout), table);
}

/// The method ids as code spans, comma-separated, in the method table's order.
fn markdown_ids() -> String {
    let ids: Vec<String> = relief::render::method::all_specs()
        .map(|row| format!("`{}`", row.method.id()))
        .collect();
    ids.join(", ") + "\n"
}

/// Table rows of `docs/images/{prefix}_{id}.png`, five methods a row under their labels.
fn markdown_images(prefix: &str) -> String {
    let rows: Vec<_> = relief::render::method::all_specs().collect();
    let mut text = String::new();
    for (i, chunk) in rows.chunks(5).enumerate() {
        let pad = "| ".repeat(5 - chunk.len());
        let bold = if i == 0 { "" } else { "**" };
        for row in chunk {
            text += &format!("| {bold}{}{bold} ", row.label);
        }
        text += &format!("{pad}|\n");
        if i == 0 {
            text += "|---|---|---|---|---|\n";
        }
        for row in chunk {
            text += &format!("| ![{0}](docs/images/{prefix}_{0}.png) ", row.method.id());
        }
        text += &format!("{pad}|\n");
    }
    text
}

/// The text of `doc` between `<!-- NAME:begin -->` and `<!-- NAME:end -->`.
fn embedded(doc: &str, name: &str) -> String {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(doc);
    let text = std::fs::read_to_string(&path).expect("the doc exists");
    let begin = format!("<!-- {name}:begin -->\n");
    let start = text.find(&begin).map(|i| i + begin.len());
    let start = start.unwrap_or_else(|| panic!("{doc} has no {begin}"));
    let end = text[start..].find(&format!("<!-- {name}:end -->"));
    let end = end.unwrap_or_else(|| panic!("{doc} has no end marker for {name}"));
    text[start..start + end].to_owned()
}

/// The lists of methods in the docs (scene-file ids, the README's pictures) are generated from the
/// method table, so a new method fails here until its rows, and then its pictures, exist.
#[test]
fn the_docs_embed_the_current_method_lists() {
    let lists = [
        ("docs/scenes.md", "method-ids", markdown_ids()),
        ("README.md", "probe-images", markdown_images("probe")),
        ("README.md", "cube-images", markdown_images("cube")),
    ];
    for (doc, name, expected) in lists {
        assert_eq!(
            embedded(doc, name),
            expected,
            "{doc} is stale: put this between its {name} markers:\n{expected}"
        );
    }
}

/// `bake-normal in.png --out in.png` used to overwrite the height map with its normal map.
#[test]
fn an_output_that_is_the_input_is_refused_and_the_input_kept() {
    let dir = scratch("cli-same-file");
    let height = dir.join("height.png");
    let field = relief::material::procedural::rock_height(32, 3);
    image::DynamicImage::ImageLuma16(field.to_luma16())
        .save(&height)
        .expect("write height");
    let before = std::fs::read(&height).expect("read");
    let link = dir.join("link.png");
    std::os::unix::fs::symlink(&height, &link).expect("symlink");
    let hard = dir.join("hard.png");
    std::fs::hard_link(&height, &hard).expect("hard link");
    for out in [&height, &link, &hard] {
        let (ok, _, stderr) = relief(&[
            "bake-normal",
            height.to_str().expect("utf-8"),
            "--out",
            out.to_str().expect("utf-8"),
        ]);
        assert!(!ok, "writing over the input must fail ({})", out.display());
        assert!(stderr.contains("is the input"), "{stderr}");
        assert_eq!(
            std::fs::read(&height).expect("read"),
            before,
            "the input is unchanged"
        );
    }
    let out = dir.join("normal.png");
    let (ok, _, stderr) = relief(&[
        "bake-normal",
        height.to_str().expect("utf-8"),
        "--out",
        out.to_str().expect("utf-8"),
    ]);
    assert!(ok, "{stderr}");
    assert_eq!(image::open(&out).expect("a PNG").width(), 32);
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .expect("list")
        .filter_map(Result::ok)
        .filter(|entry| entry.file_name().to_string_lossy().ends_with(".partial"))
        .collect();
    assert!(leftovers.is_empty(), "the atomic write left {leftovers:?}");
    let (ok, _, stderr) = relief(&[
        "bake-normal",
        height.to_str().expect("utf-8"),
        "--out",
        dir.to_str().expect("utf-8"),
    ]);
    assert!(!ok && stderr.contains("is a directory"), "{stderr}");
}

/// These used to write all-zero or degenerate normal maps with exit 0.
#[test]
fn numeric_flags_outside_their_range_are_refused_with_the_range() {
    let dir = scratch("cli-numbers");
    let height = dir.join("height.png");
    image::DynamicImage::ImageLuma16(relief::material::procedural::rock_height(16, 1).to_luma16())
        .save(&height)
        .expect("write height");
    let out = dir.join("n.png");
    for strength in ["nan", "inf", "-1", "1e18"] {
        let (ok, _, stderr) = relief(&[
            "bake-normal",
            height.to_str().expect("utf-8"),
            "--out",
            out.to_str().expect("utf-8"),
            "--strength",
            strength,
        ]);
        assert!(!ok, "--strength {strength} must be refused");
        assert!(
            stderr.contains("--strength must be a number from 0 to 100"),
            "{stderr}"
        );
        let (ok, _, stderr) = relief(&[
            "gen-assets",
            "--out",
            dir.to_str().expect("utf-8"),
            "--strength",
            strength,
        ]);
        assert!(
            !ok && stderr.contains("--strength"),
            "gen-assets --strength {strength}: {stderr}"
        );
    }
    assert!(!out.exists(), "nothing was written");
    let (ok, _, stderr) = relief(&[
        "gen-assets",
        "--out",
        dir.to_str().expect("utf-8"),
        "--size",
        "70000",
    ]);
    assert!(
        !ok && stderr.contains("--size must be from 1 to 16384"),
        "{stderr}"
    );
}

/// `relief inspect big.obj | head -1` used to panic with "failed printing to stdout".
#[test]
fn a_closed_pipe_on_stdout_ends_quietly() {
    let Some(path) = testdata("tinyobjloader/models/cornell_box.obj") else {
        return;
    };
    let mut child = Command::new(env!("CARGO_BIN_EXE_relief"))
        .args(["inspect", path.to_str().expect("utf-8")])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("relief runs");
    // Close the reading end before relief has written anything.
    drop(child.stdout.take());
    let output = child.wait_with_output().expect("relief ends");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        output.status.success(),
        "exit {:?}: {stderr}",
        output.status
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
}

/// A FIFO used to block `relief inspect` forever and `/dev/zero` to read until memory ran out:
/// both are refused before reading, naming what the path is. So are a directory and a file over
/// its limit, for meshes, key maps and images alike.
#[test]
fn special_and_oversized_files_are_refused_before_reading() {
    let dir = scratch("cli-special-files");
    let fifo = dir.join("scene.obj");
    let made = Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .is_ok_and(|s| s.success());
    assert!(made, "mkfifo is part of coreutils");
    for (path, kind) in [
        (fifo.as_path(), "a FIFO"),
        (std::path::Path::new("/dev/zero"), "a character device"),
        (dir.as_path(), "a directory"),
    ] {
        let mut command = Command::new(env!("CARGO_BIN_EXE_relief"));
        command.args(["inspect", path.to_str().expect("utf-8")]);
        let (status, stderr) = finish_within(command, 20, &path.display().to_string());
        assert!(!status.success(), "{}", path.display());
        assert!(
            stderr.contains(&format!("not a regular file (it is {kind})")),
            "{stderr}"
        );
    }
    let error = relief::app::load_keymap(Some(&fifo)).expect_err("a FIFO key map");
    assert!(error.to_string().contains("it is a FIFO"), "{error}");
    let error = relief::material::load_albedo(&fifo).expect_err("a FIFO image");
    assert!(error.to_string().contains("it is a FIFO"), "{error}");

    let big = dir.join("big.toml");
    std::fs::write(&big, vec![b'#'; (2 << 20) + 1]).expect("write");
    let error = relief::app::load_keymap(Some(&big)).expect_err("over the key-map limit");
    assert!(
        error
            .to_string()
            .contains("larger than the 1048576-byte limit"),
        "{error}"
    );
    let obj = dir.join("small.obj");
    std::fs::write(&obj, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").expect("write");
    let output = Command::new(env!("CARGO_BIN_EXE_relief"))
        .args(["inspect", obj.to_str().expect("utf-8")])
        .env("RELIEF_MAX_FILE_BYTES", "16")
        .output()
        .expect("relief runs");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        !output.status.success() && stderr.contains("larger than the 16-byte limit"),
        "{stderr}"
    );
}

/// A full disk behind standard output is an error with a message, not a panic.
#[test]
fn a_full_disk_on_stdout_is_an_error_not_a_panic() {
    let full = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .expect("/dev/full exists on Linux");
    let output = Command::new(env!("CARGO_BIN_EXE_relief"))
        .args(["methods", "--markdown"])
        .stdout(full)
        .output()
        .expect("relief runs");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success(), "{stderr}");
    assert!(
        stderr.contains("writing to standard output") && stderr.contains("No space left"),
        "{stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
}

/// Hostile inputs, generated here: each must end within the time limit and under a 4 GB
/// address-space limit with success or a clear error, never a panic, an abort or a signal.
#[test]
fn a_corpus_of_hostile_files_ends_in_a_clear_error_or_a_documented_success() {
    let dir = scratch("hostile");
    let mut cases: Vec<(&str, Vec<u8>)> = vec![
        ("empty.obj", Vec::new()),
        ("only_comments.obj", b"# nothing\n# here\n".to_vec()),
        (
            "binary.obj",
            (0..4096u32)
                .map(|i| (i.wrapping_mul(2_654_435_761) >> 24) as u8)
                .collect(),
        ),
        (
            "nan.obj",
            b"v nan 0 0\nv 0 inf 0\nv 0 0 -inf\nf 1 2 3\n".to_vec(),
        ),
        (
            "msvc_nan.obj",
            b"v 1.#IND 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\n".to_vec(),
        ),
        (
            "huge_index.obj",
            b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99999999999999999999\n".to_vec(),
        ),
        ("negative_index.obj", b"v 0 0 0\nf -1 -2 -3\n".to_vec()),
        (
            "zero_index.obj",
            b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n".to_vec(),
        ),
        (
            "long_line.obj",
            format!("v 0 0 {}\n", "9".repeat(200_000)).into_bytes(),
        ),
        (
            "many_mtllib.obj",
            "mtllib nothing.mtl\n".repeat(5_000).into_bytes(),
        ),
        (
            "deep_continuation.obj",
            "v 0 \\\n".repeat(20_000).into_bytes(),
        ),
        (
            "utf16.obj",
            "v 0 0 0\n"
                .encode_utf16()
                .flat_map(u16::to_le_bytes)
                .collect(),
        ),
        (
            "cr_only.obj",
            b"v 0 0 0\rv 1 0 0\rv 0 1 0\rf 1 2 3\r".to_vec(),
        ),
        (
            "bom.obj",
            b"\xEF\xBB\xBFv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n".to_vec(),
        ),
        (
            "far.obj",
            b"v 1e38 1e38 1e38\nv -1e38 1e38 1e38\nv 1e38 -1e38 1e38\nf 1 2 3\n".to_vec(),
        ),
    ];
    let mut face = String::from("v 0 0 0\nv 1 0 0\nv 0 1 0\nf");
    for i in 0..50_000 {
        face.push_str(&format!(" {}", 1 + (i * 7) % 3));
    }
    face.push('\n');
    cases.push(("self_touching.obj", face.into_bytes()));
    for (name, bytes) in &cases {
        let path = dir.join(name);
        std::fs::write(&path, bytes).expect("write a case");
        let mut command = Command::new("sh");
        command.arg("-c").arg(format!(
            "ulimit -v 4000000; exec \"{}\" inspect \"{}\"",
            env!("CARGO_BIN_EXE_relief"),
            path.display()
        ));
        let (status, stderr) = finish_within(command, 30, name);
        assert!(!stderr.contains("panicked"), "{name} panicked: {stderr}");
        match status.code() {
            Some(0) => {}
            Some(1) => assert!(
                stderr.contains("Error:") && stderr.contains(name),
                "{name}: an error must name the file: {stderr}"
            ),
            other => panic!("{name}: ended with {other:?} (signal or abort): {stderr}"),
        }
    }
}

#[test]
fn bake_cone_writes_a_16_bit_cone_map_and_names_what_is_wrong() {
    let dir = scratch("bake-cone");
    let height = dir.join("ramp.png");
    image::ImageBuffer::<image::Luma<u16>, _>::from_fn(32, 32, |x, _| {
        image::Luma([(x * 2047) as u16])
    })
    .save(&height)
    .expect("writes the ramp");
    let out = dir.join("ramp-cones.png");
    let (ok, stdout, stderr) = relief(&[
        "bake-cone",
        height.to_str().expect("utf-8"),
        "--out",
        out.to_str().expect("utf-8"),
    ]);
    assert!(ok, "{stderr}");
    assert!(stdout.contains("cone ratio"), "{stdout}");
    let map = image::open(&out).expect("the cone map decodes");
    assert_eq!((map.width(), map.height()), (32, 32));
    assert!(
        matches!(map, image::DynamicImage::ImageLuma16(_)),
        "16-bit grey"
    );

    let junk = dir.join("junk.png");
    std::fs::write(&junk, b"not a png").expect("writes junk");
    for (args, expected) in [
        (
            vec!["bake-cone", "missing.png", "--out", "x.png"],
            "missing.png",
        ),
        (
            vec!["bake-cone", junk.to_str().expect("utf-8"), "--out", "x.png"],
            "could not decode image",
        ),
        (
            vec![
                "bake-cone",
                height.to_str().expect("utf-8"),
                "--out",
                "x.png",
                "--scale",
                "nan",
            ],
            "--scale",
        ),
    ] {
        let (ok, _, stderr) = relief(&args);
        assert!(!ok, "{args:?} succeeded");
        assert!(stderr.contains(expected), "{args:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
        // The decoder's message appears once, not once per link of the error chain.
        assert!(
            stderr.matches("Invalid PNG signature").count() <= 1,
            "{stderr}"
        );
    }
}

#[test]
fn view_names_a_missing_file_and_points_at_render_without_a_display() {
    let (ok, _, stderr) = relief(&["view", "no-such-scene.toml"]);
    assert!(!ok && stderr.contains("no-such-scene.toml"), "{stderr}");
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/scenes/cube.toml");
    let output = Command::new(env!("CARGO_BIN_EXE_relief"))
        .args(["view", scene])
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .env_remove("WAYLAND_SOCKET")
        .output()
        .expect("relief runs");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success(), "{stderr}");
    assert!(
        stderr.contains("no display") && stderr.contains("relief render"),
        "{stderr}"
    );
}
