//! Prints a one-line summary of every OBJ under a folder (used to write the exact-count tests).
#![allow(missing_docs)]
use std::path::{Path, PathBuf};

fn walk(d: &Path, out: &mut Vec<PathBuf>) {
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

fn main() {
    let root = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "../shared/testdata".into());
    let mut files = Vec::new();
    walk(Path::new(&root), &mut files);
    files.sort();
    let verbose = std::env::args().any(|a| a == "-v");
    for f in files {
        match relief_mesh::load_obj(&f, &relief_mesh::LoadOptions::default()) {
            Ok(s) => {
                let r = &s.report;
                println!(
                    "OK {} meshes={} verts={} tris={} mats={} dropped={:?} uvs={:?} fallbacks={} mirrored={} warnings={}",
                    f.display(),
                    s.meshes.len(),
                    r.vertex_count,
                    r.triangle_count,
                    s.materials.len(),
                    r.faces_dropped,
                    s.meshes.iter().map(|m| m.has_uvs).collect::<Vec<_>>(),
                    r.tangent_fallbacks,
                    r.mirrored_vertices,
                    r.warnings.len()
                );
                if verbose {
                    println!("{r}");
                }
            }
            Err(e) => println!("ERR {e}"),
        }
    }
}
