//! Accessors: bounds-checked reads of any component type.

use std::cell::RefCell;

use glam::Vec3;
use gltf::json;
use json::accessor::{ComponentType, Type as AccessorType};
use json::validation::Checked;

use super::container::Files;
use super::{GltfErrorKind, Refused};
use super::{Warnings, MAX_IMPLIED_ELEMENTS};

/// The parsed document, its buffers' bytes, and where its other files come from.
pub(super) struct Source<'f> {
    pub(super) root: json::Root,
    pub(super) buffers: Vec<Vec<u8>>,
    pub(super) files: &'f Files<'f>,
    /// Warnings about the data read (min/max that do not match it, unordered sparse
    /// indices), joined to the loader's at the end.
    pub(super) notes: RefCell<Warnings>,
}

/// The shape of the elements an accessor or a sparse part of one reads.
#[derive(Clone, Copy)]
struct Layout {
    count: usize,
    dims: usize,
    component: ComponentType,
    normalized: bool,
}

/// How many elements an accessor may have: exactly one per vertex, or up to a limit.
#[derive(Clone, Copy)]
pub(super) enum Expect {
    Exactly(usize),
    AtMost(usize, &'static str),
}

/// A checked run of elements in a buffer view, ready to be read.
struct Dense<'s> {
    bytes: &'s [u8],
    offset: usize,
    stride: usize,
    layout: Layout,
}

impl Dense<'_> {
    /// Calls `sink(element · dims + component, value)` for every component.
    fn for_each(&self, mut sink: impl FnMut(usize, f64)) {
        let size = self.layout.component.size();
        for e in 0..self.layout.count {
            for c in 0..self.layout.dims {
                let at = self.offset + e * self.stride + c * size;
                sink(
                    e * self.layout.dims + c,
                    component(&self.bytes[at..at + size], self.layout.component, self.layout.normalized),
                );
            }
        }
    }
}

