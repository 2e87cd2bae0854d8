//! A compact binary form of the solver's data (meshes, strokes, regions, designs, quality,
//! features and edited meshes), for
//! handing a solve to another thread (the page's Web Worker) and its result back. Little-endian,
//! no schema: both ends run the same build. Reading checks every length against what is left, so
//! damaged bytes give an error, never a panic or a huge allocation.

use thiserror::Error;

use crate::design::{Design, Quality, Timings};
use crate::feature::{
    Direction, Edited, FamilyChoice, FeatureSpec, FeatureTimings, Profile, Resolved,
};
use crate::field::Field;
use crate::geometry::DVec3;
use crate::quality::AngleStats;
use crate::region::RegionSpec;
use crate::stroke::{Family, Inserted, InsertedStroke, StrokeInput};
use crate::{MeshReport, TriMesh};

/// Why bytes could not be read back.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum PackError {
    /// The bytes end early.
    #[error("packed data ends early")]
    Truncated,
    /// A value that is not one of the allowed ones.
    #[error("packed data is damaged: {0}")]
    Invalid(&'static str),
}

/// Appends values to a byte buffer.
#[derive(Debug, Default)]
pub struct Writer {
    bytes: Vec<u8>,
}

impl Writer {
    /// An empty buffer.
    pub fn new() -> Self {
        Self::default()
    }

    /// An empty buffer with room for `bytes` (a large result then grows in one piece).
    pub fn with_capacity(bytes: usize) -> Self {
        Self {
            bytes: Vec::with_capacity(bytes),
        }
    }

    /// The bytes written.
    pub fn finish(self) -> Vec<u8> {
        self.bytes
    }

    /// Writes one value.
    pub fn put<T: Pack>(&mut self, value: &T) -> &mut Self {
        value.pack(self);
        self
    }

    /// Writes plain values (numbers, arrays of them) as they lie in memory, in one copy: for
    /// the large arrays of meshes. [`Reader::pods`] reads them back.
    /// The items start at an offset that is a multiple of their alignment (zeros pad it), so a
    /// reader of an aligned buffer takes them in one copy.
    pub fn pods<T: bytemuck::Pod>(&mut self, items: &[T]) -> &mut Self {
        items.len().pack(self);
        let pad = self.bytes.len().next_multiple_of(std::mem::align_of::<T>()) - self.bytes.len();
        self.bytes.resize(self.bytes.len() + pad, 0);
        self.raw(bytemuck::cast_slice(items));
        self
    }

    fn raw(&mut self, b: &[u8]) {
        self.bytes.extend_from_slice(b);
    }
}

/// Reads values back from bytes written by [`Writer`].
#[derive(Debug)]
pub struct Reader<'a> {
    bytes: &'a [u8],
    /// How many bytes there were at the start (offsets for [`Writer::pods`]'s padding).
    total: usize,
}

impl<'a> Reader<'a> {
    /// Reads from `bytes`.
    pub fn new(bytes: &'a [u8]) -> Self {
        Reader {
            bytes,
            total: bytes.len(),
        }
    }

    /// Reads one value.
    pub fn get<T: Pack>(&mut self) -> Result<T, PackError> {
        T::unpack(self)
    }

    /// Whether everything was read.
    pub fn is_empty(&self) -> bool {
        self.bytes.is_empty()
    }

    fn take<const N: usize>(&mut self) -> Result<[u8; N], PackError> {
        let (head, rest) = self
            .bytes
            .split_first_chunk::<N>()
            .ok_or(PackError::Truncated)?;
        self.bytes = rest;
        Ok(*head)
    }

    /// Reads what [`Writer::pods`] wrote (both ends run the same build, so the byte order is
    /// the same).
    pub fn pods<T: bytemuck::Pod>(&mut self) -> Result<Vec<T>, PackError> {
        let size = std::mem::size_of::<T>();
        if size == 0 {
            return Err(PackError::Invalid("empty type"));
        }
        let n = self.count(size)?;
        let at = self.total - self.bytes.len();
        let pad = self.take_slice(at.next_multiple_of(std::mem::align_of::<T>()) - at)?;
        if pad.iter().any(|&b| b != 0) {
            return Err(PackError::Invalid("padding"));
        }
        let bytes = self.take_slice(n * size)?;
        let mut v: Vec<T> = Vec::with_capacity(n);
        match bytemuck::try_cast_slice::<u8, T>(bytes) {
            Ok(values) => v.extend_from_slice(values),
            // (Not aligned for `T` where it lies.)
            Err(_) => v.extend(
                bytes
                    .chunks_exact(size)
                    .map(bytemuck::pod_read_unaligned::<T>),
            ),
        }
        Ok(v)
    }

