//! The untrusted part of a glTF file's structure, read by hand: accessors (attributes, indices,
//! matrices), dense or sparse. Nothing here trusts a number from the file: every offset, stride
//! and count is checked, in u64 with overflow checks, against the buffer view and the buffer's
//! real length before a single byte is read, so no file can cause a panic or an out-of-bounds
//! read. (The `gltf` crate's reader assumes a validated document; this does not.)

use super::access_error::{AccessorError, AccessorProblem, ViewError};
use super::buffers::view_bytes;
use super::{MAX_ACCESSOR_COUNT, MAX_ZERO_ACCESSOR_COUNT};
use gltf::json::accessor::{ComponentType, Type};
use gltf::json::validation::Checked;
use gltf::json::{self, Root};

/// What a caller accepts for one attribute.
pub struct Expect {
    pub what: &'static str,
    pub types: &'static [Type],
    pub components: &'static [ComponentType],
    /// How integer components may be read.
    pub integers: Integers,
}

/// How an accessor's integer components may be read: as fractions (`normalized`: 0..=1, or
/// −1..=1 for signed types), as the integers they are, or either, as the accessor says.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Integers {
    /// Texture coordinates, colours and weights in core glTF.
    Normalized,
    /// Joint indices.
    AsIntegers,
    /// KHR_mesh_quantization's positions and texture coordinates, which the node's transform or
    /// the texture's transform scales back.
    Either,
}

/// Accessor `index` of `root`, which must exist (`what` names its role for the error).
fn accessor<'r>(
    root: &'r Root,
    index: usize,
    what: &'static str,
) -> Result<&'r json::Accessor, AccessorError> {
    root.accessors
        .get(index)
        .ok_or(AccessorError::Missing { what, index })
}

/// Reads accessor `index` as up to 4 f32 components per element (`[f32; 4]`, unused ones 0).
/// Checks, in order: it exists; its type and component type are among `expect`'s; its count is
/// 1..=`MAX_ACCESSOR_COUNT`; its offset is a multiple of the component size; its view's stride is at
/// least the element size (and a multiple of the component size); the last element ends inside the
/// view; the view lies inside its buffer. Sparse values replace elements (`substitute`); an
/// accessor without a view is zeros under its sparse values (`zero_count`).
pub fn read_accessor(
    root: &Root,
    buffers: &[Vec<u8>],
    index: usize,
    expect: &Expect,
) -> Result<Vec<[f32; 4]>, AccessorError> {
    let what = expect.what;
    let a = accessor(root, index, what)?;
    attribute(root, buffers, a, expect).map_err(|problem| AccessorError::Bad {
        what,
        index,
        problem,
    })
}

fn attribute(
    root: &Root,
    buffers: &[Vec<u8>],
    a: &json::Accessor,
    expect: &Expect,
) -> Result<Vec<[f32; 4]>, AccessorProblem> {
    let type_ = match a.type_ {
        Checked::Valid(t) if expect.types.contains(&t) => t,
        _ => return Err(AccessorProblem::TypeNotAmong(expect.types)),
    };
    let component = match a.component_type {
        Checked::Valid(json::accessor::GenericComponentType(c))
            if expect.components.contains(&c) =>
        {
            c
        }
        _ => return Err(AccessorProblem::ComponentNotAmong(expect.components)),
    };
    let is_int = component != ComponentType::F32;
    let required = match expect.integers {
        Integers::Normalized => Some(true),
        Integers::AsIntegers => Some(false),
        Integers::Either => None,
    };
    if let Some(required) = required.filter(|&r| is_int && r != a.normalized) {
        return Err(AccessorProblem::Normalization { required });
    }
    let count = checked_count(a)?;
    let comps = type_.multiplicity() as u64;
    let norm = a.normalized;
    let elements =
        |view, offset, count| read_view(root, buffers, view, offset, count, comps, component, norm);
    let mut out = match a.buffer_view.map(|v| v.value()) {
        Some(view) => elements(view, a.byte_offset.map_or(0, |o| o.0), count)?,
        None => vec![[0.0; 4]; zero_count(a, count)?],
    };
    if let Some(sparse) = &a.sparse {
        substitute(root, buffers, sparse, &mut out, elements)?;
    }
    Ok(out)
}

