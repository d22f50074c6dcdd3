//! Typed reads of glTF accessors, bounded before anything is allocated: an accessor's count
//! against the caller's budget, and its elements (count × stride from its offset) against its
//! buffer view, and the view against the bytes its buffer really has. `gltf`'s own validation
//! checks that indices name existing objects, not that the bytes are there.

use std::path::Path;

use gltf::accessor::{DataType, Dimensions};

use crate::MeshError;

/// The loaded bytes of a file's buffers, by buffer index, and the file they belong to.
pub(crate) struct Buffers<'a> {
    pub path: &'a Path,
    pub data: Vec<Vec<u8>>,
}

/// Which component types an attribute may have, by the glTF specification.
#[derive(Clone, Copy, PartialEq, Eq)]
pub(crate) enum Components {
    /// `FLOAT` only (positions, normals, tangents).
    Float,
    /// `FLOAT`, or normalised `UNSIGNED_BYTE` / `UNSIGNED_SHORT` (texture coordinates).
    FloatOrNormalised,
}

fn component_bytes(data_type: DataType) -> usize {
    match data_type {
        DataType::I8 | DataType::U8 => 1,
        DataType::I16 | DataType::U16 => 2,
        DataType::U32 | DataType::F32 => 4,
    }
}

fn dimensions_name(dimensions: Dimensions) -> &'static str {
    match dimensions {
        Dimensions::Scalar => "SCALAR",
        Dimensions::Vec2 => "VEC2",
        Dimensions::Vec3 => "VEC3",
        Dimensions::Vec4 => "VEC4",
        Dimensions::Mat2 => "MAT2",
        Dimensions::Mat3 => "MAT3",
        Dimensions::Mat4 => "MAT4",
    }
}

/// The bytes holding an accessor's elements and the stride between them, after checking that
/// they lie inside the view and the buffer; `None` for an accessor without a view (all zeros).
fn locate<'b>(
    buffers: &'b Buffers<'_>,
    accessor: &gltf::Accessor<'_>,
    what: &str,
) -> Result<Option<(&'b [u8], usize)>, MeshError> {
    let fail = |problem: String| MeshError::GltfData {
        path: buffers.path.to_owned(),
        what: what.to_owned(),
        problem,
    };
    if accessor.sparse().is_some() {
        return Err(fail("sparse accessors are not supported".into()));
    }
    let Some(view) = accessor.view() else {
        return Ok(None);
    };
    let element = accessor.size();
    let stride = view.stride().unwrap_or(element);
    if stride < element {
        return Err(fail(format!(
            "buffer view {} has a byteStride of {stride}, less than the {element}-byte element",
            view.index()
        )));
    }
    let buffer = view.buffer().index();
    let bytes = buffers.data.get(buffer).map_or(&[][..], Vec::as_slice);
    let view_end = view.offset().checked_add(view.length());
    let Some(view_bytes) = view_end.and_then(|end| bytes.get(view.offset()..end)) else {
        return Err(fail(format!(
            "buffer view {} spans bytes {}..+{} of buffer {buffer}, which has {} bytes",
            view.index(),
            view.offset(),
            view.length(),
            bytes.len()
        )));
    };
    let count = accessor.count();
    if count == 0 {
        return Ok(Some((&[], stride)));
    }
    let needed = (count - 1)
        .checked_mul(stride)
        .and_then(|n| n.checked_add(element))
        .and_then(|n| n.checked_add(accessor.offset()));
    match needed {
        Some(needed) if needed <= view_bytes.len() => {
            Ok(Some((&view_bytes[accessor.offset()..needed], stride)))
        }
        _ => Err(fail(format!(
            "{count} elements of {element} bytes (stride {stride}) from offset {} do not fit buffer view {} of {} bytes",
            accessor.offset(),
            view.index(),
            view_bytes.len()
        ))),
    }
}

/// Refuses an accessor with more elements than `limit` before anything is allocated for it.
fn check_count(
    buffers: &Buffers<'_>,
    accessor: &gltf::Accessor<'_>,
    what: &str,
    limit: usize,
) -> Result<(), MeshError> {
    if accessor.count() > limit {
        return Err(MeshError::OverBudget {
            path: buffers.path.to_owned(),
            what: what.to_owned(),
            count: accessor.count() as u64,
            limit: limit as u64,
            unit: "vertices",
        });
    }
    Ok(())
}