    fn take_slice(&mut self, n: usize) -> Result<&'a [u8], PackError> {
        if n > self.bytes.len() {
            return Err(PackError::Truncated);
        }
        let (head, rest) = self.bytes.split_at(n);
        self.bytes = rest;
        Ok(head)
    }

    /// A count of items of at least `item_bytes` each, checked against the bytes left.
    fn count(&mut self, item_bytes: usize) -> Result<usize, PackError> {
        let n = u64::from_le_bytes(self.take::<8>()?);
        let n = usize::try_from(n).map_err(|_| PackError::Truncated)?;
        if n.saturating_mul(item_bytes.max(1)) > self.bytes.len() {
            return Err(PackError::Truncated);
        }
        Ok(n)
    }
}

/// A value with a binary form.
pub trait Pack: Sized {
    /// Smallest number of bytes one value takes (bounds the counts a reader accepts).
    const MIN_BYTES: usize = 1;
    /// Writes the value.
    fn pack(&self, w: &mut Writer);
    /// Reads a value.
    fn unpack(r: &mut Reader) -> Result<Self, PackError>;
    /// Writes values (a [`Vec`]'s items; numbers override it to write them in one go).
    fn pack_many(items: &[Self], w: &mut Writer) {
        for x in items {
            x.pack(w);
        }
    }
    /// Reads `n` values (a [`Vec`]'s items; numbers override it to read them in one go).
    fn unpack_many(r: &mut Reader, n: usize) -> Result<Vec<Self>, PackError> {
        let mut v = Vec::with_capacity(n);
        for _ in 0..n {
            v.push(Self::unpack(r)?);
        }
        Ok(v)
    }
}

macro_rules! pack_number {
    ($t:ty, $n:literal) => {
        impl Pack for $t {
            const MIN_BYTES: usize = $n;
            fn pack(&self, w: &mut Writer) {
                w.raw(&self.to_le_bytes());
            }
            fn unpack(r: &mut Reader) -> Result<Self, PackError> {
                Ok(<$t>::from_le_bytes(r.take::<$n>()?))
            }
            fn pack_many(items: &[Self], w: &mut Writer) {
                if cfg!(target_endian = "little") {
                    w.raw(bytemuck::cast_slice(items));
                } else {
                    for x in items {
                        x.pack(w);
                    }
                }
            }
            fn unpack_many(r: &mut Reader, n: usize) -> Result<Vec<Self>, PackError> {
                let bytes = r.take_slice(n.checked_mul($n).ok_or(PackError::Truncated)?)?;
                let mut v: Vec<$t> = Vec::with_capacity(n);
                match bytemuck::try_cast_slice::<u8, $t>(bytes) {
                    // The bytes are the values as they lie in memory (and aligned): one copy.
                    Ok(values) if cfg!(target_endian = "little") => v.extend_from_slice(values),
                    _ => v.extend(
                        bytes
                            .chunks_exact($n)
                            .map(|c| <$t>::from_le_bytes(c.try_into().unwrap_or([0; $n]))),
                    ),
                }
                Ok(v)
            }
        }
    };
}

pack_number!(u8, 1);
pack_number!(u32, 4);
pack_number!(f32, 4);
pack_number!(u64, 8);
pack_number!(i64, 8);
pack_number!(f64, 8);

impl Pack for usize {
    const MIN_BYTES: usize = 8;
    fn pack(&self, w: &mut Writer) {
        (*self as u64).pack(w);
    }
    fn unpack(r: &mut Reader) -> Result<Self, PackError> {
        usize::try_from(u64::unpack(r)?).map_err(|_| PackError::Invalid("count too large"))
    }
}

impl Pack for bool {
    fn pack(&self, w: &mut Writer) {
        u8::from(*self).pack(w);
    }
    fn unpack(r: &mut Reader) -> Result<Self, PackError> {
        match u8::unpack(r)? {
            0 => Ok(false),
            1 => Ok(true),
            _ => Err(PackError::Invalid("flag")),
        }
    }
}

