//! OBJ writer (for debugging and round trips).

use std::fmt::Write;

use crate::Mesh;

impl Mesh {
    /// Writes the mesh as OBJ text: `o`, `v`, `vt` (flipped back to OBJ's bottom-left origin),
    /// `vn` and one `f` per triangle (1-based). Submeshes become `g` groups named after their
    /// material index.
    pub fn to_obj_string(&self) -> String {
        let mut s = String::with_capacity(self.vertices.len() * 80 + self.indices.len() * 8);
        let _ = writeln!(s, "# written by relief-mesh");
        let _ = writeln!(
            s,
            "o {}",
            if self.name.is_empty() {
                "mesh"
            } else {
                &self.name
            }
        );
        for v in &self.vertices {
            let _ = writeln!(s, "v {} {} {}", v.position[0], v.position[1], v.position[2]);
        }
        if self.has_uvs {
            for v in &self.vertices {
                let _ = writeln!(s, "vt {} {}", v.uv[0], 1.0 - v.uv[1]);
            }
        }
        for v in &self.vertices {
            let _ = writeln!(s, "vn {} {} {}", v.normal[0], v.normal[1], v.normal[2]);
        }
        let face = |s: &mut String, t: &[u32]| {
            s.push('f');
            for &i in t {
                let i = i + 1;
                if self.has_uvs {
                    let _ = write!(s, " {i}/{i}/{i}");
                } else {
                    let _ = write!(s, " {i}//{i}");
                }
            }
            s.push('\n');
        };
        if self.submeshes.is_empty() {
            for t in self.indices.chunks_exact(3) {
                face(&mut s, t);
            }
        }
        for (k, sub) in self.submeshes.iter().enumerate() {
            match sub.material {
                Some(m) => {
                    let _ = writeln!(s, "g submesh{k}_material{m}");
                }
                None => {
                    let _ = writeln!(s, "g submesh{k}");
                }
            }
            let r = sub.indices.start as usize..(sub.indices.end as usize).min(self.indices.len());
            if let Some(idx) = self.indices.get(r) {
                for t in idx.chunks_exact(3) {
                    face(&mut s, t);
                }
            }
        }
        s
    }
}
