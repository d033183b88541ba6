//! The indexed triangle mesh every stage reads, and its loaders and writers.
//!
//! A [`Mesh`] is what a file gave us, triangulated and nothing more: vertices are the unique
//! (position, uv, normal, …) combinations the file used, faces keep the file's order. The stages
//! never work on it directly; [`clean`] turns it into a manifold [`clean::Surface`] and keeps the
//! map back to these faces and vertices, so an output can carry every input attribute along.
//!
//! UV convention inside unfold: `u` to the right, `v` up, origin at the bottom-left (OBJ and
//! OpenGL). glTF stores `v` downwards; its loader and writer flip `v` at the border.

pub mod clean;
pub mod gltf_io;
pub mod obj;
pub mod primitives;
pub mod topology;

use std::path::{Path, PathBuf};

/// An indexed triangle mesh with optional per-vertex attributes and per-face material and group.
///
/// Attribute vectors, when present, have one entry per vertex. Per-face vectors have one entry
/// per face. Everything is flat and index-based so stages can run over it without pointer graphs.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Mesh {
    /// Vertex positions. `f64` because welding tolerances and LSCM need the precision; files
    /// store `f32` (glTF) or decimal text (OBJ), both of which round-trip through `f64` exactly.
    pub positions: Vec<[f64; 3]>,
    /// Per-vertex normals, if the file had any.
    pub normals: Option<Vec<[f32; 3]>>,
    /// Per-vertex tangents (xyz + handedness sign), glTF only.
    pub tangents: Option<Vec<[f32; 4]>>,
    /// UV sets in file order (`TEXCOORD_0`, `TEXCOORD_1`, … / OBJ `vt`), v-up convention.
    pub uv_sets: Vec<Vec<[f32; 2]>>,
    /// Per-vertex RGBA colours (glTF `COLOR_0`, OBJ `v x y z r g b`).
    pub colors: Option<Vec<[f32; 4]>>,
    /// Triangles, counter-clockwise as the file wound them.
    pub faces: Vec<[u32; 3]>,
    /// Index into [`Mesh::materials`] per face.
    pub face_material: Vec<u32>,
    /// Index into [`Mesh::groups`] per face (OBJ `o`/`g`, glTF primitive).
    pub face_group: Vec<u32>,
    /// Material names (OBJ `usemtl`, glTF material name or `material<N>`); index 0 may be the
    /// unnamed default.
    pub materials: Vec<String>,
    /// Group names.
    pub groups: Vec<String>,
}

impl Mesh {
    /// A mesh of bare triangles: one unnamed material, one group named `group`, no attributes.
    /// Procedural meshes and test fixtures start here.
    pub fn from_triangles(positions: Vec<[f64; 3]>, faces: Vec<[u32; 3]>, group: &str) -> Mesh {
        Mesh {
            positions,
            face_material: vec![0; faces.len()],
            face_group: vec![0; faces.len()],
            faces,
            materials: vec![String::new()],
            groups: vec![group.to_string()],
            ..Mesh::default()
        }
    }

    /// Axis-aligned bounds of the finite positions, `None` when there are none.
    pub fn bounds(&self) -> Option<([f64; 3], [f64; 3])> {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        let mut any = false;
        for p in self
            .positions
            .iter()
            .filter(|p| p.iter().all(|c| c.is_finite()))
        {
            any = true;
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        any.then_some((lo, hi))
    }

    /// Checks the invariants the loaders promise: attribute lengths match the vertex count,
    /// per-face vectors match the face count, and every index is in range. Loaders call this so
    /// a bug in one of them is reported as an error instead of a panic further down.
    pub fn check(&self) -> Result<(), String> {
        let n = self.positions.len();
        let attr_ok = self.normals.as_ref().is_none_or(|a| a.len() == n)
            && self.tangents.as_ref().is_none_or(|a| a.len() == n)
            && self.colors.as_ref().is_none_or(|a| a.len() == n)
            && self.uv_sets.iter().all(|a| a.len() == n);
        if !attr_ok {
            return Err("attribute count differs from vertex count".into());
        }
        if self.face_material.len() != self.faces.len() || self.face_group.len() != self.faces.len()
        {
            return Err("per-face data count differs from face count".into());
        }
        if let Some((f, c)) = self
            .faces
            .iter()
            .enumerate()
            .find_map(|(f, t)| t.iter().find(|&&v| v as usize >= n).map(|&v| (f, v)))
        {
            return Err(format!(
                "face {f} refers to vertex {c} but the mesh has {n} vertices"
            ));
        }
        if self
            .face_material
            .iter()
            .any(|&m| m as usize >= self.materials.len().max(1))
            || self
                .face_group
                .iter()
                .any(|&g| g as usize >= self.groups.len().max(1))
        {
            return Err("face material or group index out of range".into());
        }
        Ok(())
    }
}

/// The file format of a mesh on disk, decided by extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Format {
    /// Wavefront OBJ.
    Obj,
    /// glTF 2.0, JSON with external or embedded buffers.
    Gltf,
    /// glTF 2.0 binary container.
    Glb,
}