/// The accessor's element count, within 1..=[`MAX_ACCESSOR_COUNT`].
fn checked_count(a: &json::Accessor) -> Result<u64, AccessorProblem> {
    match a.count.0 {
        count @ 1..=MAX_ACCESSOR_COUNT => Ok(count),
        count => Err(AccessorProblem::Count(count)),
    }
}

/// How many zeros an accessor without a bufferView stands for: it is all zeros, which only
/// sparse values make useful, and a few bytes of JSON must not allocate gigabytes of them.
fn zero_count(a: &json::Accessor, count: u64) -> Result<usize, AccessorProblem> {
    if a.sparse.is_none() {
        Err(AccessorProblem::ZerosOnly)
    } else if count > MAX_ZERO_ACCESSOR_COUNT {
        Err(AccessorProblem::TooManyZeros(count))
    } else {
        Ok(count as usize)
    }
}

/// Applies a sparse substitution to `out` (the base: its bufferView's elements, or zeros):
/// `sparse.count` of its elements replaced by values that `read_values(view, offset, n)` reads.
/// The indices must be unsigned, strictly increasing and below the base's count, so each
/// replaced element exists and is replaced once.
fn substitute<T>(
    root: &Root,
    buffers: &[Vec<u8>],
    sparse: &json::accessor::sparse::Sparse,
    out: &mut [T],
    read_values: impl FnOnce(usize, u64, u64) -> Result<Vec<T>, AccessorProblem>,
) -> Result<(), AccessorProblem> {
    let count = out.len() as u64;
    let n = sparse.count.0;
    if n == 0 || n > count {
        return Err(AccessorProblem::SparseCount { sparse: n, count });
    }
    let indices = sparse_indices(root, buffers, &sparse.indices, n)?;
    if let Some(w) = indices.windows(2).find(|w| w[0] >= w[1]) {
        return Err(AccessorProblem::SparseIndicesNotIncreasing(w[0], w[1]));
    }
    if let Some(&index) = indices.last().filter(|&&i| u64::from(i) >= count) {
        return Err(AccessorProblem::SparseIndexPastCount { index, count });
    }
    let values = read_values(
        sparse.values.buffer_view.value(),
        sparse.values.byte_offset.0,
        n,
    )
    .map_err(|problem| AccessorProblem::SparseValues(Box::new(problem)))?;
    for (&i, v) in indices.iter().zip(values) {
        out[i as usize] = v;
    }
    Ok(())
}

/// The sparse substitution's indices: `n` unsigned integers, tightly packed in their view.
fn sparse_indices(
    root: &Root,
    buffers: &[Vec<u8>],
    indices: &json::accessor::sparse::Indices,
    n: u64,
) -> Result<Vec<u32>, AccessorProblem> {
    let size = match indices.component_type {
        Checked::Valid(json::accessor::IndexComponentType(c)) => unsigned_size(c),
        Checked::Invalid => None,
    }
    .ok_or(AccessorProblem::SparseIndicesNotUnsigned)?;
    read_integers(
        root,
        buffers,
        indices.buffer_view.value(),
        indices.byte_offset.0,
        n,
        size,
    )
    .map_err(|problem| AccessorProblem::SparseIndices(Box::new(problem)))
}

/// The byte size of an unsigned integer component (`None`: not one).
fn unsigned_size(c: ComponentType) -> Option<u64> {
    match c {
        ComponentType::U8 => Some(1),
        ComponentType::U16 => Some(2),
        ComponentType::U32 => Some(4),
        _ => None,
    }
}

