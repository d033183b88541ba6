//! Reports: serialisable summaries of what each stage found and did.
//!
//! Only this module and the CLI decide how results are presented. Field names are part of the
//! public interface (scripts read `--json` output): add fields, never rename them, and bump
//! [`SCHEMA_VERSION`] when a meaning changes.

use serde::Serialize;

use crate::cut::{self as cutting, Cut};
use crate::mesh::clean::Surface;
use crate::mesh::clean::{self, CleanConfig, CleanupReport};
use crate::mesh::topology::{self, Topology};
use crate::mesh::{Asset, Format, Mesh};
use crate::segment::{self, SegmentConfig};

/// Version of the JSON report layout. 2: `cleanup.double_sided_faces` counts faces kept as a
/// back layer with charts of their own; they are no longer in `cleanup.set_aside`.
pub const SCHEMA_VERSION: u32 = 2;

/// One chart of an unwrapped atlas, in the order of the output's chart ids: where the packer
/// put it and what its map costs, so a person comparing atlases can see which charts carry
/// the distortion and a tool can find a chart's texels.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ChartEntry {
    /// Faces of the cleaned surface in the chart.
    pub faces: usize,
    /// Its share of the surface's 3D area.
    pub area_share: f64,
    /// The map it kept: LSCM (refined) or the mean-value fallback.
    pub method: crate::param::Method,
    /// Atlas page (UDIM-style tile u ∈ [page, page + 1]).
    pub page: u32,
    /// The chart's footprint rectangle on its page, in texels from the page's lower-left
    /// corner (u right, v up, as UVs run; an image row is resolution − 1 − y), padding not
    /// included.
    pub x: i32,
    /// See `x`.
    pub y: i32,
    /// Footprint width, texels.
    pub width: i32,
    /// Footprint height, texels.
    pub height: i32,
    /// Turn the packer gave the flattened chart, degrees counter-clockwise in [0, 360).
    pub rotation_degrees: f64,
    /// The chart's texel density: the atlas's, times its `[pack] material_density`.
    pub texels_per_unit: f64,
    /// Sander L2 stretch of the chart alone (normalised to its own area) on the written UVs.
    pub stretch_l2: Option<f64>,
    /// Its area-weighted mean σ1/σ2 on the written UVs.
    pub conformal_mean: Option<f64>,
    /// Its triangles flipped against its orientation, on the written UVs.
    pub flipped_faces: usize,
    /// Crossings and touches of its boundary loop, on its flattened map.
    pub boundary_intersections: usize,
}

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
    /// Segmentation and seam cutting, when asked for (`inspect --charts`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub charts: Option<ChartSummary>,
}

