//! The `relief` executable as a user installs it: copied alone into an empty folder, run from an
//! empty working directory with an empty `HOME` and no `XDG_RUNTIME_DIR`. Every command works,
//! the demo's assets are generated into the cache folder (one line says so), and no output,
//! message or written file names the machine it was built on.

use std::path::{Path, PathBuf};
use std::process::Command;

/// The build machine's checkout: no output of an installed program may name it.
const CHECKOUT: &str = env!("CARGO_MANIFEST_DIR");

/// A built-in shape with one light: nothing to read from disk but the scene itself.
const SCENE: &str = "\
[camera]
position = [2.0, 1.5, 2.5]
target = [0.0, 0.0, 0.0]

[[lights]]
kind = \"directional\"
direction = [-0.4, -1.0, -0.3]

[[objects]]
shape = \"cube\"
";

/// An empty home, working directory and install folder holding copies of `relief` and the cube
/// example.
struct Install {
    home: PathBuf,
    work: PathBuf,
    relief: PathBuf,
    cube: PathBuf,
}

fn install(name: &str) -> Install {
    // Outside the checkout (whose target/ holds the other tests' scratch folders): a path
    // under it would name the checkout in every message.
    let root = std::env::temp_dir().join(format!("relief-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let (home, work, bin) = (root.join("home"), root.join("work"), root.join("bin"));
    for dir in [&home, &work, &bin] {
        std::fs::create_dir_all(dir).expect("a scratch folder");
    }
    let built = PathBuf::from(env!("CARGO_BIN_EXE_relief"));
    let relief = bin.join("relief");
    std::fs::copy(&built, &relief).expect("copy relief");
    let cube = bin.join("cube");
    std::fs::copy(super::window::example_binary(), &cube)
        .expect("copy the cube example (cargo test builds it)");
    Install {
        home,
        work,
        relief,
        cube,
    }
}

impl Install {
    /// Runs `program` with `args` in the empty working directory and asserts it succeeded and
    /// names no path of the checkout; returns stdout and stderr together.
    fn run(&self, program: &Path, args: &[&str]) -> String {
        let output = Command::new(program)
            .args(args)
            .current_dir(&self.work)
            .env("HOME", &self.home)
            .env_remove("XDG_RUNTIME_DIR")
            .env_remove("XDG_CACHE_HOME")
            .env_remove("RELIEF_CACHE")
            .env_remove("RELIEF_ASSETS")
            .env_remove("RELIEF_SHADERS")
            .output()
            .expect("the program starts");
        let text = format!(
            "{}{}",
            String::from_utf8_lossy(&output.stdout),
            String::from_utf8_lossy(&output.stderr)
        );
        assert!(
            output.status.success(),
            "{} {args:?} failed: {text}",
            program.display()
        );
        assert!(
            !text.contains(CHECKOUT),
            "{args:?} names the build checkout: {text}"
        );
        assert!(
            !text.contains("XDG_RUNTIME_DIR") && !text.contains("eglInitialize"),
            "{args:?} prints loader noise: {text}"
        );
        text
    }

    /// Asserts no file under the working directory names the checkout.
    fn outputs_name_no_checkout(&self) {
        let mut stack = vec![self.work.clone()];
        while let Some(dir) = stack.pop() {
            for entry in std::fs::read_dir(&dir).expect("readable").flatten() {
                let path = entry.path();
                if path.is_dir() {
                    stack.push(path);
                } else if let Ok(text) = std::fs::read_to_string(&path) {
                    assert!(
                        !text.contains(CHECKOUT),
                        "{} names the build checkout",
                        path.display()
                    );
                }
            }
        }
    }
}

#[test]
fn an_installed_relief_runs_from_an_empty_folder_and_names_no_build_path() {
    if super::support::gpu().is_none() {
        return;
    }
    let install = install("installed-alone");
    let relief = install.relief.clone();
    let methods = install.run(&relief, &["methods"]);
    assert!(methods.contains("occlusion"), "{methods}");
    std::fs::write(install.work.join("cube.toml"), SCENE).expect("write the scene");
    let render = install.run(
        &relief,
        &[
            "render",
            "cube.toml",
            "--out",
            "frame",
            "--size",
            "64x64",
            "--frames",
            "1",
        ],
    );
    assert!(install.work.join("frame/frame.png").is_file(), "{render}");
    install.run(&relief, &["plan", "cube.toml"]);
    // The bench's default height map is the demo's rock: none is installed, so it is generated
    // into the cache folder under the empty HOME, once, with one line saying where.
    let mut said = render.matches("generating the demo's rock maps").count();
    let bench = install.run(
        &relief,
        &[
            "bench",
            "--quick",
            "--methods",
            "occlusion",
            "--steps",
            "8",
            "--elevations",
            "45",
            "--size",
            "32x32",
            "--out",
            "bench",
        ],
    );
    let cache = install.home.join(".cache/relief/assets");
    assert!(cache.join("rock_height.png").is_file(), "{bench}");
    said += bench.matches("generating the demo's rock maps").count();
    assert_eq!(
        said, 1,
        "said once, by the first command that needed them: {render}{bench}"
    );
    let rock = cache.join("rock_height.png");
    let rock = rock.to_str().expect("a UTF-8 path");
    install.run(
        &relief,
        &[
            "probe",
            "--height",
            rock,
            "--method",
            "occlusion",
            "--scale",
            "0.04",
            "--elevation",
            "45",
            "--size",
            "32x32",
            "--out",
            "probe.exr",
        ],
    );
    // The cube example headless finds the generated assets too, and says nothing more of them.
    let cube = install.run(
        &install.cube,
        &[
            "--headless",
            "--size",
            "32x32",
            "--frames",
            "1",
            "--methods",
            "occlusion",
            "--out",
            "cube",
        ],
    );
    assert!(!cube.contains("generating"), "{cube}");
    install.outputs_name_no_checkout();
    let _ = std::fs::remove_dir_all(install.home.parent().expect("the root"));
}