impl Source<'_> {
    pub(super) fn accessor(&self, index: usize) -> Result<&json::Accessor, Refused> {
        let n = self.root.accessors.len();
        self.root
            .accessors
            .get(index)
            .ok_or_else(|| format!("accessor {index} does not exist ({n} accessors)").into())
    }

    /// The element count of an accessor, checked against `expect` before anything is read.
    pub(super) fn count(&self, index: usize, what: &str, expect: Expect) -> Result<usize, Refused> {
        let count = self.accessor(index)?.count.0;
        match expect {
            Expect::Exactly(n) if count != n as u64 => {
                Err(format!("accessor {index} ({what}) has {count} elements but POSITION has {n}").into())
            }
            Expect::AtMost(limit, unit) if count > limit as u64 => Err(Refused::new(
                GltfErrorKind::Limit,
                format!(
                    "accessor {index} ({what}) has {count} elements: more than this loader accepts ({unit})"
                ),
            )),
            _ => Ok(count as usize),
        }
    }

    /// Reads accessor `index` as `count × dims` values (normalised integers become [0, 1]
    /// or [-1, 1]), converted by `conv`. `dims` lists the element sizes allowed. Every
    /// range is checked before the output is allocated.
    pub(super) fn read<T: Copy + Default + Into<f64>>(
        &self,
        index: usize,
        what: &str,
        dims: &[usize],
        expect: Expect,
        conv: fn(f64) -> T,
    ) -> Result<(Vec<T>, usize), Refused> {
        let count = self.count(index, what, expect)?;
        let acc = self.accessor(index)?;
        let describe = || format!("accessor {index} ({what})");
        let (Checked::Valid(ty), Checked::Valid(component)) = (acc.type_, acc.component_type) else {
            return Err(format!("{} has an unknown type or component type", describe()).into());
        };
        let d = ty.multiplicity();
        if !dims.contains(&d) || matches!(ty, AccessorType::Mat2 | AccessorType::Mat3 | AccessorType::Mat4) {
            return Err(format!("{} has {d} components per element, expected {dims:?}", describe()).into());
        }
        let layout = Layout { count, dims: d, component: component.0, normalized: acc.normalized };
        let dense = match acc.buffer_view {
            Some(view) => Some(
                self.dense(view.value(), acc.byte_offset.map_or(0, |o| o.0), layout)
                    .map_err(|e| e.within(&describe()))?,
            ),
            None if count > MAX_IMPLIED_ELEMENTS => {
                let sparse = acc.sparse.as_ref().map_or(0, |s| s.count.0);
                let message = format!(
                    "{} has no bufferView, so its {count} elements are zeros but for {sparse} sparse ones: \
                     more than the {MAX_IMPLIED_ELEMENTS} the loader builds from nothing (MAX_IMPLIED_ELEMENTS)",
                    describe()
                );
                return Err(Refused::new(GltfErrorKind::Limit, message));
            }
            None => None, // All zeros (then, usually, sparse).
        };
        let mut out = vec![T::default(); count * d];
        if let Some(dense) = dense {
            dense.for_each(|i, v| out[i] = conv(v));
        }
        if let Some(sparse) = &acc.sparse {
            self.apply_sparse(sparse, layout, &mut out, conv)
                .map_err(|e| e.within(&format!("{} (sparse)", describe())))?;
            if sparse_unordered(self, sparse) {
                self.notes.borrow_mut().add("sparse order", || {
                    format!("{}: its sparse indices are not strictly increasing (glTF requires it): applied in order", describe())
                });
            }
        }
        self.check_bounds(acc, layout, &out, &describe);
        Ok((out, d))
    }

    /// Warns where an accessor's declared min or max is not its data's (glTF requires
    /// them exact; some renderers cull with them). Declared values are in the
    /// component's own units, so normalised ones are normalised as the data was.
    fn check_bounds<T: Copy + Into<f64>>(
        &self,
        acc: &json::Accessor,
        layout: Layout,
        data: &[T],
        describe: &dyn Fn() -> String,
    ) {
        let d = layout.dims;
        type Pick = fn(f64, f64) -> f64;
        for (key, declared, pick) in [("min", &acc.min, f64::min as Pick), ("max", &acc.max, f64::max)] {
            let Some(declared) = declared.as_ref().and_then(|v| v.as_array()) else { continue };
            let declared: Vec<f64> = (declared.iter())
                .map(|v| normalize(v.as_f64().unwrap_or(f64::NAN), layout.component, layout.normalized))
                .collect();
            // NaN data is refused or warned about where it is read; it matches anything here.
            let actual =
                (0..d).map(|c| data.iter().skip(c).step_by(d).map(|&v| v.into()).fold(f64::NAN, pick));
            let close = |(a, e): (f64, &f64)| a.is_nan() || (a - e).abs() <= 1e-6 * a.abs().max(1.0);
            if declared.len() != d || !actual.zip(&declared).all(close) {
                self.notes.borrow_mut().add(&format!("bounds {key}"), || {
                    format!(
                        "{}: its declared {key} {declared:?} is not its data's (glTF requires them to match): \
                         the data is used",
                        describe()
                    )
                });
            }
        }
    }

    /// Overwrites the elements a sparse accessor lists (on top of the view or of zeros).
    fn apply_sparse<T: Copy + Default>(
        &self,
        sparse: &json::accessor::sparse::Sparse,
        layout: Layout,
        out: &mut [T],
        conv: fn(f64) -> T,
    ) -> Result<(), Refused> {
        let n = sparse.count.0;
        if n > layout.count as u64 {
            return Err(format!("{n} sparse elements in an accessor of {}", layout.count).into());
        }
        let Checked::Valid(index_type) = sparse.indices.component_type else {
            return Err("unknown sparse index component type".into());
        };
        let n = n as usize;
        let index_layout = Layout { count: n, dims: 1, component: index_type.0, normalized: false };
        let (view, offset) = (sparse.indices.buffer_view.value(), sparse.indices.byte_offset.0);
        let indices = self.dense(view, offset, index_layout)?;
        let (view, offset) = (sparse.values.buffer_view.value(), sparse.values.byte_offset.0);
        let values = self.dense(view, offset, Layout { count: n, ..layout })?;
        let mut targets = vec![0usize; n];
        indices.for_each(|i, v| targets[i] = v as usize);
        if let Some(&bad) = targets.iter().find(|&&t| t >= layout.count) {
            return Err(format!("sparse index {bad} is past the accessor's {} elements", layout.count).into());
        }
        let d = layout.dims;
        values.for_each(|i, v| out[targets[i / d] * d + i % d] = conv(v));
        Ok(())
    }

    /// Checks that the elements lie inside the view (and the view inside its buffer).
    fn dense(&self, view_index: usize, offset: u64, layout: Layout) -> Result<Dense<'_>, Refused> {
        let bytes = self.view_bytes(view_index)?;
        let view = &self.root.buffer_views[view_index];
        let element = (layout.component.size() * layout.dims) as u64;
        let stride = view.byte_stride.map_or(element, |s| s.0 as u64);
        if stride < element {
            return Err(format!(
                "bufferView {view_index} has a byteStride of {stride}, less than the {element}-byte element"
            )
            .into());
        }
        if layout.count > 0 {
            let needed = (layout.count as u64 - 1)
                .checked_mul(stride)
                .and_then(|n| n.checked_add(offset.checked_add(element)?));
            if needed.is_none_or(|n| n > bytes.len() as u64) {
                return Err(format!(
                    "{} elements from byte {offset} need {} bytes of bufferView {view_index}, which has {}: \
                     the accessor runs past the end of its data",
                    layout.count,
                    needed.map_or("too many".into(), |n| n.to_string()),
                    bytes.len()
                )
                .into());
            }
        }
        Ok(Dense { bytes, offset: offset as usize, stride: stride as usize, layout })
    }

    /// The bytes of a buffer view, checked against its buffer.
    pub(super) fn view_bytes(&self, view_index: usize) -> Result<&[u8], Refused> {
        let views = self.root.buffer_views.len();
        let view = self
            .root
            .buffer_views
            .get(view_index)
            .ok_or_else(|| format!("bufferView {view_index} does not exist ({views} bufferViews)"))?;
        let b = view.buffer.value();
        let buffer = self
            .buffers
            .get(b)
            .ok_or_else(|| format!("bufferView {view_index}: buffer {b} does not exist"))?;
        let start = view.byte_offset.map_or(0, |o| o.0);
        let end = start.checked_add(view.byte_length.0).filter(|&e| e <= buffer.len() as u64);
        let end = end.ok_or_else(|| {
            format!(
                "bufferView {view_index} (bytes {start}..{}) runs past the end of buffer {b} ({} bytes)",
                start.saturating_add(view.byte_length.0),
                buffer.len()
            )
        })?;
        Ok(&buffer[start as usize..end as usize])
    }
}