impl<T: Pack, const N: usize> Pack for [T; N] {
    const MIN_BYTES: usize = N * T::MIN_BYTES;
    fn pack(&self, w: &mut Writer) {
        for x in self {
            x.pack(w);
        }
    }
    fn unpack(r: &mut Reader) -> Result<Self, PackError> {
        // (No allocation per array: meshes hold millions of them.)
        let mut failed = None;
        let items: [Option<T>; N] = std::array::from_fn(|_| {
            if failed.is_some() {
                return None;
            }
            T::unpack(r).map_err(|e| failed = Some(e)).ok()
        });
        match failed {
            Some(e) => Err(e),
            None => Ok(items.map(|x| x.expect("every item was read"))),
        }
    }
    fn pack_many(items: &[Self], w: &mut Writer) {
        T::pack_many(items.as_flattened(), w);
    }
    fn unpack_many(r: &mut Reader, n: usize) -> Result<Vec<Self>, PackError> {
        let mut flat =
            T::unpack_many(r, n.checked_mul(N).ok_or(PackError::Truncated)?)?.into_iter();
        Ok((0..n)
            .map(|_| std::array::from_fn(|_| flat.next().expect("n * N items were read")))
            .collect())
    }
}

impl<A: Pack, B: Pack> Pack for (A, B) {
    const MIN_BYTES: usize = A::MIN_BYTES + B::MIN_BYTES;
    fn pack(&self, w: &mut Writer) {
        w.put(&self.0).put(&self.1);
    }
    fn unpack(r: &mut Reader) -> Result<Self, PackError> {
        Ok((r.get()?, r.get()?))
    }
}

impl<A: Pack, B: Pack, C: Pack> Pack for (A, B, C) {
    const MIN_BYTES: usize = A::MIN_BYTES + B::MIN_BYTES + C::MIN_BYTES;
    fn pack(&self, w: &mut Writer) {
        w.put(&self.0).put(&self.1).put(&self.2);
    }
    fn unpack(r: &mut Reader) -> Result<Self, PackError> {
        Ok((r.get()?, r.get()?, r.get()?))
    }
}

impl<T: Pack> Pack for Vec<T> {
    const MIN_BYTES: usize = 8;
    fn pack(&self, w: &mut Writer) {
        self.len().pack(w);
        T::pack_many(self, w);
    }
    fn unpack(r: &mut Reader) -> Result<Self, PackError> {
        let n = r.count(T::MIN_BYTES)?;
        T::unpack_many(r, n)
    }
}

impl<T: Pack> Pack for Option<T> {
    fn pack(&self, w: &mut Writer) {
        self.is_some().pack(w);
        if let Some(x) = self {
            x.pack(w);
        }
    }
    fn unpack(r: &mut Reader) -> Result<Self, PackError> {
        Ok(if bool::unpack(r)? {
            Some(T::unpack(r)?)
        } else {
            None
        })
    }
}

impl Pack for String {
    const MIN_BYTES: usize = 8;
    fn pack(&self, w: &mut Writer) {
        self.len().pack(w);
        w.raw(self.as_bytes());
    }
    fn unpack(r: &mut Reader) -> Result<Self, PackError> {
        let n = r.count(1)?;
        let (s, rest) = r.bytes.split_at(n);
        r.bytes = rest;
        String::from_utf8(s.to_vec()).map_err(|_| PackError::Invalid("text"))
    }
}

impl Pack for DVec3 {
    const MIN_BYTES: usize = 24;
    fn pack(&self, w: &mut Writer) {
        self.to_array().pack(w);
    }
    fn unpack(r: &mut Reader) -> Result<Self, PackError> {
        Ok(DVec3::from_array(r.get()?))
    }
}

impl Pack for Family {
    fn pack(&self, w: &mut Writer) {
        u8::from(*self == Family::V).pack(w);
    }
    fn unpack(r: &mut Reader) -> Result<Self, PackError> {
        match u8::unpack(r)? {
            0 => Ok(Family::U),
            1 => Ok(Family::V),
            _ => Err(PackError::Invalid("stroke family")),
        }
    }
}

impl TriMesh {
    /// About how many bytes its binary form takes (for [`Writer::with_capacity`]).
    pub fn packed_size(&self) -> usize {
        24 * self.vertex_count() + 12 * self.face_count() + 32
    }
}