/// `n` unsigned integers of `size` bytes, tightly packed in bufferView `view` from `offset`.
fn read_integers(
    root: &Root,
    buffers: &[Vec<u8>],
    view: usize,
    offset: u64,
    n: u64,
    size: u64,
) -> Result<Vec<u32>, AccessorProblem> {
    let bytes = view_bytes(root, buffers, view)?;
    let end = n
        .checked_mul(size)
        .and_then(|v| v.checked_add(offset))
        .filter(|&e| e <= bytes.len() as u64)
        .ok_or(AccessorProblem::IntegersPastView {
            count: n,
            size,
            offset,
            view,
            len: bytes.len(),
        })?;
    Ok(integers(&bytes[offset as usize..end as usize], size))
}

/// Little-endian unsigned integers of `size` (1, 2 or 4) bytes each.
fn integers(data: &[u8], size: u64) -> Vec<u32> {
    match size {
        1 => data.iter().map(|&b| u32::from(b)).collect(),
        2 => data
            .chunks_exact(2)
            .map(|c| u32::from(u16::from_le_bytes([c[0], c[1]])))
            .collect(),
        _ => data
            .chunks_exact(4)
            .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect(),
    }
}

/// `count` elements of `comps` components from bufferView `view_index` at `offset`, with the
/// view's stride (tightly packed without one): every offset checked before a byte is read.
#[allow(clippy::too_many_arguments)]
fn read_view(
    root: &Root,
    buffers: &[Vec<u8>],
    view_index: usize,
    offset: u64,
    count: u64,
    comps: u64,
    component: ComponentType,
    norm: bool,
) -> Result<Vec<[f32; 4]>, AccessorProblem> {
    let csize = component.size() as u64;
    let elem = comps * csize;
    let view = root
        .buffer_views
        .get(view_index)
        .ok_or(ViewError::Missing(view_index))?;
    let bytes = view_bytes(root, buffers, view_index)?;
    if !offset.is_multiple_of(csize) {
        return Err(AccessorProblem::Misaligned {
            offset,
            align: csize,
        });
    }
    let stride = match view.byte_stride {
        Some(s) => {
            let s = s.0 as u64;
            if s < elem || !s.is_multiple_of(csize) || !(4..=252).contains(&s) {
                return Err(AccessorProblem::Stride {
                    stride: s,
                    element: elem,
                });
            }
            s
        }
        None => elem,
    };
    let needed = (count - 1)
        .checked_mul(stride)
        .and_then(|v| v.checked_add(offset))
        .and_then(|v| v.checked_add(elem))
        .ok_or(AccessorProblem::Overflow)?;
    if needed > bytes.len() as u64 {
        return Err(AccessorProblem::ElementsPastView {
            count,
            offset,
            stride,
            needed,
            view: view_index,
            len: bytes.len(),
        });
    }
    let mut out = Vec::with_capacity(count as usize);
    for e in 0..count {
        let base = (offset + e * stride) as usize;
        let mut v = [0.0f32; 4];
        for (c, slot) in v.iter_mut().enumerate().take(comps as usize) {
            let p = base + c * csize as usize;
            // In bounds: p + csize <= base + elem <= needed <= bytes.len().
            *slot = match component {
                ComponentType::F32 => {
                    f32::from_le_bytes([bytes[p], bytes[p + 1], bytes[p + 2], bytes[p + 3]])
                }
                ComponentType::U32 => {
                    u32::from_le_bytes([bytes[p], bytes[p + 1], bytes[p + 2], bytes[p + 3]]) as f32
                }
                ComponentType::U16 => {
                    let x = u16::from_le_bytes([bytes[p], bytes[p + 1]]) as f32;
                    if norm {
                        x / 65535.0
                    } else {
                        x
                    }
                }
                ComponentType::U8 => {
                    let x = f32::from(bytes[p]);
                    if norm {
                        x / 255.0
                    } else {
                        x
                    }
                }
                ComponentType::I16 => {
                    let x = f32::from(i16::from_le_bytes([bytes[p], bytes[p + 1]]));
                    if norm {
                        (x / 32767.0).max(-1.0)
                    } else {
                        x
                    }
                }
                ComponentType::I8 => {
                    let x = f32::from(bytes[p] as i8);
                    if norm {
                        (x / 127.0).max(-1.0)
                    } else {
                        x
                    }
                }
            };
        }
        if !v.iter().all(|x| x.is_finite()) {
            return Err(AccessorProblem::ElementNotFinite(e));
        }
        out.push(v);
    }
    Ok(out)
}