/// What segmentation and cutting made of the surface.
#[derive(Debug, Clone, Serialize)]
pub struct ChartSummary {
    /// Charts after cutting.
    pub charts: usize,
    /// Charts that are topological disks (χ = 1, one boundary loop): must equal `charts`.
    pub disk_charts: usize,
    /// Seam edges: borders between charts plus cuts inside charts.
    pub seam_edges: usize,
    /// Of those, cuts inside a chart (to open annuli, handles, closed charts).
    pub interior_cuts: usize,
    /// Total seam length, in model units.
    pub seam_length: f64,
    /// Seam length / sqrt(surface area): scale-free, comparable across meshes.
    pub seam_length_relative: f64,
    /// Area of the largest chart / surface area.
    pub largest_chart_share: f64,
    /// Area-weighted mean of each chart's projected L2 stretch (an upper bound for LSCM).
    pub projected_stretch_mean: f64,
    /// Milliseconds spent in segmentation and in cutting.
    pub milliseconds: [f64; 2],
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
    /// Their names, in the file's order (the keys `[pack] material_density` takes; an unnamed
    /// default material is "").
    pub material_names: Vec<String>,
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

impl SurfaceSummary {
    /// Totals of a cleaned surface and its topology.
    pub fn of(surface: &Surface, topo: &Topology) -> SurfaceSummary {
        SurfaceSummary {
            vertices: surface.positions.len(),
            faces: surface.faces.len(),
            components: topo.components.len(),
            closed_components: topo.components.iter().filter(|c| c.is_closed()).count(),
            boundary_loops: topo.boundary_loop_count(),
            euler: topo.components.iter().map(|c| c.euler).sum(),
            genus: topo.components.iter().map(|c| c.genus).sum(),
        }
    }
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
    /// A chart could not be cut into a disk.
    #[error(transparent)]
    Cut(#[from] crate::cut::CutError),
}

/// Cleans an asset and summarises it; with `segment`, also segments and cuts it.
pub fn inspect(
    asset: &Asset,
    cfg: &CleanConfig,
    segment: Option<&SegmentConfig>,
) -> Result<InspectReport, InspectError> {
    let (rewound, surface, cleanup) = clean::clean_oriented(&asset.mesh, cfg)?;
    let mesh = rewound.as_ref().unwrap_or(&asset.mesh);
    let topo = Topology::build(&surface.faces, surface.positions.len())?;
    let (lo, hi) = mesh.bounds().unwrap_or(([0.0; 3], [0.0; 3]));
    let used = |ids: &[u32]| {
        let mut v = ids.to_vec();
        v.sort_unstable();
        v.dedup();
        v
    };
    let distinct = |ids: &[u32]| used(ids).len();
    let material_names = used(&mesh.face_material)
        .into_iter()
        .map(|m| mesh.materials.get(m as usize).cloned().unwrap_or_default())
        .collect();
    let input = InputSummary {
        vertices: mesh.positions.len(),
        faces: mesh.faces.len(),
        uv_sets: mesh.uv_sets.len(),
        normals: mesh.normals.is_some(),
        tangents: mesh.tangents.is_some(),
        colors: mesh.colors.is_some(),
        materials: distinct(&mesh.face_material),
        material_names,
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
    let surface_summary = SurfaceSummary::of(&surface, &topo);
    let charts = match segment {
        Some(seg) => Some(chart_summary(mesh, &surface, &topo, seg)?),
        None => None,
    };
    Ok(InspectReport {
        charts,
        schema_version: SCHEMA_VERSION,
        file: asset.path.display().to_string(),
        format: Format::from_path(&asset.path),
        input,
        cleanup,
        surface: surface_summary,
        components,
    })
}

/// Segments and cuts a cleaned surface and measures the result.
pub fn chart_summary(
    mesh: &Mesh,
    surface: &Surface,
    topo: &Topology,
    cfg: &SegmentConfig,
) -> Result<ChartSummary, InspectError> {
    let t0 = std::time::Instant::now();
    let geom = segment::FaceGeom::new(mesh, surface, topo, cfg);
    let charts = segment::segment_with(&geom, &topo.twin, cfg);
    let t1 = std::time::Instant::now();
    let cut = cutting::cut(surface, topo, &charts)?;
    let t2 = std::time::Instant::now();
    Ok(measure_cut(&geom, &cut, [t1 - t0, t2 - t1]))
}

/// Measures a cut surface: chart count, disks, seams, largest chart, projected stretch.
pub fn measure_cut(
    geom: &segment::FaceGeom,
    cut: &Cut,
    times: [std::time::Duration; 2],
) -> ChartSummary {
    measure_cut_and_shares(geom, cut, times).0
}

/// [`measure_cut`], and each chart's share of the surface's area (for the chart table).
pub fn measure_cut_and_shares(
    geom: &segment::FaceGeom,
    cut: &Cut,
    times: [std::time::Duration; 2],
) -> (ChartSummary, Vec<f64>) {
    let total_area: f64 = geom.area.iter().sum();
    let seam_length: f64 = cut.seams.iter().map(|&h| geom.edge_len[h as usize]).sum();
    // Per chart in parallel (each builds its own topology), summed in chart order.
    use rayon::prelude::*;
    let per_chart: Vec<(f64, f64, bool)> = cut
        .charts
        .par_iter()
        .map(|c| {
            let area: f64 = c.face_surface.iter().map(|&f| geom.area[f as usize]).sum();
            let st = segment::projected_stretch(geom, &c.face_surface);
            let disk = Topology::build(&c.faces, c.vertex_surface.len())
                .is_ok_and(|t| t.components.len() == 1 && t.components[0].is_disk());
            (area, st, disk)
        })
        .collect();
    let mut largest: f64 = 0.0;
    let mut stretch_acc = 0.0;
    let mut disks = 0;
    for &(area, st, disk) in &per_chart {
        largest = largest.max(area);
        if st.is_finite() {
            stretch_acc += st * area;
        } else {
            stretch_acc = f64::INFINITY;
        }
        disks += usize::from(disk);
    }
    let share = |x: f64| {
        if total_area > 0.0 {
            x / total_area
        } else {
            0.0
        }
    };
    let summary = ChartSummary {
        charts: cut.charts.len(),
        disk_charts: disks,
        seam_edges: cut.seams.len(),
        interior_cuts: cut.interior_cuts,
        seam_length,
        seam_length_relative: if total_area > 0.0 {
            seam_length / total_area.sqrt()
        } else {
            0.0
        },
        largest_chart_share: share(largest),
        projected_stretch_mean: share(stretch_acc),
        milliseconds: times.map(|d| d.as_secs_f64() * 1e3),
    };
    (
        summary,
        per_chart.iter().map(|&(a, _, _)| share(a)).collect(),
    )
}

/// `unfold unwrap --report`: what one unwrap produced.
#[derive(Debug, Clone, Serialize)]
pub struct UnwrapReport {
    /// Layout version of this JSON.
    pub schema_version: u32,
    /// The input mesh.
    pub input: String,
    /// The written mesh.
    pub output: String,
    /// Everything measured.
    #[serde(flatten)]
    pub summary: crate::pipeline::UnwrapSummary,
}

/// Escapes text for HTML.
fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The batch report as one static HTML page: a sortable table of assets (click a header)
/// with their atlas previews. No server, no external files but the previews next to it.
pub fn batch_html(r: &crate::pipeline::batch::BatchReport) -> String {
    use crate::pipeline::batch::Status;
    let num = |v: Option<&serde_json::Value>, digits: usize| -> (String, String) {
        match v.and_then(|x| x.as_f64()) {
            Some(x) => (format!("{x}"), format!("{x:.digits$}")),
            None => (String::new(), "–".into()),
        }
    };
    let mut rows = String::new();
    for a in &r.assets {
        let s = a.summary.as_ref();
        let get = |path: &[&str]| {
            let mut v = s?;
            for p in path {
                v = v.get(*p)?;
            }
            Some(v)
        };
        let ms: f64 = get(&["milliseconds"])
            .and_then(|v| v.as_array())
            .map_or(0.0, |xs| xs.iter().filter_map(|x| x.as_f64()).sum());
        let cells = [
            num(get(&["surface", "faces"]), 0),
            num(get(&["surface", "genus"]), 0),
            num(get(&["charts", "charts"]), 0),
            num(get(&["charts", "seam_edges"]), 0),
            num(get(&["distortion", "stretch_l2"]), 4),
            num(get(&["distortion", "stretch_l2_per_chart"]), 4),
            num(get(&["distortion", "conformal_mean"]), 4),
            num(get(&["distortion", "flipped_faces"]), 0),
            num(get(&["overlapping_pairs"]), 0),
            num(get(&["utilization"]), 3),
            (format!("{ms}"), format!("{ms:.0}")),
        ];
        let status = match a.status {
            Status::Ok => "ok",
            Status::UpToDate => "up to date",
            Status::Failed => "failed",
        };
        let picture = |suffix: &str, what: &str| {
            a.outputs
                .iter()
                .find(|o| o.ends_with(suffix))
                .map(|p| {
                    format!(
                        "<a href=\"{0}\"><img src=\"{0}\" alt=\"{what} of {1}\"></a>",
                        esc(p),
                        esc(&a.name)
                    )
                })
                .unwrap_or_default()
        };
        rows.push_str(&format!(
            "<tr class=\"{cls}\"><td>{name}</td><td>{status}</td>",
            cls = if a.status == Status::Failed {
                "bad"
            } else {
                ""
            },
            name = esc(&a.name),
        ));
        for (key, shown) in cells {
            rows.push_str(&format!(
                "<td data-v=\"{}\">{}</td>",
                esc(&key),
                esc(&shown)
            ));
        }
        let warnings: Vec<String> = get(&["warnings"])
            .and_then(|v| v.as_array())
            .map(|ws| ws.iter().filter_map(|w| w.as_str()).map(esc).collect())
            .unwrap_or_default();
        rows.push_str(&format!(
            "<td>{}</td><td>{}</td><td class=\"err\">{}</td><td class=\"warn\">{}</td></tr>\n",
            picture("_atlas.png", "atlas"),
            picture("_checker.png", "checkerboard render"),
            esc(a.error.as_deref().unwrap_or("")),
            warnings.join("<br>")
        ));
    }
    let failed = r.failed().count();
    format!(
        r#"<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>unfold report</title>
<style>
body {{ font: 14px system-ui, sans-serif; margin: 1.5em; color: #222; }}
table {{ border-collapse: collapse; }}
th, td {{ border: 1px solid #ccc; padding: 4px 8px; text-align: right; vertical-align: middle; }}
td:first-child, td:nth-child(2), td.err, td.warn {{ text-align: left; }}
th {{ background: #eee; cursor: pointer; user-select: none; }}
tr.bad td {{ background: #fde4e4; }}
td.err {{ color: #a00; max-width: 40em; }}
td.warn {{ color: #850; max-width: 30em; font-size: 90%; }}
img {{ width: 128px; height: 128px; image-rendering: pixelated; display: block; }}
</style></head><body>
<h1>unfold report</h1>
<p>{config} — {n} assets, {failed} failed{shards}. unfold {version}. Click a column to sort.</p>
<table id="assets"><thead><tr><th>asset</th><th>status</th><th>faces</th><th>genus</th>
<th>charts</th><th>seam edges</th><th>stretch L2</th><th>L2 per chart</th><th>conformal</th>
<th>flips</th><th>overlaps</th><th>utilization</th><th>ms</th><th>atlas</th><th>checker</th><th>error</th><th>warnings</th></tr></thead>
<tbody>
{rows}</tbody></table>
<script>
document.querySelectorAll('#assets th').forEach((th, col) => th.addEventListener('click', () => {{
  const body = th.closest('table').tBodies[0];
  const key = r => {{ const c = r.cells[col]; const v = c.dataset.v; return v !== undefined && v !== '' ? parseFloat(v) : c.textContent; }};
  const dir = th.dataset.dir === 'up' ? -1 : 1; th.dataset.dir = dir === 1 ? 'up' : 'down';
  [...body.rows].sort((a, b) => {{ const x = key(a), y = key(b); return (x > y ? 1 : x < y ? -1 : 0) * dir; }})
    .forEach(r => body.appendChild(r));
}}));
</script>
</body></html>
"#,
        config = esc(&r.config),
        n = r.assets.len(),
        shards = if r.shards.is_empty() {
            String::new()
        } else {
            format!(" (shards {})", esc(&r.shards.join(", ")))
        },
        version = esc(&r.unfold_version),
    )
}

/// An error and its causes on one line, `outer: cause: ...`. A cause whose text the message
/// already ends with is left out: errors that name their cause in their own message (ours do,
/// so a bare `to_string` says everything) would otherwise repeat it.
pub fn error_chain<'a>(
    chain: impl IntoIterator<Item = &'a (dyn std::error::Error + 'static)>,
) -> String {
    let mut out = String::new();
    for e in chain {
        let s = e.to_string();
        if out.is_empty() {
            out = s;
        } else if !out.ends_with(&s) {
            out.push_str(": ");
            out.push_str(&s);
        }
    }
    out
}

/// The causes of `e`, itself first.
pub fn causes<'a>(
    e: &'a (dyn std::error::Error + 'static),
) -> impl Iterator<Item = &'a (dyn std::error::Error + 'static)> {
    std::iter::successors(Some(e), |e| e.source())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, thiserror::Error)]
    #[error("a.obj: {source}")]
    struct Named {
        source: std::io::Error,
    }

    #[derive(Debug, thiserror::Error)]
    #[error("while loading")]
    struct Outer {
        #[source]
        inner: Named,
    }

    #[test]
    fn a_cause_is_said_once() {
        let io = || std::io::Error::new(std::io::ErrorKind::NotFound, "gone");
        // Named says its cause itself; Outer does not.
        let e = Named { source: io() };
        assert_eq!(error_chain(causes(&e)), "a.obj: gone");
        let e = Outer {
            inner: Named { source: io() },
        };
        assert_eq!(error_chain(causes(&e)), "while loading: a.obj: gone");
    }
}