impl Pack for TriMesh {
    const MIN_BYTES: usize = 16;
    fn pack(&self, w: &mut Writer) {
        w.pods(self.positions()).pods(self.faces());
    }
    fn unpack(r: &mut Reader) -> Result<Self, PackError> {
        let positions: Vec<[f64; 3]> = r.pods()?;
        let faces: Vec<[u32; 3]> = r.pods()?;
        TriMesh::new(positions, faces).map_err(|_| PackError::Invalid("mesh"))
    }
}

impl Pack for MeshReport {
    const MIN_BYTES: usize = 8 * 11 + 8 + 1 + 2 + 8;
    fn pack(&self, w: &mut Writer) {
        for n in [
            self.triangles,
            self.vertices,
            self.edges,
            self.components,
            self.boundary_loops,
            self.non_manifold_edges,
            self.inconsistent_edges,
            self.degenerate_faces,
            self.duplicate_faces,
            self.unreferenced_vertices,
            self.non_finite_vertices,
        ] {
            n.pack(w);
        }
        w.put(&self.euler_characteristic)
            .put(&self.genus)
            .put(&self.is_disc)
            .put(&self.is_closed)
            .put(&self.problems);
    }
    fn unpack(r: &mut Reader) -> Result<Self, PackError> {
        Ok(MeshReport {
            triangles: r.get()?,
            vertices: r.get()?,
            edges: r.get()?,
            components: r.get()?,
            boundary_loops: r.get()?,
            non_manifold_edges: r.get()?,
            inconsistent_edges: r.get()?,
            degenerate_faces: r.get()?,
            duplicate_faces: r.get()?,
            unreferenced_vertices: r.get()?,
            non_finite_vertices: r.get()?,
            euler_characteristic: r.get()?,
            genus: r.get()?,
            is_disc: r.get()?,
            is_closed: r.get()?,
            problems: r.get()?,
        })
    }
}

impl Pack for StrokeInput {
    const MIN_BYTES: usize = 9;
    fn pack(&self, w: &mut Writer) {
        w.put(&self.family).put(&self.points);
    }
    fn unpack(r: &mut Reader) -> Result<Self, PackError> {
        Ok(StrokeInput {
            family: r.get()?,
            points: r.get()?,
        })
    }
}

impl Pack for RegionSpec {
    fn pack(&self, w: &mut Writer) {
        match self {
            RegionSpec::All => w.put(&0u8),
            RegionSpec::Geodesic { seed, radius } => w.put(&1u8).put(seed).put(radius),
            RegionSpec::Rings { seed, rings } => w.put(&2u8).put(seed).put(rings),
            RegionSpec::Faces(f) => w.put(&3u8).put(f),
        };
    }
    fn unpack(r: &mut Reader) -> Result<Self, PackError> {
        Ok(match u8::unpack(r)? {
            0 => RegionSpec::All,
            1 => RegionSpec::Geodesic {
                seed: r.get()?,
                radius: r.get()?,
            },
            2 => RegionSpec::Rings {
                seed: r.get()?,
                rings: r.get()?,
            },
            3 => RegionSpec::Faces(r.get()?),
            _ => return Err(PackError::Invalid("region kind")),
        })
    }
}

impl Pack for InsertedStroke {
    fn pack(&self, w: &mut Writer) {
        w.put(&self.family)
            .put(&self.vertices)
            .put(&self.chains)
            .put(&self.crossings)
            .put(&self.surface_points)
            .put(&self.length);
    }
    fn unpack(r: &mut Reader) -> Result<Self, PackError> {
        Ok(InsertedStroke {
            family: r.get()?,
            vertices: r.get()?,
            chains: r.get()?,
            crossings: r.get()?,
            surface_points: r.get()?,
            length: r.get()?,
        })
    }
}

impl Pack for Inserted {
    fn pack(&self, w: &mut Writer) {
        w.put(&self.mesh)
            .put(&self.original_vertices)
            .put(&self.strokes)
            .put(&self.stroke_edges)
            .put(&self.source_face);
    }
    fn unpack(r: &mut Reader) -> Result<Self, PackError> {
        Ok(Inserted {
            mesh: r.get()?,
            original_vertices: r.get()?,
            strokes: r.get()?,
            stroke_edges: r.get()?,
            source_face: r.get()?,
        })
    }
}