fn component(bytes: &[u8], data_type: DataType, normalized: bool) -> f32 {
    let mut word = [0u8; 4];
    word[..bytes.len()].copy_from_slice(bytes);
    match (data_type, normalized) {
        (DataType::F32, _) => f32::from_le_bytes(word),
        (DataType::U8, true) => f32::from(bytes[0]) / 255.0,
        (DataType::U16, true) => f32::from(u16::from_le_bytes([word[0], word[1]])) / 65535.0,
        (DataType::U8, false) => f32::from(bytes[0]),
        (DataType::U16, false) => f32::from(u16::from_le_bytes([word[0], word[1]])),
        (DataType::I8, _) => f32::from(bytes[0] as i8),
        (DataType::I16, _) => f32::from(i16::from_le_bytes([word[0], word[1]])),
        (DataType::U32, _) => u32::from_le_bytes(word) as f32,
    }
}

/// An attribute of `N` floats per element, at most `limit` elements.
pub(crate) fn read_floats<const N: usize>(
    buffers: &Buffers<'_>,
    accessor: &gltf::Accessor<'_>,
    what: &str,
    components: Components,
    limit: usize,
) -> Result<Vec<[f32; N]>, MeshError> {
    let data_type = accessor.data_type();
    let normalised_uv = components == Components::FloatOrNormalised
        && accessor.normalized()
        && matches!(data_type, DataType::U8 | DataType::U16);
    let multiplicity = accessor.dimensions().multiplicity();
    if multiplicity != N || !(data_type == DataType::F32 || normalised_uv) {
        let allowed = match components {
            Components::Float => "FLOAT",
            Components::FloatOrNormalised => "FLOAT or normalised UNSIGNED_BYTE/UNSIGNED_SHORT",
        };
        return Err(MeshError::GltfData {
            path: buffers.path.to_owned(),
            what: what.to_owned(),
            problem: format!(
                "is {} of {data_type:?}{}; expected VEC{N} of {allowed}",
                dimensions_name(accessor.dimensions()),
                if accessor.normalized() {
                    " (normalised)"
                } else {
                    ""
                }
            ),
        });
    }
    check_count(buffers, accessor, what, limit)?;
    let count = accessor.count();
    let Some((bytes, stride)) = locate(buffers, accessor, what)? else {
        return Ok(vec![[0.0; N]; count]);
    };
    let size = component_bytes(data_type);
    let mut out = Vec::with_capacity(count);
    for index in 0..count {
        let at = index * stride;
        let mut element = [0.0f32; N];
        for (k, value) in element.iter_mut().enumerate() {
            let start = at + k * size;
            *value = component(&bytes[start..start + size], data_type, normalised_uv);
        }
        out.push(element);
    }
    Ok(out)
}

/// A primitive's indices (`UNSIGNED_BYTE`, `_SHORT` or `_INT` scalars), each checked against
/// the `vertex_count` it indexes; at most `limit` of them.
pub(crate) fn read_indices(
    buffers: &Buffers<'_>,
    accessor: &gltf::Accessor<'_>,
    what: &str,
    vertex_count: usize,
    limit: usize,
) -> Result<Vec<u32>, MeshError> {
    let data_type = accessor.data_type();
    let fail = |problem: String| MeshError::GltfData {
        path: buffers.path.to_owned(),
        what: what.to_owned(),
        problem,
    };
    if accessor.dimensions() != Dimensions::Scalar
        || !matches!(data_type, DataType::U8 | DataType::U16 | DataType::U32)
    {
        return Err(fail(format!(
            "is {} of {data_type:?}; indices are SCALAR of UNSIGNED_BYTE, UNSIGNED_SHORT or UNSIGNED_INT",
            dimensions_name(accessor.dimensions())
        )));
    }
    check_count(buffers, accessor, what, limit)?;
    let count = accessor.count();
    let Some((bytes, stride)) = locate(buffers, accessor, what)? else {
        return Ok(vec![0; count]);
    };
    let size = component_bytes(data_type);
    let mut out = Vec::with_capacity(count);
    for index in 0..count {
        let at = index * stride;
        let mut word = [0u8; 4];
        word[..size].copy_from_slice(&bytes[at..at + size]);
        let value = u32::from_le_bytes(word);
        if value as usize >= vertex_count {
            return Err(fail(format!(
                "index {value} (element {index}) is out of range: the primitive has {vertex_count} vertices"
            )));
        }
        out.push(value);
    }
    Ok(out)
}
