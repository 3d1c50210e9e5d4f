//! Collision and visual shapes as flat-shaded triangles for the renderer.

use nalgebra::{Isometry3, Point3, Vector3};
use rapier3d::prelude::SharedShape;

/// One vertex as the shader reads it: position and normal in the body frame, sRGB-ready linear
/// colour packed as RGBA8, the body's transform slot, its segmentation id and its material (the
/// shader's numbering of [`tasks::Material`]).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Vertex {
    pub position: [f32; 3],
    pub normal: [f32; 3],
    pub color: u32,
    pub body: u32,
    pub segment: u32,
    pub material: u32,
}

pub const VERTEX_SIZE: u64 = std::mem::size_of::<Vertex>() as u64;

/// Subdivisions of round shapes: enough for 128 px images (16 looked the same there), few enough for a
/// software rasteriser, which is vertex-bound on these scenes (16 -> 10 made llvmpipe 1.5x faster).
const ROUND_SUBDIVISIONS: u32 = 10;

/// The shader's number for `material` (its constants `PLASTIC` .. `TILES`).
pub fn material_index(material: tasks::Material) -> u32 {
    use tasks::Material::*;
    match material {
        Plastic => 0,
        Wood => 1,
        Metal => 2,
        Paint => 3,
        Matte => 4,
        Tiles => 5,
    }
}

pub fn pack_color(rgba: [f32; 4]) -> u32 {
    let c = rgba.map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u32);
    c[0] | (c[1] << 8) | (c[2] << 16) | (c[3] << 24)
}

/// Triangles of `shape`, placed by `local` (shape in body frame), with outward face normals.
pub fn tessellate(
    shape: &SharedShape,
    local: &Isometry3<f64>,
    color: [f32; 4],
    material: tasks::Material,
    body: u32,
    segment: u32,
    out: &mut Vec<Vertex>,
) {
    let (points, triangles): (Vec<[f32; 3]>, Vec<[u32; 3]>) = if let Some(c) = shape.as_cuboid() {
        convert(c.to_trimesh())
    } else if let Some(b) = shape.as_ball() {
        convert(b.to_trimesh(ROUND_SUBDIVISIONS, ROUND_SUBDIVISIONS / 2))
    } else if let Some(c) = shape.as_capsule() {
        convert(c.to_trimesh(ROUND_SUBDIVISIONS, ROUND_SUBDIVISIONS / 2))
    } else if let Some(c) = shape.as_cylinder() {
        convert(c.to_trimesh(ROUND_SUBDIVISIONS))
    } else if let Some(c) = shape.as_convex_polyhedron() {
        convert(c.to_trimesh())
    } else if let Some(m) = shape.as_trimesh() {
        (
            m.vertices().iter().map(|v| [v.x, v.y, v.z]).collect(),
            m.indices().to_vec(),
        )
    } else {
        tracing::warn!("a shape of type {:?} is not rendered", shape.shape_type());
        return;
    };
    let open = shape.as_trimesh().is_some();
    let to_body = |p: [f32; 3]| local * Point3::new(p[0] as f64, p[1] as f64, p[2] as f64);
    let centroid = points
        .iter()
        .fold(Vector3::zeros(), |acc, p| acc + to_body(*p).coords)
        / points.len().max(1) as f64;
    let color = pack_color(color);
    let material = material_index(material);
    for tri in triangles {
        let [a, b, c] = tri.map(|i| to_body(points[i as usize]));
        let mut normal = (b - a).cross(&(c - a));
        if normal.norm() < 1e-12 {
            continue;
        }
        normal.normalize_mut();
        // Primitives are convex: face normals point away from the centre.
        let centre = (a.coords + b.coords + c.coords) / 3.0;
        let inward = normal.dot(&(centre - centroid)) < 0.0;
        if inward {
            normal = -normal;
        }
        let n = [normal.x as f32, normal.y as f32, normal.z as f32];
        // Counter-clockwise seen from outside: the pipelines cull back faces, which on a closed
        // primitive are hidden behind its front faces (drawn first, they were shaded and then
        // overdrawn, the largest part of a software rasteriser's frame). A triangle mesh may be
        // open and seen from either side, so each of its triangles is drawn both ways round.
        let outward = if inward { [a, c, b] } else { [a, b, c] };
        let inward_too = [outward[0], outward[2], outward[1]];
        let windings: &[[Point3<f64>; 3]] = if open {
            &[outward, inward_too]
        } else {
            &[outward]
        };
        for corners in windings {
            for p in corners {
                out.push(Vertex {
                    position: [p.x as f32, p.y as f32, p.z as f32],
                    normal: n,
                    color,
                    body,
                    segment,
                    material,
                });
            }
        }
    }
}