impl Pack for Timings {
    fn pack(&self, w: &mut Writer) {
        w.put(&[
            self.strokes,
            self.field,
            self.scale,
            self.param,
            self.untangle,
            self.total,
        ]);
    }
    fn unpack(r: &mut Reader) -> Result<Self, PackError> {
        let [strokes, field, scale, param, untangle, total] = r.get::<[f64; 6]>()?;
        Ok(Timings {
            strokes,
            field,
            scale,
            param,
            untangle,
            total,
        })
    }
}

impl Pack for Design {
    fn pack(&self, w: &mut Writer) {
        w.put(&self.inserted)
            .put(&self.field.theta)
            .put(&self.field.tau)
            .put(&self.field.constrained)
            .put(&self.scale)
            .put(&self.u)
            .put(&self.v)
            .put(&self.timings);
    }
    fn unpack(r: &mut Reader) -> Result<Self, PackError> {
        let d = Design {
            inserted: r.get()?,
            field: Field {
                theta: r.get()?,
                tau: r.get()?,
                constrained: r.get()?,
            },
            scale: r.get()?,
            u: r.get()?,
            v: r.get()?,
            timings: r.get()?,
            locator: Default::default(),
            faces: Default::default(),
        };
        let (nv, nf) = (d.inserted.mesh.vertex_count(), d.inserted.mesh.face_count());
        let per_face = [
            d.field.theta.len(),
            d.field.tau.len(),
            d.field.constrained.len(),
            d.scale.len(),
            d.inserted.source_face.len(),
        ];
        if d.u.len() != nv || d.v.len() != nv || per_face.iter().any(|&n| n != nf) {
            return Err(PackError::Invalid("design sizes"));
        }
        let in_mesh = |v: &u32| (*v as usize) < nv;
        let strokes_ok = d
            .inserted
            .strokes
            .iter()
            .all(|s| s.vertices.iter().all(in_mesh) && s.chains.iter().flatten().all(in_mesh));
        if !strokes_ok {
            return Err(PackError::Invalid("stroke vertices"));
        }
        Ok(d)
    }
}

impl Pack for AngleStats {
    fn pack(&self, w: &mut Writer) {
        w.put(&self.mean).put(&self.p95).put(&self.histogram);
    }
    fn unpack(r: &mut Reader) -> Result<Self, PackError> {
        Ok(AngleStats {
            mean: r.get()?,
            p95: r.get()?,
            histogram: r.get()?,
        })
    }
}

impl Pack for Quality {
    fn pack(&self, w: &mut Writer) {
        w.put(&self.singular_vertices)
            .put(&self.stroke_residual)
            .put(&self.chain_residual)
            .put(&self.flipped_triangles)
            .put(&self.angle_u)
            .put(&self.angle_v)
            .put(&self.scale_min)
            .put(&self.scale_max);
    }
    fn unpack(r: &mut Reader) -> Result<Self, PackError> {
        Ok(Quality {
            singular_vertices: r.get()?,
            stroke_residual: r.get()?,
            chain_residual: r.get()?,
            flipped_triangles: r.get()?,
            angle_u: r.get()?,
            angle_v: r.get()?,
            scale_min: r.get()?,
            scale_max: r.get()?,
        })
    }
}

impl Pack for Profile {
    fn pack(&self, w: &mut Writer) {
        match self {
            Profile::Bump => w.put(&0u8),
            Profile::Cosine => w.put(&1u8),
            Profile::Ridge => w.put(&2u8),
            Profile::Plateau => w.put(&3u8),
            Profile::Step => w.put(&4u8),
            Profile::Curve(points) => w.put(&5u8).put(points),
        };
    }
    fn unpack(r: &mut Reader) -> Result<Self, PackError> {
        Ok(match u8::unpack(r)? {
            0 => Profile::Bump,
            1 => Profile::Cosine,
            2 => Profile::Ridge,
            3 => Profile::Plateau,
            4 => Profile::Step,
            5 => Profile::Curve(r.get()?),
            _ => return Err(PackError::Invalid("profile")),
        })
    }
}

impl Pack for FamilyChoice {
    fn pack(&self, w: &mut Writer) {
        match self {
            FamilyChoice::Auto => w.put(&0u8),
            FamilyChoice::Fixed(f) => w.put(&1u8).put(f),
        };
    }
    fn unpack(r: &mut Reader) -> Result<Self, PackError> {
        Ok(match u8::unpack(r)? {
            0 => FamilyChoice::Auto,
            1 => FamilyChoice::Fixed(r.get()?),
            _ => return Err(PackError::Invalid("feature family")),
        })
    }
}

