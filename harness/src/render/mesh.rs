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
