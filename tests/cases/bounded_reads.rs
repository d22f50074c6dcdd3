//! Scene files and what they name go through the bounded read: a scene that is a FIFO, a device
//! or a link to one is refused at once, named by what it is, and an `obj` or `method_table` that
//! exists but is not a regular file is never reported as "not found".

use std::path::Path;
use std::process::Command;

use super::support::{finish_within, scratch};

fn relief(args: &[&str], file: &Path) -> Command {
    let mut command = Command::new(env!("CARGO_BIN_EXE_relief"));
    command.args(args).arg(file);
    command
}

/// `relief render FILE` and `relief plan FILE` both refuse within seconds, exit 1, naming the
/// file and `what`.
fn both_refuse(dir: &Path, file: &Path, what: &str) {
    let out = dir.join("out");
    for args in [
        vec!["render", "--out", out.to_str().expect("utf-8")],
        vec!["plan"],
    ] {
        let (status, stderr) = finish_within(relief(&args, file), 20, "a refused scene");
        assert_eq!(
            status.code(),
            Some(1),
            "{args:?} {}: {stderr}",
            file.display()
        );
        let name = file.file_name().and_then(|n| n.to_str()).expect("a name");
        assert!(
            stderr.contains(name) && stderr.contains(what),
            "{args:?}: {stderr}"
        );
        assert!(!stderr.contains("not found"), "{stderr}");
    }
}

#[cfg(unix)]
#[test]
fn a_scene_that_is_a_fifo_or_a_device_is_refused_at_once_by_what_it_is() {
    let dir = scratch("bounded-scene");
    let fifo = dir.join("pipe.toml");
    super::support::mkfifo(&fifo);
    both_refuse(&dir, &fifo, "a FIFO");
    let zero = dir.join("zero.toml");
    std::os::unix::fs::symlink("/dev/zero", &zero).expect("a link");
    both_refuse(&dir, &zero, "a character device");
    let folder = dir.join("folder.toml");
    std::fs::create_dir_all(&folder).expect("a folder");
    both_refuse(&dir, &folder, "a directory");
}

#[cfg(unix)]
#[test]
fn a_scenes_obj_or_table_that_exists_is_never_not_found() {
    let dir = scratch("bounded-scene-parts");
    let fifo = dir.join("mesh.obj");
    super::support::mkfifo(&fifo);
    std::os::unix::fs::symlink("loop_b.obj", dir.join("loop_a.obj")).expect("a link");
    std::os::unix::fs::symlink("loop_a.obj", dir.join("loop_b.obj")).expect("a link");
    std::os::unix::fs::symlink("gone.obj", dir.join("dangling.obj")).expect("a link");
    std::fs::create_dir_all(dir.join("table.json")).expect("a folder");
    let cases = [
        ("obj = \"mesh.obj\"", "a FIFO"),
        ("obj = \"loop_a.obj\"", "a symlink loop"),
        (
            "obj = \"dangling.obj\"",
            "a symlink to a file that does not exist",
        ),
        (
            "shape = \"cube\"\nmaterial = { method = \"auto\" }",
            "a directory",
        ),
    ];
    for (i, (object, what)) in cases.iter().enumerate() {
        let scene = dir.join(format!("scene_{i}.toml"));
        let table = if what == &"a directory" {
            "method_table = \"table.json\"\n"
        } else {
            ""
        };
        std::fs::write(&scene, format!("{table}[[objects]]\n{object}\n")).expect("scene");
        let (status, stderr) = finish_within(relief(&["plan"], &scene), 20, "a refused scene part");
        assert_eq!(status.code(), Some(1), "{object}: {stderr}");
        assert!(stderr.contains(what), "{object}: {stderr}");
        assert!(!stderr.contains("not found"), "{object}: {stderr}");
    }
}
