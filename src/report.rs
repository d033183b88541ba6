//! Reports: serialisable summaries of what each stage found and did.
//!
//! Only this module and the CLI decide how results are presented. Field names are part of the
//! public interface (scripts read `--json` output): add fields, never rename them, and bump
//! [`SCHEMA_VERSION`] when a meaning changes.

use serde::Serialize;

use crate::mesh::clean::{self, CleanConfig, CleanupReport};
use crate::mesh::topology::{self, Topology};
use crate::mesh::{Asset, Format};

/// Version of the JSON report layout.
pub const SCHEMA_VERSION: u32 = 1;

/// `unfold inspect`: what the file holds, what cleanup did, and the topology it leaves.
#[derive(Debug, Clone, Serialize)]
pub struct InspectReport {
    /// Layout version of this JSON.
    pub schema_version: u32,
    /// The mesh file as given.
    pub file: String,
    /// Its format.
    pub format: Option<Format>,
    /// The mesh as loaded.
    pub input: InputSummary,
    /// What cleanup changed.
    pub cleanup: CleanupReport,
    /// The cleaned surface's topology, summed over components.
    pub surface: SurfaceSummary,
    /// Per connected component of the cleaned surface, in order of first face.
    pub components: Vec<ComponentEntry>,
}

/// The loaded mesh before cleanup.
#[derive(Debug, Clone, Serialize)]
pub struct InputSummary {
    /// Vertices (unique position/attribute combinations).
    pub vertices: usize,
    /// Triangles after triangulation.
    pub faces: usize,
    /// UV sets present.
    pub uv_sets: usize,
    /// Normals present.
    pub normals: bool,
    /// Tangents present.
    pub tangents: bool,
    /// Vertex colours present.
    pub colors: bool,
    /// Distinct materials used by faces.
    pub materials: usize,
    /// Groups (OBJ objects/groups, glTF primitives).
    pub groups: usize,
    /// Bounding box minimum.
    pub bounds_min: [f64; 3],
    /// Bounding box maximum.
    pub bounds_max: [f64; 3],
    /// V − E + F by the file's own vertex indices, before welding or any repair.
    pub index_euler: i64,
}

/// Totals over the cleaned surface.
#[derive(Debug, Clone, Serialize)]
pub struct SurfaceSummary {
    /// Surface vertices.
    pub vertices: usize,
    /// Surface faces.
    pub faces: usize,
    /// Connected components.
    pub components: usize,
    /// Components without boundary.
    pub closed_components: usize,
    /// Boundary loops over all components.
    pub boundary_loops: usize,
    /// χ summed over components.
    pub euler: i64,
    /// Genus summed over components.
    pub genus: i64,
}

/// One connected component.
#[derive(Debug, Clone, Serialize)]
pub struct ComponentEntry {
    /// Component index.
    pub index: usize,
    /// Counts and χ/genus.
    #[serde(flatten)]
    pub stats: topology::Component,
    /// No boundary.
    pub closed: bool,
}

/// Failure of `inspect` after loading: the mesh cannot be cleaned or its topology built.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum InspectError {
    /// Cleanup refused the mesh.
    #[error(transparent)]
    Clean(#[from] clean::CleanError),
    /// Cleanup produced a non-manifold surface (a bug in cleanup, reported, not hidden).
    #[error("cleaned surface is not manifold: {0}")]
    Topology(#[from] topology::TopologyError),
}

/// Cleans an asset and summarises it.
pub fn inspect(asset: &Asset, cfg: &CleanConfig) -> Result<InspectReport, InspectError> {
    let mesh = &asset.mesh;
    let (surface, cleanup) = clean::clean(mesh, cfg)?;
    let topo = Topology::build(&surface.faces, surface.positions.len())?;
    let (lo, hi) = mesh.bounds().unwrap_or(([0.0; 3], [0.0; 3]));
    let distinct = |ids: &[u32]| {
        let mut v = ids.to_vec();
        v.sort_unstable();
        v.dedup();
        v.len()
    };
    let input = InputSummary {
        vertices: mesh.positions.len(),
        faces: mesh.faces.len(),
        uv_sets: mesh.uv_sets.len(),
        normals: mesh.normals.is_some(),
        tangents: mesh.tangents.is_some(),
        colors: mesh.colors.is_some(),
        materials: distinct(&mesh.face_material),
        groups: distinct(&mesh.face_group),
        bounds_min: lo,
        bounds_max: hi,
        index_euler: topology::raw_euler(&mesh.faces).2,
    };
    let components: Vec<ComponentEntry> = topo
        .components
        .iter()
        .enumerate()
        .map(|(index, c)| ComponentEntry {
            index,
            closed: c.is_closed(),
            stats: c.clone(),
        })
        .collect();
    let surface_summary = SurfaceSummary {
        vertices: surface.positions.len(),
        faces: surface.faces.len(),
        components: components.len(),
        closed_components: components.iter().filter(|c| c.closed).count(),
        boundary_loops: topo.boundary_loop_count(),
        euler: topo.components.iter().map(|c| c.euler).sum(),
        genus: topo.components.iter().map(|c| c.genus).sum(),
    };
    Ok(InspectReport {
        schema_version: SCHEMA_VERSION,
        file: asset.path.display().to_string(),
        format: Format::from_path(&asset.path),
        input,
        cleanup,
        surface: surface_summary,
        components,
    })
}
