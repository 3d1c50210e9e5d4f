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

/// Reads one mesh file, merging all its parts into one triangle list.
pub fn load_mesh(path: &Path, filename: &str, scale: [f64; 3]) -> Result<MeshData, String> {
    if !path.is_file() {
        return Err(if path.exists() {
            "it is not a file".to_string()
        } else {
            "no such file".to_string()
        });
    }
    let loader = mesh_loader::Loader::default().merge_meshes(true);
    let scene = std::panic::catch_unwind(|| loader.load(path))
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