/// What a dense reader asks of its accessor's bufferView, in its own words where it is refused.
struct DenseRules {
    /// Why sparse values are refused (`None`: the caller substitutes them afterwards).
    sparse: Option<&'static str>,
    no_view: &'static str,
    /// The only byteStride the view may declare (`None`: it may declare none).
    stride: Option<u64>,
    bad_stride: &'static str,
    /// What byteOffset must be a multiple of (the component size).
    align: u64,
}

/// A dense accessor's checked header: its element count and its bytes, from `offset` on, in
/// bufferView `view` (whose length is not yet checked against the count).
struct DenseView<'a> {
    count: u64,
    offset: u64,
    view: usize,
    bytes: &'a [u8],
}

/// The checks [`read_matrices`] and [`read_indices`] share, in the order both make them: sparse
/// values where refused, a count within limits, a bufferView that exists with an allowed stride
/// and lies inside its buffer, and an aligned byteOffset.
fn dense_view<'a>(
    root: &Root,
    buffers: &'a [Vec<u8>],
    a: &json::Accessor,
    rules: &DenseRules,
) -> Result<DenseView<'a>, AccessorProblem> {
    if let (Some(why), Some(_)) = (rules.sparse, &a.sparse) {
        return Err(AccessorProblem::Unsupported(why));
    }
    let count = checked_count(a)?;
    let view_index = a
        .buffer_view
        .map(|v| v.value())
        .ok_or(AccessorProblem::Unsupported(rules.no_view))?;
    let view = root
        .buffer_views
        .get(view_index)
        .ok_or(ViewError::Missing(view_index))?;
    if view
        .byte_stride
        .is_some_and(|s| Some(s.0 as u64) != rules.stride)
    {
        return Err(AccessorProblem::Unsupported(rules.bad_stride));
    }
    let bytes = view_bytes(root, buffers, view_index)?;
    let offset = a.byte_offset.map_or(0, |o| o.0);
    if !offset.is_multiple_of(rules.align) {
        return Err(AccessorProblem::Misaligned {
            offset,
            align: rules.align,
        });
    }
    Ok(DenseView {
        count,
        offset,
        view: view_index,
        bytes,
    })
}

/// Reads accessor `index` as column-major float MAT4s (a skin's `inverseBindMatrices`), checked
/// as [`read_accessor`] checks (sparse values are refused: no exporter writes them for matrices).
pub fn read_matrices(
    root: &Root,
    buffers: &[Vec<u8>],
    index: usize,
    what: &'static str,
) -> Result<Vec<glam::Mat4>, AccessorError> {
    let a = accessor(root, index, what)?;
    matrices(root, buffers, a).map_err(|problem| AccessorError::Bad {
        what,
        index,
        problem,
    })
}

