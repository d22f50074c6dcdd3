//! The one error type of the crate. Every variant names the file it is about.

use std::path::PathBuf;

/// Why a mesh could not be loaded. Every message starts with the file path.
#[derive(thiserror::Error, Debug)]
#[non_exhaustive]
pub enum MeshError {
    /// The file could not be read at all.
    #[error("{}: cannot read file: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the operating system said.
        #[source]
        source: std::io::Error,
    },
    /// The file is not a regular file, or larger than its limit (see `docs/limits.md`).
    #[error(transparent)]
    Read(#[from] relief_fs::ReadError),
    /// A line of the file is malformed.
    #[error("{}: line {line}: {message}", path.display())]
    Syntax {
        /// The file.
        path: PathBuf,
        /// 1-based line number in the file (after joining `\` continuations, the first line).
        line: usize,
        /// What is wrong with the line.
        message: String,
    },
    /// A face refers to a position that does not exist.
    #[error("{}: line {line}: face index {index} out of range ({count} vertices)", path.display())]
    IndexOutOfRange {
        /// The file.
        path: PathBuf,
        /// 1-based line number of the face.
        line: usize,
        /// The index as written in the file (may be negative = relative).
        index: i64,
        /// How many positions had been defined when the face was read.
        count: usize,
    },
    /// `tobj` rejected the (already normalised) text.
    #[error("{}: OBJ parser error: {message}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// The parser's complaint.
        message: String,
    },
    /// The file parsed but nothing renderable is left.
    #[error("{}: no usable geometry: {reason}", path.display())]
    NoGeometry {
        /// The file.
        path: PathBuf,
        /// Why nothing is left (what was dropped).
        reason: String,
    },
    /// The mesh is larger than 32-bit indices can address.
    #[error("{}: too large: {count} vertices do not fit 32-bit indices", path.display())]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// The number of vertices that was needed.
        count: usize,
    },
    /// A glTF file, or its GLB container, does not parse or validate.
    #[error("{}: not a valid glTF file: {message}", path.display())]
    GltfSyntax {
        /// The file.
        path: PathBuf,
        /// What the parser or the check said.
        message: String,
    },
    /// Part of a glTF file's data is inconsistent: an accessor that reaches past its buffer, a
    /// component type an attribute cannot have, an index past the vertices.
    #[error("{}: {what}: {problem}", path.display())]
    GltfData {
        /// The file.
        path: PathBuf,
        /// What is at fault ("accessor 3 (POSITION of mesh 'box', primitive 0)").
        what: String,
        /// What is wrong with it.
        problem: String,
    },
    /// A glTF buffer or image URI that is refused or whose file cannot be read.
    #[error("{}: {what} \"{uri}\": {problem}", path.display())]
    GltfUri {
        /// The glTF file.
        path: PathBuf,
        /// Which buffer or image ("buffer 0").
        what: String,
        /// The URI as written (a `data:` URI is shortened).
        uri: String,
        /// Why it was refused or not read.
        problem: String,
    },
    /// A glTF material's `extras.relief` entry is malformed.
    #[error("{}: material '{material}': extras.relief: {problem}", path.display())]
    GltfMaterial {
        /// The file.
        path: PathBuf,
        /// The material's name (or `#index` without one).
        material: String,
        /// What is wrong.
        problem: String,
    },
    /// The meshes would need more vertices or triangles than relief loads (see
    /// `docs/limits.md`); refused before allocating them.
    #[error(
        "{}: {what} brings the file to {count} {unit}, over the budget of {limit} {unit}",
        path.display()
    )]
    OverBudget {
        /// The file.
        path: PathBuf,
        /// What asked for them ("mesh 'x' (node 4)").
        what: String,
        /// How many it needs, with what came before.
        count: u64,
        /// The budget.
        limit: u64,
        /// "vertices" or "triangles".
        unit: &'static str,
    },
}