/// One little-endian component, normalised as glTF 2.0 §3.11 says when asked.
fn component(b: &[u8], ty: ComponentType, normalized: bool) -> f64 {
    let raw = match ty {
        ComponentType::I8 => b[0] as i8 as f64,
        ComponentType::U8 => b[0] as f64,
        ComponentType::I16 => i16::from_le_bytes([b[0], b[1]]) as f64,
        ComponentType::U16 => u16::from_le_bytes([b[0], b[1]]) as f64,
        ComponentType::U32 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
        ComponentType::F32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
    };
    normalize(raw, ty, normalized)
}

fn normalize(raw: f64, ty: ComponentType, normalized: bool) -> f64 {
    match (normalized, ty) {
        (true, ComponentType::I8) => (raw / 127.0).max(-1.0),
        (true, ComponentType::U8) => raw / 255.0,
        (true, ComponentType::I16) => (raw / 32767.0).max(-1.0),
        (true, ComponentType::U16) => raw / 65535.0,
        _ => raw,
    }
}

/// Whether a sparse accessor's indices fail to increase strictly (read again: they are
/// few, and were checked in range when applied).
fn sparse_unordered(src: &Source, sparse: &json::accessor::sparse::Sparse) -> bool {
    let Checked::Valid(index_type) = sparse.indices.component_type else { return false };
    let layout =
        Layout { count: sparse.count.0 as usize, dims: 1, component: index_type.0, normalized: false };
    let Ok(indices) = src.dense(sparse.indices.buffer_view.value(), sparse.indices.byte_offset.0, layout)
    else {
        return false;
    };
    let mut previous = -1.0;
    let mut unordered = false;
    indices.for_each(|_, v| {
        unordered |= v <= previous;
        previous = v;
    });
    unordered
}

pub(super) fn to_f32(v: f64) -> f32 {
    v as f32
}

pub(super) fn to_u32(v: f64) -> u32 {
    v as u32
}

pub(super) fn vec3s(flat: &[f32]) -> Vec<Vec3> {
    flat.chunks_exact(3).map(Vec3::from_slice).collect()
}