impl Pack for Direction {
    fn pack(&self, w: &mut Writer) {
        match self {
            Direction::Normal => w.put(&0u8),
            Direction::Fixed(d) => w.put(&1u8).put(d),
        };
    }
    fn unpack(r: &mut Reader) -> Result<Self, PackError> {
        Ok(match u8::unpack(r)? {
            0 => Direction::Normal,
            1 => Direction::Fixed(r.get()?),
            _ => return Err(PackError::Invalid("feature direction")),
        })
    }
}

impl Pack for FeatureSpec {
    fn pack(&self, w: &mut Writer) {
        w.put(&self.stroke)
            .put(&self.family)
            .put(&self.direction)
            .put(&self.across)
            .put(&self.width)
            .put(&self.width_profile)
            .put(&self.uv_scale)
            .put(&self.uv_offset)
            .put(&self.height_scale)
            .put(&self.along)
            .put(&self.enabled);
    }
    fn unpack(r: &mut Reader) -> Result<Self, PackError> {
        Ok(FeatureSpec {
            stroke: r.get()?,
            family: r.get()?,
            direction: r.get()?,
            across: r.get()?,
            width: r.get()?,
            width_profile: r.get()?,
            uv_scale: r.get()?,
            uv_offset: r.get()?,
            height_scale: r.get()?,
            along: r.get()?,
            enabled: r.get()?,
        })
    }
}

impl Pack for Resolved {
    fn pack(&self, w: &mut Writer) {
        w.put(&self.family)
            .put(&self.center)
            .put(&self.half)
            .put(&self.widths)
            .put(&self.across)
            .put(&self.heights)
            .put(&self.direction)
            .put(&self.source)
            .put(&self.targets);
    }
    fn unpack(r: &mut Reader) -> Result<Self, PackError> {
        Ok(Resolved {
            family: r.get()?,
            center: r.get()?,
            half: r.get()?,
            widths: r.get()?,
            across: r.get()?,
            heights: r.get()?,
            direction: r.get()?,
            source: r.get()?,
            targets: r.get()?,
        })
    }
}

impl Pack for FeatureTimings {
    fn pack(&self, w: &mut Writer) {
        w.put(&[
            self.resolve,
            self.refine,
            self.displace,
            self.compose,
            self.total,
        ]);
    }
    fn unpack(r: &mut Reader) -> Result<Self, PackError> {
        let [resolve, refine, displace, compose, total] = r.get::<[f64; 5]>()?;
        Ok(FeatureTimings {
            resolve,
            refine,
            displace,
            compose,
            total,
        })
    }
}