fn matrices(
    root: &Root,
    buffers: &[Vec<u8>],
    a: &json::Accessor,
) -> Result<Vec<glam::Mat4>, AccessorProblem> {
    let floats = matches!(
        a.component_type,
        Checked::Valid(json::accessor::GenericComponentType(ComponentType::F32))
    );
    if a.type_ != Checked::Valid(Type::Mat4) || !floats {
        return Err(AccessorProblem::Unsupported("must be MAT4 of floats"));
    }
    const ELEMENT: u64 = 64;
    let rules = DenseRules {
        sparse: Some("sparse matrices are not supported"),
        no_view: "has no bufferView",
        stride: Some(ELEMENT),
        bad_stride: "a matrix bufferView must be tightly packed",
        align: 4,
    };
    let DenseView {
        count,
        offset,
        view,
        bytes,
    } = dense_view(root, buffers, a, &rules)?;
    let end = count
        .checked_mul(ELEMENT)
        .and_then(|v| v.checked_add(offset))
        .filter(|&e| e <= bytes.len() as u64)
        .ok_or(AccessorProblem::MatricesPastView {
            count,
            offset,
            view,
            len: bytes.len(),
        })?;
    let mut out = Vec::with_capacity(count as usize);
    for (e, element) in bytes[offset as usize..end as usize]
        .chunks_exact(ELEMENT as usize)
        .enumerate()
    {
        let mut m = [0.0f32; 16];
        for (slot, b) in m.iter_mut().zip(element.chunks_exact(4)) {
            *slot = f32::from_le_bytes([b[0], b[1], b[2], b[3]]);
        }
        let m = glam::Mat4::from_cols_array(&m);
        if !m.is_finite() {
            return Err(AccessorProblem::MatrixNotFinite(e));
        }
        out.push(m);
    }
    Ok(out)
}

/// Reads an index accessor as u32 (f32 cannot hold every u32 exactly, so this has its own path):
/// its bufferView's integers, or zeros where it has none, with any sparse substitution applied
/// (the substituted values are integers of the accessor's own component type, tightly packed).
pub fn read_indices(
    root: &Root,
    buffers: &[Vec<u8>],
    index: usize,
) -> Result<Vec<u32>, AccessorError> {
    let what = "indices";
    let a = accessor(root, index, what)?;
    indices(root, buffers, a).map_err(|problem| AccessorError::Bad {
        what,
        index,
        problem,
    })
}

