//! Mesh files (STL, OBJ, COLLADA) loaded through mesh-loader into [`MeshData`].

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use nalgebra::Point3;

use crate::model::MeshData;

/// Loads each (file, scale) once per robot: visual and collision geometry often share a file.
#[derive(Default)]
pub(crate) struct MeshCache {
    loaded: HashMap<(PathBuf, [u64; 3]), Arc<MeshData>>,
}

impl MeshCache {
    /// Loads `path`, scaled; the error is a reason to show next to the file and link.
    pub(crate) fn load(
        &mut self,
        path: &Path,
        filename: &str,
        scale: [f64; 3],
    ) -> Result<Arc<MeshData>, String> {
        let key = (path.to_path_buf(), scale.map(f64::to_bits));
        if let Some(mesh) = self.loaded.get(&key) {
            return Ok(mesh.clone());
        }
        let mesh = Arc::new(load_mesh(path, filename, scale)?);
        self.loaded.insert(key, mesh.clone());
        Ok(mesh)
    }
}

/// mesh-loader sizes its COLLADA buffers from the document's `count` attributes and input offsets
/// before it reads the data they describe (a `count="4000000000"` is a 16 GB allocation, and an
/// abort): every size the document declares must fit in the bytes of the file that backs it.
fn check_collada_sizes(bytes: &[u8]) -> Result<(), String> {
    let text = std::str::from_utf8(bytes).map_err(|_| "it is not UTF-8 text (COLLADA is XML)")?;
    let document =
        roxmltree::Document::parse(text).map_err(|e| format!("it is not valid XML: {e}"))?;
    let budget = bytes.len() as u64;
    let number = |node: roxmltree::Node, name: &str| -> u64 {
        // An attribute that is not a number is mesh-loader's to report.
        node.attribute(name)
            .and_then(|v| v.trim().parse().ok())
            .unwrap_or(0)
    };
    for node in document.descendants().filter(|n| n.is_element()) {
        let tag = node.tag_name().name();
        for name in ["count", "offset", "stride", "set"] {
            let n = number(node, name);
            if n > budget {
                return Err(format!(
                    "<{tag}> has {name}=\"{n}\", more than its {budget} bytes can hold"
                ));
            }
        }
        let per_primitive = match tag {
            "triangles" => 3,
            "lines" => 2,
            "polylist" | "polygons" | "trifans" | "tristrips" | "linestrips" => 1,
            _ => continue,
        };
        let inputs = node
            .children()
            .filter(|c| c.has_tag_name("input"))
            .map(|c| number(c, "offset").saturating_add(1))
            .max()
            .unwrap_or(1);
        let vertices: u64 = node
            .children()
            .filter(|c| c.has_tag_name("vcount"))
            .flat_map(|c| c.text().unwrap_or_default().split_ascii_whitespace())
            .map(|v| v.parse::<u64>().unwrap_or(0))
            .fold(0, u64::saturating_add);
        let indices = number(node, "count")
            .saturating_mul(per_primitive)
            .max(vertices)
            .saturating_mul(inputs);
        if indices > budget {
            return Err(format!(
                "<{tag}> declares {indices} indices, more than its {budget} bytes can hold"
            ));
        }
    }
    Ok(())
}

/// Reads one mesh file, merging all its parts into one triangle list.
pub fn load_mesh(path: &Path, filename: &str, scale: [f64; 3]) -> Result<MeshData, String> {
    if !path.is_file() {
        return Err(if path.exists() {
            "it is not a file".to_string()
        } else {
            "no such file".to_string()
        });
    }
    let bytes = std::fs::read(path).map_err(|e| e.to_string())?;
    let is_collada = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("dae"));
    if is_collada {
        check_collada_sizes(&bytes)?;
    }
    let loader = mesh_loader::Loader::default().merge_meshes(true);
    let scene = std::panic::catch_unwind(|| loader.load_from_slice(&bytes, path))
        .map_err(|_| "the mesh parser failed on this file".to_string())?
        .map_err(|err| err.to_string())?;
    let mut vertices = Vec::new();
    let mut triangles = Vec::new();
    for mesh in &scene.meshes {
        let base = u32::try_from(vertices.len()).map_err(|_| "too many vertices".to_string())?;
        for v in &mesh.vertices {
            let p = Point3::new(
                f64::from(v[0]) * scale[0],
                f64::from(v[1]) * scale[1],
                f64::from(v[2]) * scale[2],
            );
            if !p.iter().all(|c| c.is_finite()) {
                return Err("it has a non-finite vertex".to_string());
            }
            vertices.push(p);
        }
        for face in &mesh.faces {
            if face.iter().any(|&i| i as usize >= mesh.vertices.len()) {
                return Err("a face refers to a vertex that does not exist".to_string());
            }
            triangles.push(face.map(|i| base + i));
        }
    }
    if triangles.is_empty() {
        return Err("it contains no triangles".to_string());
    }
    Ok(MeshData {
        filename: filename.to_string(),
        path: path.to_path_buf(),
        vertices,
        triangles,
    })
}