fn convert<V: Into<[f32; 3]>>(
    (points, triangles): (Vec<V>, Vec<[u32; 3]>),
) -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
    (points.into_iter().map(Into::into).collect(), triangles)
}

/// `triangles` (three vertices each) as distinct vertices and the index list that draws the same
/// triangles in the same order. A software rasteriser shades each distinct vertex of an indexed
/// draw once (within its batch) instead of once per corner, and the images stay byte for byte the
/// same: every corner gets the vertex it had.
pub fn indexed(triangles: &[Vertex]) -> (Vec<Vertex>, Vec<u32>) {
    let mut distinct: Vec<Vertex> = Vec::new();
    let mut seen: std::collections::HashMap<[u32; 10], u32> = std::collections::HashMap::new();
    let indices = triangles
        .iter()
        .map(|v| {
            let [px, py, pz] = v.position.map(f32::to_bits);
            let [nx, ny, nz] = v.normal.map(f32::to_bits);
            let key = [
                px, py, pz, nx, ny, nz, v.color, v.body, v.segment, v.material,
            ];
            *seen.entry(key).or_insert_with(|| {
                distinct.push(*v);
                distinct.len() as u32 - 1
            })
        })
        .collect();
    (distinct, indices)
}

pub fn vertex_bytes(vertices: &[Vertex]) -> Vec<u8> {
    let mut bytes = Vec::with_capacity(vertices.len() * VERTEX_SIZE as usize);
    for v in vertices {
        for f in v.position.iter().chain(&v.normal) {
            bytes.extend_from_slice(&f.to_le_bytes());
        }
        for u in [v.color, v.body, v.segment, v.material] {
            bytes.extend_from_slice(&u.to_le_bytes());
        }
    }
    bytes
}

#[cfg(test)]
mod tests {
    use super::*;

    fn corners(shape: SharedShape, body: u32) -> Vec<Vertex> {
        let mut out = Vec::new();
        let local = Isometry3::translation(0.1, 0.0, 0.0);
        let color = [0.2, 0.4, 0.6, 1.0];
        tessellate(
            &shape,
            &local,
            color,
            tasks::Material::Plastic,
            body,
            3,
            &mut out,
        );
        out
    }

    #[test]
    fn indexed_triangles_are_the_listed_ones_with_equal_vertices_shared() {
        let mut list = corners(SharedShape::cuboid(0.1, 0.2, 0.3), 0);
        list.extend(corners(SharedShape::cylinder(0.1, 0.05), 0));
        // The same box on another body shares nothing with the first.
        list.extend(corners(SharedShape::cuboid(0.1, 0.2, 0.3), 1));
        let (distinct, indices) = indexed(&list);
        assert_eq!(indices.len(), list.len());
        for (corner, &i) in list.iter().zip(&indices) {
            assert_eq!(distinct[i as usize], *corner);
        }
        // Shared only when equal bit for bit: a normal's 0.0 and -0.0 stay apart, since the
        // vertex stage could carry the sign into its output and the images must not change.
        let bits = |v: &Vertex| (v.position.map(f32::to_bits), v.normal.map(f32::to_bits));
        for (k, a) in distinct.iter().enumerate() {
            assert!(distinct[k + 1..]
                .iter()
                .all(|b| bits(b) != bits(a) || b.body != a.body));
        }
        assert!(
            distinct.len() < list.len(),
            "{} of {}",
            distinct.len(),
            list.len()
        );
        let first_box = indexed(&list[..36]).0;
        let second_box = &distinct[distinct.len() - first_box.len()..];
        assert!(second_box.iter().all(|v| v.body == 1));
    }
}