fn indices(
    root: &Root,
    buffers: &[Vec<u8>],
    a: &json::Accessor,
) -> Result<Vec<u32>, AccessorProblem> {
    if a.type_ != Checked::Valid(Type::Scalar) {
        return Err(AccessorProblem::Unsupported("type must be SCALAR"));
    }
    let size = match a.component_type {
        Checked::Valid(json::accessor::GenericComponentType(c)) => unsigned_size(c),
        Checked::Invalid => None,
    }
    .ok_or(AccessorProblem::Unsupported(
        "componentType must be an unsigned integer",
    ))?;
    let mut out = if a.buffer_view.is_none() && a.sparse.is_some() {
        vec![0; zero_count(a, checked_count(a)?)?]
    } else {
        let rules = DenseRules {
            sparse: None,
            no_view: "indices need a bufferView",
            stride: None,
            bad_stride: "an index bufferView must not have a byteStride",
            align: size,
        };
        let DenseView {
            count,
            offset,
            view,
            bytes,
        } = dense_view(root, buffers, a, &rules)?;
        let needed = count
            .checked_mul(size)
            .and_then(|v| v.checked_add(offset))
            .ok_or(AccessorProblem::Overflow)?;
        if needed > bytes.len() as u64 {
            return Err(AccessorProblem::IndicesPastView {
                count,
                offset,
                needed,
                view,
                len: bytes.len(),
            });
        }
        integers(&bytes[offset as usize..needed as usize], size)
    };
    if let Some(sparse) = &a.sparse {
        substitute(root, buffers, sparse, &mut out, |view, offset, n| {
            read_integers(root, buffers, view, offset, n, size)
        })?;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The readers' checks name the accessor and the problem they find.
    #[test]
    fn accessor_errors_name_the_accessor_and_the_problem() {
        let root = Root::from_slice(
            br#"{"asset": {"version": "2.0"}, "buffers": [{"byteLength": 16}],
                "bufferViews": [{"buffer": 0, "byteLength": 16},
                                {"buffer": 0, "byteLength": 16, "byteStride": 4}],
                "accessors": [
                  {"bufferView": 0, "byteOffset": 1, "componentType": 5123, "count": 2, "type": "SCALAR"},
                  {"bufferView": 1, "componentType": 5125, "count": 1, "type": "SCALAR"},
                  {"bufferView": 0, "componentType": 5126, "count": 1, "type": "MAT4"},
                  {"componentType": 5125, "count": 1, "type": "SCALAR"}]}"#,
        )
        .expect("valid JSON");
        let buffers = vec![vec![0u8; 16]];
        let indices = |i| read_indices(&root, &buffers, i).unwrap_err().to_string();
        assert_eq!(indices(9), "indices: accessor 9 does not exist");
        assert_eq!(
            indices(0),
            "indices (accessor 0): byteOffset 1 is not a multiple of 2"
        );
        assert_eq!(
            indices(1),
            "indices (accessor 1): an index bufferView must not have a byteStride"
        );
        assert_eq!(
            indices(3),
            "indices (accessor 3): indices need a bufferView"
        );
        assert_eq!(
            read_matrices(&root, &buffers, 2, "inverseBindMatrices")
                .unwrap_err()
                .to_string(),
            "inverseBindMatrices (accessor 2): 1 matrices from offset 0 run past bufferView 0 (16 bytes)"
        );
    }

    /// A sparse index accessor: its base bufferView's indices (or zeros without one) with the
    /// substituted values of its own component type; substitutions past the count are refused.
    #[test]
    fn sparse_indices_substitute_their_values() {
        // Bytes 0..6: u16 base indices 0 1 2; 6..8: sparse index 1; 8..10: value 7;
        // 10..14: sparse indices 0 2; 14..18: values 5 6.
        let mut bin = Vec::new();
        for v in [0u16, 1, 2, 1, 7, 0, 2, 5, 6] {
            bin.extend_from_slice(&v.to_le_bytes());
        }
        let root = Root::from_slice(
            br#"{"asset": {"version": "2.0"}, "buffers": [{"byteLength": 18}],
                "bufferViews": [{"buffer": 0, "byteLength": 6},
                                {"buffer": 0, "byteOffset": 6, "byteLength": 12}],
                "accessors": [
                  {"bufferView": 0, "componentType": 5123, "count": 3, "type": "SCALAR",
                   "sparse": {"count": 1, "indices": {"bufferView": 1, "componentType": 5123},
                              "values": {"bufferView": 1, "byteOffset": 2}}},
                  {"componentType": 5123, "count": 3, "type": "SCALAR",
                   "sparse": {"count": 2, "indices": {"bufferView": 1, "byteOffset": 4, "componentType": 5121},
                              "values": {"bufferView": 1, "byteOffset": 8}}},
                  {"componentType": 5123, "count": 3, "type": "SCALAR",
                   "sparse": {"count": 2, "indices": {"bufferView": 1, "byteOffset": 4, "componentType": 5123},
                              "values": {"bufferView": 1, "byteOffset": 10}}},
                  {"componentType": 5123, "count": 3, "type": "SCALAR",
                   "sparse": {"count": 2, "indices": {"bufferView": 1, "byteOffset": 4, "componentType": 5123},
                              "values": {"bufferView": 1, "byteOffset": 8}}}]}"#,
        )
        .expect("valid JSON");
        let buffers = vec![bin];
        assert_eq!(read_indices(&root, &buffers, 0).expect("reads"), [0, 7, 2]);
        // u8 sparse indices 0 and 2 read from the bytes of the u16 0 (00 00): [0, 0] does not
        // increase.
        assert_eq!(
            read_indices(&root, &buffers, 1).unwrap_err().to_string(),
            "indices (accessor 1): sparse indices must increase (0 then 0)"
        );
        // u16 sparse indices 0 and 2 over zeros, with the values 5 and 6.
        assert_eq!(read_indices(&root, &buffers, 3).expect("reads"), [5, 0, 6]);
        // The same with the values two bytes further on: one runs past the view.
        assert_eq!(
            read_indices(&root, &buffers, 2).unwrap_err().to_string(),
            "indices (accessor 2): sparse values: 2 of 2 bytes from offset 10 run past bufferView 1 (12 bytes)"
        );
    }
}