impl Format {
    /// The format a path's extension names, case-insensitively.
    pub fn from_path(path: &Path) -> Option<Format> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "obj" => Some(Format::Obj),
            "gltf" => Some(Format::Gltf),
            "glb" => Some(Format::Glb),
            _ => None,
        }
    }
}

/// A loaded mesh with what its writer needs to reproduce the rest of the file.
#[derive(Debug, Clone)]
pub struct Asset {
    /// Where it came from.
    pub path: PathBuf,
    /// The triangulated mesh the stages see.
    pub mesh: Mesh,
    /// Format-specific state kept for writing (glTF document and buffers, OBJ material libraries).
    pub origin: Origin,
}

/// Format-specific parts of an [`Asset`] that are not geometry.
#[derive(Debug, Clone)]
pub enum Origin {
    /// An OBJ file (or a mesh made in code, written as OBJ).
    Obj(obj::ObjSource),
    /// A glTF or GLB file.
    Gltf(Box<gltf_io::GltfSource>),
}

/// Errors from reading or writing mesh files. Every variant names the file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum MeshError {
    /// The file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The extension is not one we read or write.
    #[error("{}: unsupported mesh format (expected .obj, .gltf or .glb)", path.display())]
    UnknownFormat {
        /// The file.
        path: PathBuf,
    },
    /// An OBJ line could not be understood.
    #[error("{}:{line}: {message}", path.display())]
    Obj {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// A glTF document is malformed or refers to data that is not there.
    #[error("{}: {message}", path.display())]
    Gltf {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The file parsed but holds no triangles.
    #[error("{}: no triangles in file", path.display())]
    Empty {
        /// The file.
        path: PathBuf,
    },
    /// The output mesh handed to a writer is inconsistent with its source asset (a caller bug,
    /// reported instead of writing a corrupt file).
    #[error("{}: cannot write: {message}", path.display())]
    Output {
        /// The file that was to be written.
        path: PathBuf,
        /// What is inconsistent.
        message: String,
    },
}

impl MeshError {
    pub(crate) fn io(path: &Path, source: std::io::Error) -> Self {
        MeshError::Io {
            path: path.to_path_buf(),
            source,
        }
    }
    pub(crate) fn gltf(path: &Path, message: impl Into<String>) -> Self {
        MeshError::Gltf {
            path: path.to_path_buf(),
            message: message.into(),
        }
    }
}

/// Reads a mesh file, choosing the loader by extension.
pub fn load(path: &Path) -> Result<Asset, MeshError> {
    Format::from_path(path).ok_or_else(|| MeshError::UnknownFormat {
        path: path.to_path_buf(),
    })?;
    let bytes = std::fs::read(path).map_err(|e| MeshError::io(path, e))?;
    load_bytes(path, &bytes)
}

/// [`load`] from the file's bytes already read (a batch hashes them for its content key
/// first); `path` names the file in errors, gives the format and locates a `.gltf`'s
/// external buffers and images.
pub fn load_bytes(path: &Path, bytes: &[u8]) -> Result<Asset, MeshError> {
    let format = Format::from_path(path).ok_or_else(|| MeshError::UnknownFormat {
        path: path.to_path_buf(),
    })?;
    let asset = match format {
        Format::Obj => obj::parse(path, bytes)?,
        Format::Gltf | Format::Glb => gltf_io::parse(path, bytes)?,
    };
    if asset.mesh.faces.is_empty() {
        return Err(MeshError::Empty {
            path: path.to_path_buf(),
        });
    }
    asset.mesh.check().map_err(|message| MeshError::Output {
        path: path.to_path_buf(),
        message: format!("loader produced an inconsistent mesh: {message}"),
    })?;
    Ok(asset)
}

/// A mesh to write: faces over output vertices, each output vertex tied back to the input vertex
/// whose attributes it carries, plus an optional new UV set.
///
/// This is the shape every stage's result takes on its way out: seams duplicate vertices (two
/// output vertices with the same `vertex_source`), degenerate faces may be dropped
/// (`face_source` skips them), and the new UVs become `TEXCOORD_0` / `vt`.
#[derive(Debug, Clone, PartialEq)]
pub struct OutputMesh {
    /// Input vertex per output vertex.
    pub vertex_source: Vec<u32>,
    /// Triangles over output vertices.
    pub faces: Vec<[u32; 3]>,
    /// Input face per output face (material, group and glTF primitive come from it).
    pub face_source: Vec<u32>,
    /// New UVs per output vertex, v-up; `None` keeps the input's UV sets as they are.
    pub uv: Option<Vec<[f32; 2]>>,
}

impl OutputMesh {
    /// The input mesh as it is: one output vertex and face per input vertex and face.
    pub fn identity(mesh: &Mesh) -> OutputMesh {
        OutputMesh {
            vertex_source: (0..mesh.positions.len() as u32).collect(),
            faces: mesh.faces.clone(),
            face_source: (0..mesh.faces.len() as u32).collect(),
            uv: None,
        }
    }

    /// Checks that the output refers only to existing input vertices and faces.
    pub fn check(&self, input: &Mesh) -> Result<(), String> {
        let nv = self.vertex_source.len();
        if self.face_source.len() != self.faces.len() {
            return Err("face_source length differs from face count".into());
        }
        if self.uv.as_ref().is_some_and(|uv| uv.len() != nv) {
            return Err("uv count differs from output vertex count".into());
        }
        if self
            .vertex_source
            .iter()
            .any(|&v| v as usize >= input.positions.len())
        {
            return Err("output vertex refers to a missing input vertex".into());
        }
        if self
            .face_source
            .iter()
            .any(|&f| f as usize >= input.faces.len())
        {
            return Err("output face refers to a missing input face".into());
        }
        if self.faces.iter().flatten().any(|&v| v as usize >= nv) {
            return Err("output face refers to a missing output vertex".into());
        }
        Ok(())
    }
}

/// How writers treat the input's own UV sets when a new one is written.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct WriteOptions {
    /// Keep the original UV sets after the new one (glTF: old `TEXCOORD_n` becomes
    /// `TEXCOORD_{n+1}` and materials are re-pointed at it; OBJ has a single `vt` set, so this
    /// is ignored there).
    pub keep_original_uvs: bool,
}

/// Writes `out` (derived from `asset`) to `path`, in the format its extension names, atomically.
pub fn write(
    path: &Path,
    asset: &Asset,
    out: &OutputMesh,
    options: WriteOptions,
) -> Result<(), MeshError> {
    let format = Format::from_path(path).ok_or_else(|| MeshError::UnknownFormat {
        path: path.to_path_buf(),
    })?;
    out.check(&asset.mesh)
        .map_err(|message| MeshError::Output {
            path: path.to_path_buf(),
            message,
        })?;
    match format {
        Format::Obj => obj::write(path, asset, out),
        Format::Gltf | Format::Glb => gltf_io::write(path, asset, out, options, format),
    }
}

/// Writes a file by writing a temporary sibling and renaming it over the target, so a reader
/// (or a crash) never sees a half-written output.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), MeshError> {
    crate::fsutil::write_atomically(path, bytes).map_err(|e| MeshError::io(path, e))
}