impl Pack for Edited {
    fn pack(&self, w: &mut Writer) {
        w.put(&self.region_mesh)
            .put(&self.u)
            .put(&self.v)
            .put(&self.mesh)
            .put(&self.region_to_full)
            .put(&self.region_source)
            .put(&self.face_origin)
            .put(&self.resolved)
            .put(&self.displaced_vertices)
            .put(&self.max_displacement)
            .put(&self.refined_triangles)
            .put(&self.timings);
    }
    fn unpack(r: &mut Reader) -> Result<Self, PackError> {
        let e = Edited {
            region_mesh: r.get()?,
            u: r.get()?,
            v: r.get()?,
            mesh: r.get()?,
            region_to_full: r.get()?,
            region_source: r.get()?,
            face_origin: r.get()?,
            resolved: r.get()?,
            displaced_vertices: r.get()?,
            max_displacement: r.get()?,
            refined_triangles: r.get()?,
            timings: r.get()?,
        };
        let nv = e.region_mesh.vertex_count();
        let full = e.mesh.vertex_count();
        if e.u.len() != nv
            || e.v.len() != nv
            || e.region_to_full.len() != nv
            || e.region_to_full.iter().any(|&g| g as usize >= full)
            || e.region_source.len() != e.region_mesh.face_count()
            || e.face_origin.len() != e.mesh.face_count()
        {
            return Err(PackError::Invalid("edited mesh sizes"));
        }
        Ok(e)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::design::{DesignOptions, DesignSolver};

    fn roundtrip<T: Pack>(x: &T) -> T {
        let mut w = Writer::new();
        w.put(x);
        let bytes = w.finish();
        let mut r = Reader::new(&bytes);
        let y = r.get().expect("reads back");
        assert!(r.is_empty());
        y
    }

    #[test]
    fn plain_arrays_come_back_aligned_or_not() {
        let faces: Vec<[u32; 3]> = (0..100).map(|i| [i, i + 1, i + 2]).collect();
        let positions: Vec<[f64; 3]> = (0..50).map(|i| [i as f64, -0.5, 1e300]).collect();
        for skew in 0..8 {
            let mut w = Writer::new();
            for _ in 0..skew {
                w.put(&7u8);
            }
            w.pods(&faces).pods(&positions);
            let bytes = w.finish();
            // The same bytes where they lie aligned and one byte off (read item by item).
            let mut shifted = vec![0u8; bytes.len() + 1];
            shifted[1..].copy_from_slice(&bytes);
            for at in [&bytes[..], &shifted[1..]] {
                let mut r = Reader::new(at);
                for _ in 0..skew {
                    assert_eq!(r.get::<u8>(), Ok(7));
                }
                assert_eq!(r.pods::<[u32; 3]>().expect("faces"), faces);
                assert_eq!(r.pods::<[f64; 3]>().expect("positions"), positions);
                assert!(r.is_empty());
            }
            let mut short = Reader::new(&bytes[..bytes.len() - 1]);
            for _ in 0..skew {
                assert_eq!(short.get::<u8>(), Ok(7));
            }
            assert!(short.pods::<[u32; 3]>().is_ok());
            assert_eq!(short.pods::<[f64; 3]>(), Err(PackError::Truncated));
        }
        // The padding is zeros: here 3 bytes before the faces (after one byte and a count) and
        // 4 before the positions.
        let mut w = Writer::new();
        w.put(&7u8).pods(&faces).pods(&positions);
        let mut bytes = w.finish();
        assert_eq!(bytes.len(), 1 + 8 + 3 + 100 * 12 + 8 + 4 + 50 * 24);
        bytes[1 + 8 + 3 + 100 * 12 + 8 + 3] = 1;
        let mut r = Reader::new(&bytes);
        assert_eq!(r.get::<u8>(), Ok(7));
        assert!(r.pods::<[u32; 3]>().is_ok());
        assert_eq!(r.pods::<[f64; 3]>(), Err(PackError::Invalid("padding")));
    }

    #[test]
    fn a_mesh_report_comes_back_whole() {
        let mut report = crate::mesh::test_meshes::grid(4).validate();
        assert_eq!(roundtrip(&report), report);
        // Every field counts: a genus, a negative Euler characteristic and problem texts.
        report.genus = Some(3);
        report.euler_characteristic = -4;
        report.is_disc = false;
        report.problems = vec!["2 degenerate faces".into(), "é".into()];
        assert_eq!(roundtrip(&report), report);
        let mut w = Writer::new();
        w.put(&report);
        let bytes = w.finish();
        assert!(Reader::new(&bytes[..bytes.len() - 1])
            .get::<MeshReport>()
            .is_err());
    }

    #[test]
    fn a_solved_design_and_its_quality_come_back_bit_for_bit() {
        let mesh = crate::mesh::test_meshes::grid(12);
        let strokes = crate::synthetic::strokes_for(&mesh, 3, true);
        let mut solver = DesignSolver::new(mesh.clone(), &RegionSpec::All).expect("region");
        let d = solver
            .solve(&strokes, DesignOptions::default())
            .expect("solves");
        let q = d.quality();
        let back = roundtrip(&d);
        assert_eq!(back.mesh().positions(), d.mesh().positions());
        assert_eq!(back.mesh().faces(), d.mesh().faces());
        assert_eq!(back.u, d.u);
        assert_eq!(back.v, d.v);
        assert_eq!(back.scale, d.scale);
        assert_eq!(back.field.theta, d.field.theta);
        assert_eq!(back.field.tau, d.field.tau);
        assert_eq!(back.field.constrained, d.field.constrained);
        assert_eq!(back.inserted.strokes, d.inserted.strokes);
        assert_eq!(back.inserted.stroke_edges, d.inserted.stroke_edges);
        assert_eq!(back.inserted.source_face, d.inserted.source_face);
        assert_eq!(back.quality(), q);
        assert_eq!(roundtrip(&q), q);
        assert_eq!(roundtrip(&strokes), strokes);
        let region = RegionSpec::Geodesic {
            seed: [0.1, 0.2, 0.3],
            radius: 0.5,
        };
        assert_eq!(roundtrip(&region), region);
        assert_eq!(
            roundtrip(&RegionSpec::Faces(vec![1, 5])),
            RegionSpec::Faces(vec![1, 5])
        );
    }

    #[test]
    fn features_and_an_edited_mesh_come_back_bit_for_bit() {
        use crate::feature::{self, EditOptions};
        let mesh = crate::mesh::test_meshes::grid(12);
        let strokes = crate::synthetic::strokes_for(&mesh, 2, false);
        let mut solver = DesignSolver::new(mesh.clone(), &RegionSpec::All).expect("region");
        let d = solver
            .solve(&strokes, DesignOptions::default())
            .expect("solves");
        let src = &d.inserted.strokes[0].surface_points;
        let (a, b) = (src[1], src[src.len() - 2]);
        let mid = [0, 1, 2].map(|k| 0.5 * (a[k] + b[k]));
        let size = mesh.diagonal();
        let mut f = FeatureSpec::new(
            vec![a, [mid[0], mid[1], mid[2] + 0.05 * size], b],
            Profile::Curve(vec![(-1.0, 0.0), (0.0, 1.0), (1.0, 0.0)]),
        );
        f.width = Some(0.05 * size);
        f.width_profile = vec![0.5, 1.0];
        f.direction = Direction::Fixed([0.0, 0.0, 1.0]);
        f.family = FamilyChoice::Fixed(Family::U);
        let g = FeatureSpec::new(f.stroke.clone(), Profile::Ridge);
        let features = vec![f, g];
        assert_eq!(roundtrip(&features), features);
        let e = feature::apply(
            &mesh,
            solver.region(),
            &d,
            &features,
            EditOptions::default(),
        )
        .expect("applies");
        assert!(e.displaced_vertices > 0);
        let back = roundtrip(&e);
        assert_eq!(back.mesh.positions(), e.mesh.positions());
        assert_eq!(back.mesh.faces(), e.mesh.faces());
        assert_eq!(back.region_mesh.positions(), e.region_mesh.positions());
        assert_eq!((&back.u, &back.v), (&e.u, &e.v));
        assert_eq!(back.region_to_full, e.region_to_full);
        assert_eq!(back.resolved, e.resolved);
        assert_eq!(
            (back.displaced_vertices, back.refined_triangles),
            (e.displaced_vertices, e.refined_triangles)
        );
        assert_eq!(back.max_displacement, e.max_displacement);
        assert_eq!(back.timings, e.timings);
        // A region vertex mapped past the full mesh is refused.
        let mut bad = e.clone();
        bad.region_to_full[0] = e.mesh.vertex_count() as u32;
        let mut w = Writer::new();
        w.put(&bad);
        assert_eq!(
            Reader::new(&w.finish()).get::<Edited>().err(),
            Some(PackError::Invalid("edited mesh sizes"))
        );
    }

    #[test]
    fn damaged_bytes_are_refused_without_panicking() {
        let mesh = crate::mesh::test_meshes::grid(6);
        let mut w = Writer::new();
        w.put(&mesh);
        let bytes = w.finish();
        // Every truncation fails cleanly.
        for n in 0..bytes.len() {
            assert!(
                Reader::new(&bytes[..n]).get::<TriMesh>().is_err(),
                "cut at {n}"
            );
        }
        // A huge count is refused before allocating.
        let mut huge = u64::MAX.to_le_bytes().to_vec();
        huge.extend_from_slice(&[0; 16]);
        assert_eq!(
            Reader::new(&huge).get::<Vec<f64>>(),
            Err(PackError::Truncated)
        );
        // A face naming a vertex that does not exist is refused by the mesh check.
        let mut w = Writer::new();
        w.put(&vec![[0.0f64; 3]; 3]).put(&vec![[0u32, 1, 7]]);
        let bad = w.finish();
        assert_eq!(
            Reader::new(&bad).get::<TriMesh>(),
            Err(PackError::Invalid("mesh"))
        );
        assert!(Reader::new(&[9]).get::<RegionSpec>().is_err());
        assert!(Reader::new(&[2]).get::<bool>().is_err());
    }
}
