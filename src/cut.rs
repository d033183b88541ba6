//! Seam cutting: every chart becomes a topological disk (one boundary loop, χ = 1).
//!
//! A chart from segmentation may be an annulus (it surrounds another chart or a hole), span a
//! handle, or be a whole closed component. Its cut graph is found the classic way (Erickson &
//! Whittlesey 2005; Gu, Gortler & Hoppe, "Geometry images", 2002): take a shortest-path tree of
//! the chart's dual graph from its most central face, keep the primal edges the tree does not
//! cross, and prune dangling edges until only the boundary and the loops that connect holes
//! and go around handles remain. The dual tree reaches around a hole both ways and meets on
//! the far side, so the remaining cut is a short path across, not around. A closed genus-0
//! chart prunes to nothing: it is opened along the path between its two farthest vertices.
//!
//! Cutting duplicates vertices: a chart's local vertices are the fans of its surface vertices
//! once chart borders and cut edges are unpaired, the same fan logic cleanup uses.

use std::collections::BinaryHeap;

use rayon::prelude::*;

use crate::geom::{MinDist, dist2, dot, norm, sub};
use crate::mesh::clean::Surface;
use crate::mesh::topology::{self, NONE, Topology, TopologyError, fan_classes};
use crate::segment::Charts;

/// One chart as its own mesh: local vertices (seam copies are distinct), local faces, and the
/// map back to the surface.
#[derive(Debug, Clone, PartialEq)]
pub struct ChartMesh {
    /// Triangles over local vertices, in surface order.
    pub faces: Vec<[u32; 3]>,
    /// Surface vertex per local vertex.
    pub vertex_surface: Vec<u32>,
    /// Surface face per local face.
    pub face_surface: Vec<u32>,
    /// The boundary loop as local vertex ids, in order (counter-clockwise with respect to the
    /// faces' winding): known once cutting has proved the chart a disk.
    pub boundary: Vec<u32>,
}

impl ChartMesh {
    /// The local face holding boundary edge `i` (from `boundary[i]` to the next vertex).
    pub fn boundary_face(&self, i: usize) -> Option<u32> {
        let n = self.boundary.len();
        let (a, b) = (*self.boundary.get(i)?, self.boundary[(i + 1) % n]);
        self.faces
            .iter()
            .position(|f| (0..3).any(|k| f[k] == a && f[(k + 1) % 3] == b))
            .map(|f| f as u32)
    }
}

/// The cut surface: one disk per chart, and every seam.
#[derive(Debug, Clone, PartialEq)]
pub struct Cut {
    /// The charts, by chart id.
    pub charts: Vec<ChartMesh>,
    /// Seam edges as surface half-edges (one per undirected edge, the smaller id): borders
    /// between charts and cuts inside a chart.
    pub seams: Vec<u32>,
    /// How many of [`Cut::seams`] are cuts inside a chart.
    pub interior_cuts: usize,
}

/// A chart that could not be made a disk (a bug, reported with the chart id rather than
/// handing a non-disk to flattening).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CutError {
    /// After cutting, the chart still has the wrong topology.
    #[error(
        "chart {chart} is not a disk after cutting ({components} components, χ = {euler}, {loops} boundary loops)"
    )]
    NotADisk {
        /// The chart.
        chart: u32,
        /// Connected components.
        components: usize,
        /// Euler characteristic of the first.
        euler: i64,
        /// Boundary loops of the first.
        loops: usize,
    },
    /// The chart's local mesh is not manifold (cannot happen on a cleaned surface).
    #[error("chart {chart}: {source}")]
    Topology {
        /// The chart.
        chart: u32,
        /// What the topology builder found.
        source: TopologyError,
    },
}

/// Cuts every chart into a disk.
pub fn cut(surface: &Surface, topo: &Topology, charts: &Charts) -> Result<Cut, CutError> {
    cut_cached(surface, topo, charts, &mut CutCache::default())
}

/// Charts already cut, by their surface faces. A chart's cut depends on its faces alone, so
/// the repair loop, which re-cuts the whole surface after splitting a few charts, pays only
/// for the charts it changed.
#[derive(Debug, Default)]
pub struct CutCache(crate::hash::FastMap<Vec<u32>, (ChartMesh, Vec<u32>)>);

impl CutCache {
    /// Remembers a chart cut elsewhere (by [`cut_faces`]).
    pub fn insert(&mut self, faces: Vec<u32>, cut: (ChartMesh, Vec<u32>)) {
        self.0.entry(faces).or_insert(cut);
    }
}

/// One chart, given by its surface faces (sorted), cut into a disk: the chart mesh and the
/// cuts made inside it, as [`cut_cached`] would make them.
pub fn cut_faces(
    surface: &Surface,
    topo: &Topology,
    faces: &[u32],
) -> Result<(ChartMesh, Vec<u32>), CutError> {
    cut_chart(surface, topo, 0, faces, &[])
}

/// [`cut`], reusing (and filling) `cache`. Charts are cut in parallel; the result is the same
/// for any thread count.
pub fn cut_cached(
    surface: &Surface,
    topo: &Topology,
    charts: &Charts,
    cache: &mut CutCache,
) -> Result<Cut, CutError> {
    let charts = &connected_charts(&topo.twin, charts);
    let mut members: Vec<Vec<u32>> = vec![Vec::new(); charts.count as usize];
    for (f, &c) in charts.face_chart.iter().enumerate() {
        members[c as usize].push(f as u32);
    }
    let results: Vec<Result<(ChartMesh, Vec<u32>), CutError>> = members
        .par_iter()
        .enumerate()
        .map(|(c, faces)| match cache.0.get(faces) {
            Some(hit) => Ok(hit.clone()),
            None => cut_chart(surface, topo, c as u32, faces, &[]),
        })
        .collect();
    let mut out = Vec::with_capacity(members.len());
    let mut seams: Vec<u32> = crate::segment::chart_borders(&topo.twin, charts);
    let mut interior_cuts = 0;
    for (faces, r) in members.into_iter().zip(results) {
        let (mesh, cuts) = r?;
        interior_cuts += cuts.len();
        seams.extend_from_slice(&cuts);
        cache.0.entry(faces).or_insert_with(|| (mesh.clone(), cuts));
        out.push(mesh);
    }
    seams.sort_unstable();
    Ok(Cut {
        charts: out,
        seams,
        interior_cuts,
    })
}

/// Charts relabelled so that each is edge-connected: a chart in two pieces becomes two charts
/// (in order of first face), so cutting never sees a disconnected chart.
pub fn connected_charts(twin: &[u32], charts: &Charts) -> Charts {
    let nf = charts.face_chart.len();
    let mut label = vec![NONE; nf];
    let mut count = 0u32;
    let mut stack = Vec::new();
    for start in 0..nf {
        if label[start] != NONE {
            continue;
        }
        label[start] = count;
        stack.push(start as u32);
        while let Some(f) = stack.pop() {
            for k in 0..3 {
                let t = twin[(f * 3 + k) as usize];
                if t != NONE {
                    let g = (t / 3) as usize;
                    if label[g] == NONE && charts.face_chart[g] == charts.face_chart[f as usize] {
                        label[g] = count;
                        stack.push(g as u32);
                    }
                }
            }
        }
        count += 1;
    }
    Charts {
        face_chart: label,
        count,
    }
}

/// Local half-edge structure of one chart.
struct Local<'a> {
    surface: &'a Surface,
    faces: &'a [u32],
    /// Local twin per local half-edge, chart borders unpaired.
    twin: Vec<u32>,
}

impl Local<'_> {
    /// Local vertex per local half-edge start (fan classes) and the resulting faces, with the
    /// `cut` half-edges (local ids) unpaired too.
    fn split(&self, cut: &[bool]) -> (Vec<[u32; 3]>, Vec<u32>) {
        let twin: Vec<u32> = self
            .twin
            .iter()
            .enumerate()
            .map(|(h, &t)| if cut[h] { NONE } else { t })
            .collect();
        let mut fans = fan_classes(&twin);
        let mut id = vec![NONE; twin.len()];
        let mut vertex_surface = Vec::new();
        let mut faces = vec![[0u32; 3]; self.faces.len()];
        for h in 0..twin.len() {
            let r = fans.find(h as u32) as usize;
            if id[r] == NONE {
                let f = self.faces[h / 3] as usize;
                vertex_surface.push(self.surface.faces[f][h % 3]);
                id[r] = (vertex_surface.len() - 1) as u32;
            }
            faces[h / 3][h % 3] = id[r];
        }
        (faces, vertex_surface)
    }
}

/// `mesh` (a chart cut to a disk) cut again along `slit`, a path of its interior half-edges
/// (local ids: face `h / 3`, corner `h % 3`) from an inner vertex to its boundary, which
/// leaves it a disk whose boundary now runs up the slit and back. Returns the new mesh and
/// the slit as surface half-edges (the smaller of each twin pair), new seams.
pub fn slit(
    surface: &Surface,
    topo: &Topology,
    chart: u32,
    mesh: &ChartMesh,
    slit: &[u32],
) -> Result<(ChartMesh, Vec<u32>), CutError> {
    let local = Topology::build(&mesh.faces, mesh.vertex_surface.len())
        .map_err(|source| CutError::Topology { chart, source })?;
    let mut pre: Vec<u32> = (0..local.twin.len() as u32)
        .filter(|&h| local.twin[h as usize] == NONE)
        .collect();
    pre.extend_from_slice(slit);
    let (cut_mesh, _) = cut_chart(surface, topo, chart, &mesh.face_surface, &pre)?;
    let seams = slit
        .iter()
        .map(|&h| mesh.face_surface[(h / 3) as usize] * 3 + h % 3)
        .map(|h| h.min(topo.twin[h as usize]))
        .collect();
    Ok((cut_mesh, seams))
}

/// Twin per half-edge of the chart made of `faces` (local ids: face `h / 3` of `faces`,
/// corner `h % 3`), `NONE` across the chart's border.
fn local_twin(topo: &Topology, faces: &[u32]) -> Vec<u32> {
    let local_of: crate::hash::FastMap<u32, u32> = faces
        .iter()
        .enumerate()
        .map(|(i, &f)| (f, i as u32))
        .collect();
    (0..faces.len() * 3)
        .map(|h| {
            let t = topo.twin[faces[h / 3] as usize * 3 + h % 3];
            match local_of.get(&(t / 3)) {
                Some(&g) if t != NONE => g * 3 + t % 3,
                _ => NONE,
            }
        })
        .collect()
}

/// Two faces of the chart made of `faces` on either side of one of its holes (a boundary loop
/// besides the longest), along the chart's longest axis, when it has holes: the hole nearest
/// the chart's middle. Cut open, a hole leaves a slit from it to the border, and a flat map
/// lays the slit's two sides onto each other (on a flat or developable chart, exactly), a
/// boundary that touches itself; split between these faces, the chart is parted across the
/// hole, whose loop becomes border of both halves, and so do the holes in line with it (a row
/// of holes in a perforated sheet).
pub fn across_hole(
    surface: &Surface,
    topo: &Topology,
    centroid: &[[f64; 3]],
    faces: &[u32],
) -> Option<(u32, u32)> {
    let (offsets, halfedges) = topology::boundary_loops(&local_twin(topo, faces));
    let corner = |h: u32| surface.faces[faces[(h / 3) as usize] as usize][(h % 3) as usize];
    let loops: Vec<&[u32]> = offsets
        .windows(2)
        .map(|w| &halfedges[w[0] as usize..w[1] as usize])
        .collect();
    if loops.len() < 2 {
        return None;
    }
    let length = |hs: &[u32]| -> f64 {
        hs.iter()
            .map(|&h| {
                let (a, b) = (corner(h), corner(topology::next(h)));
                dist2(surface.positions[a as usize], surface.positions[b as usize]).sqrt()
            })
            .sum()
    };
    let lengths: Vec<f64> = loops.iter().map(|hs| length(hs)).collect();
    let outer = (0..loops.len()).max_by(|&a, &b| lengths[a].total_cmp(&lengths[b]))?;
    let n = faces.len() as f64;
    let mid = faces.iter().fold([0.0; 3], |m, &f| {
        let c = centroid[f as usize];
        [0, 1, 2].map(|k| m[k] + c[k] / n)
    });
    // The longest axis: the dominant eigenvector of the centroids' covariance (power steps).
    let mut cov = [[0.0f64; 3]; 3];
    for &f in faces {
        let d = sub(centroid[f as usize], mid);
        for i in 0..3 {
            for j in 0..3 {
                cov[i][j] += d[i] * d[j];
            }
        }
    }
    let mut axis = [1.0, 0.7, 0.3];
    for _ in 0..32 {
        let w = [0, 1, 2].map(|i| (0..3).map(|j| cov[i][j] * axis[j]).sum::<f64>());
        let l = norm(w);
        if l <= 0.0 {
            break;
        }
        axis = w.map(|x| x / l);
    }
    let along = |f: u32| dot(sub(centroid[f as usize], mid), axis);
    // Each hole's distance from the chart's middle (its corners' mean), once.
    let off_middle: Vec<f64> = loops
        .iter()
        .map(|hs| {
            let m = hs.len() as f64;
            let c = hs.iter().fold([0.0; 3], |s, &h| {
                let p = surface.positions[corner(h) as usize];
                [0, 1, 2].map(|i| s[i] + p[i] / m)
            });
            dist2(c, mid)
        })
        .collect();
    let hole = (0..loops.len())
        .filter(|&k| k != outer)
        .min_by(|&a, &b| off_middle[a].total_cmp(&off_middle[b]))?;
    let side: Vec<u32> = loops[hole]
        .iter()
        .map(|&h| faces[(h / 3) as usize])
        .collect();
    let lo = side
        .iter()
        .copied()
        .min_by(|&a, &b| along(a).total_cmp(&along(b)))?;
    let hi = side
        .iter()
        .copied()
        .max_by(|&a, &b| along(a).total_cmp(&along(b)))?;
    (lo != hi).then_some((lo, hi))
}

/// Where the chart made of `faces` pinches: of the surface vertices around which its faces
/// form two or more fans (the chart touches itself there), the lowest, as two of its faces
/// from different fans. A flat map is free to lay those fans over each other, and splitting
/// the chart between the two faces puts the vertex on the new border.
pub fn pinch(surface: &Surface, topo: &Topology, faces: &[u32]) -> Option<(u32, u32)> {
    let twin = local_twin(topo, faces);
    let mut fans = fan_classes(&twin);
    let mut first: crate::hash::FastMap<u32, (u32, u32)> = crate::hash::FastMap::default();
    let mut best: Option<(u32, u32, u32)> = None;
    for h in 0..twin.len() as u32 {
        let f = faces[(h / 3) as usize];
        let v = surface.faces[f as usize][(h % 3) as usize];
        let root = fans.find(h);
        match first.get(&v) {
            None => {
                first.insert(v, (root, f));
            }
            Some(&(r0, f0)) if r0 != root && best.is_none_or(|b| v < b.0) => {
                best = Some((v, f0, f));
            }
            Some(_) => {}
        }
    }
    best.map(|(_, a, b)| (a, b))
}

/// Cuts one chart; returns its mesh and its interior cut edges (surface half-edges). `pre`
/// are local half-edges cut from the start (an earlier cut, a slit): chart borders among
/// them are ignored.
fn cut_chart(
    surface: &Surface,
    topo: &Topology,
    chart: u32,
    faces: &[u32],
    pre: &[u32],
) -> Result<(ChartMesh, Vec<u32>), CutError> {
    let twin = local_twin(topo, faces);
    let local = Local {
        surface,
        faces,
        twin,
    };
    let mut cut = vec![false; faces.len() * 3];
    for &h in pre {
        let t = local.twin[h as usize];
        if t != NONE {
            cut[h as usize] = true;
            cut[t as usize] = true;
        }
    }
    // Three rounds suffice (pinch split, then the cut graph, then a closed chart's path); more
    // means something is wrong, and the error says so.
    for _round in 0..4 {
        let (lfaces, vertex_surface) = local.split(&cut);
        let t = Topology::build(&lfaces, vertex_surface.len())
            .map_err(|source| CutError::Topology { chart, source })?;
        let c0 = &t.components[0];
        if t.components.len() == 1 && c0.is_disk() {
            let cuts: Vec<u32> = (0..cut.len())
                .filter(|&h| cut[h] && h < local.twin[h] as usize)
                .map(|h| faces[h / 3] * 3 + (h % 3) as u32)
                .map(|h| h.min(topo.twin[h as usize]))
                .collect();
            let boundary = t
                .boundary_loop(0)
                .iter()
                .map(|&h| topology::endpoints(&lfaces, h).0)
                .collect();
            return Ok((
                ChartMesh {
                    faces: lfaces,
                    vertex_surface,
                    face_surface: faces.to_vec(),
                    boundary,
                },
                cuts,
            ));
        }
        if t.components.len() != 1 {
            break;
        }
        let added = if c0.boundary_loops == 0 && c0.genus == 0 {
            farthest_path_cut(surface, &lfaces, &vertex_surface, &t.twin)
        } else {
            cut_graph(surface, &lfaces, &vertex_surface, &t.twin)
        };
        if added.is_empty() {
            break;
        }
        for h in added {
            cut[h as usize] = true;
            cut[local.twin[h as usize] as usize] = true;
        }
    }
    let (lfaces, vs) = local.split(&cut);
    let t = Topology::build(&lfaces, vs.len())
        .map_err(|source| CutError::Topology { chart, source })?;
    let c0 = t.components.first();
    Err(CutError::NotADisk {
        chart,
        components: t.components.len(),
        euler: c0.map_or(0, |c| c.euler),
        loops: c0.map_or(0, |c| c.boundary_loops),
    })
}

fn centroid(surface: &Surface, vs: &[u32], f: &[u32; 3]) -> [f64; 3] {
    let p = f.map(|v| surface.positions[vs[v as usize] as usize]);
    [0, 1, 2].map(|k| (p[0][k] + p[1][k] + p[2][k]) / 3.0)
}

/// Interior half-edges (one of each twin pair) of the pruned cut graph of a chart with
/// boundary or genus (see the module docs).
fn cut_graph(surface: &Surface, faces: &[[u32; 3]], vs: &[u32], twin: &[u32]) -> Vec<u32> {
    let nf = faces.len();
    let cents: Vec<[f64; 3]> = faces.iter().map(|f| centroid(surface, vs, f)).collect();
    let mut mean = [0.0; 3];
    for c in &cents {
        for k in 0..3 {
            mean[k] += c[k] / nf as f64;
        }
    }
    let root = (0..nf)
        .min_by(|&a, &b| {
            dist2(cents[a], mean)
                .total_cmp(&dist2(cents[b], mean))
                .then(a.cmp(&b))
        })
        .unwrap_or(0);
    // Shortest-path tree of the dual graph.
    let mut dist = vec![f64::INFINITY; nf];
    let mut crossed = vec![false; twin.len()];
    let mut heap = BinaryHeap::new();
    dist[root] = 0.0;
    heap.push(MinDist(0.0, root as u32));
    let mut parent_edge = vec![NONE; nf];
    while let Some(MinDist(d, f)) = heap.pop() {
        if d > dist[f as usize] {
            continue;
        }
        if parent_edge[f as usize] != NONE {
            let h = parent_edge[f as usize];
            crossed[h as usize] = true;
            crossed[twin[h as usize] as usize] = true;
        }
        for k in 0..3 {
            let h = f * 3 + k;
            let t = twin[h as usize];
            if t == NONE {
                continue;
            }
            let g = t / 3;
            let nd = d + norm(sub(cents[f as usize], cents[g as usize]));
            if nd < dist[g as usize] {
                dist[g as usize] = nd;
                parent_edge[g as usize] = h;
                heap.push(MinDist(nd, g));
            }
        }
    }
    // Cut graph: boundary edges plus interior edges the tree does not cross; prune vertices of
    // degree one (never a boundary edge).
    let nv = vs.len();
    let mut degree = vec![0u32; nv];
    let mut in_cut = vec![false; twin.len()];
    for h in 0..twin.len() {
        let t = twin[h];
        let (a, b) = topology::endpoints(faces, h as u32);
        if t == NONE {
            degree[a as usize] += 1;
            degree[b as usize] += 1;
        } else if !crossed[h] && h < t as usize {
            in_cut[h] = true;
            degree[a as usize] += 1;
            degree[b as usize] += 1;
        }
    }
    let mut incident: Vec<Vec<u32>> = vec![Vec::new(); nv];
    for (h, _) in in_cut.iter().enumerate().filter(|(_, c)| **c) {
        let (a, b) = topology::endpoints(faces, h as u32);
        incident[a as usize].push(h as u32);
        incident[b as usize].push(h as u32);
    }
    let mut stack: Vec<u32> = (0..nv as u32)
        .filter(|&v| degree[v as usize] == 1)
        .collect();
    while let Some(v) = stack.pop() {
        if degree[v as usize] != 1 {
            continue;
        }
        let Some(&h) = incident[v as usize].iter().find(|&&h| in_cut[h as usize]) else {
            continue;
        };
        in_cut[h as usize] = false;
        let (a, b) = topology::endpoints(faces, h);
        for x in [a, b] {
            degree[x as usize] -= 1;
            if degree[x as usize] == 1 {
                stack.push(x);
            }
        }
    }
    (0..twin.len() as u32)
        .filter(|&h| in_cut[h as usize])
        .collect()
}

/// The edge path between the two vertices farthest apart (two Dijkstra sweeps), for opening
/// a closed genus-0 chart.
fn farthest_path_cut(surface: &Surface, faces: &[[u32; 3]], vs: &[u32], twin: &[u32]) -> Vec<u32> {
    let nv = vs.len();
    let pos = |v: u32| surface.positions[vs[v as usize] as usize];
    // Outgoing half-edges per vertex.
    let mut out: Vec<Vec<u32>> = vec![Vec::new(); nv];
    for h in 0..twin.len() as u32 {
        out[topology::endpoints(faces, h).0 as usize].push(h);
    }
    let sweep = |src: u32| -> (Vec<f64>, Vec<u32>) {
        let mut dist = vec![f64::INFINITY; nv];
        let mut via = vec![NONE; nv];
        let mut heap = BinaryHeap::new();
        dist[src as usize] = 0.0;
        heap.push(MinDist(0.0, src));
        while let Some(MinDist(d, v)) = heap.pop() {
            if d > dist[v as usize] {
                continue;
            }
            for &h in &out[v as usize] {
                let w = topology::endpoints(faces, h).1;
                let nd = d + norm(sub(pos(v), pos(w)));
                if nd < dist[w as usize] {
                    dist[w as usize] = nd;
                    via[w as usize] = h;
                    heap.push(MinDist(nd, w));
                }
            }
        }
        (dist, via)
    };
    let far = |d: &[f64]| {
        (0..nv as u32)
            .filter(|&v| d[v as usize].is_finite())
            .max_by(|&a, &b| d[a as usize].total_cmp(&d[b as usize]).then(b.cmp(&a)))
            .unwrap_or(0)
    };
    let (d0, _) = sweep(0);
    let a = far(&d0);
    let (d1, via) = sweep(a);
    let end = far(&d1);
    let mut v = end;
    let mut path = Vec::new();
    while v != a && via[v as usize] != NONE {
        let h = via[v as usize];
        path.push(h.min(twin[h as usize]));
        v = topology::endpoints(faces, h).0;
    }
    // A cut of one edge opens nothing: each end meets one cut edge, so no vertex splits and
    // the edge closes up again. On a closed chart whose farthest vertices are neighbours (a
    // tetrahedron, which capping charts with `max_charts` can leave whole), the path goes on
    // one more edge from its far end, which that end then splits along.
    if path.len() == 1
        && let Some(h) = out[end as usize]
            .iter()
            .copied()
            .filter(|&h| topology::endpoints(faces, h).1 != a)
            .min_by_key(|&h| topology::endpoints(faces, h).1)
    {
        path.push(h.min(twin[h as usize]));
    }
    path
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::clean::{CleanConfig, clean};
    use crate::mesh::primitives;

    fn surface_of(m: &crate::mesh::Mesh) -> (Surface, Topology) {
        let (s, _) = clean(m, &CleanConfig::default()).unwrap();
        let t = Topology::build(&s.faces, s.positions.len()).unwrap();
        (s, t)
    }

    fn one_chart(n: usize) -> Charts {
        Charts {
            face_chart: vec![0; n],
            count: 1,
        }
    }

    #[test]
    fn a_chart_touching_itself_at_a_vertex_is_found_and_split_there() {
        // A 4×4 grid of squares (two triangles each); the chart is all of it but the two cells
        // that meet the centre vertex on one diagonal, so it goes round and touches itself
        // there.
        let n = 4u32;
        let id = |i: u32, j: u32| j * (n + 1) + i;
        let mut positions = Vec::new();
        for j in 0..=n {
            for i in 0..=n {
                positions.push([i as f64, j as f64, 0.0]);
            }
        }
        let mut faces = Vec::new();
        let mut cell = Vec::new();
        for j in 0..n {
            for i in 0..n {
                faces.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                faces.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
                cell.extend([(i, j); 2]);
            }
        }
        let m = crate::mesh::Mesh::from_triangles(positions, faces, "");
        let (s, t) = surface_of(&m);
        let all: Vec<u32> = (0..s.faces.len() as u32)
            .filter(|&f| !matches!(cell[f as usize], (1, 2) | (2, 1)))
            .collect();
        let whole: Vec<u32> = (0..s.faces.len() as u32).collect();
        assert_eq!(pinch(&s, &t, &whole), None);
        let (a, b) = pinch(&s, &t, &all).expect("the centre vertex pinches");
        let centre = s
            .faces
            .iter()
            .flatten()
            .copied()
            .find(|&v| s.positions[v as usize] == [2.0, 2.0, 0.0])
            .unwrap();
        for f in [a, b] {
            assert!(s.faces[f as usize].contains(&centre));
        }
        let cells = [cell[a as usize], cell[b as usize]];
        assert!(
            cells.contains(&(1, 1)) && cells.contains(&(2, 2)),
            "{cells:?}"
        );
        // Split between them, the two fans end in different charts.
        let mut charts = Charts {
            face_chart: cell
                .iter()
                .map(|c| u32::from(matches!(c, (1, 2) | (2, 1))))
                .collect(),
            count: 2,
        };
        let geom =
            crate::segment::FaceGeom::new(&m, &s, &t, &crate::segment::SegmentConfig::default());
        crate::segment::split_faces_between(&geom, &t.twin, &mut charts, &all, (a, b));
        assert_ne!(charts.face_chart[a as usize], charts.face_chart[b as usize]);
        let halves = connected_charts(&t.twin, &charts);
        for c in 0..halves.count {
            let faces: Vec<u32> = all
                .iter()
                .copied()
                .filter(|&f| halves.face_chart[f as usize] == c)
                .collect();
            assert_eq!(pinch(&s, &t, &faces), None, "half {c} still pinches");
        }
    }

    fn assert_disks(cut: &Cut) {
        for (i, c) in cut.charts.iter().enumerate() {
            let t = Topology::build(&c.faces, c.vertex_surface.len()).unwrap();
            assert_eq!(t.components.len(), 1, "chart {i}");
            assert!(
                t.components[0].is_disk(),
                "chart {i}: {:?}",
                t.components[0]
            );
        }
    }

    #[test]
    fn open_cylinder_as_one_chart_gets_one_cut_across() {
        let (s, t) = surface_of(&primitives::open_cylinder(0.5, 2.0, 32, 16));
        let cut = cut(&s, &t, &one_chart(s.faces.len())).unwrap();
        assert_disks(&cut);
        // The shortest cut across is the 16 edges along the axis (diagonals are longer).
        assert!(
            cut.interior_cuts >= 16 && cut.interior_cuts <= 24,
            "{}",
            cut.interior_cuts
        );
    }

    #[test]
    fn whole_torus_and_closed_sphere_become_disks() {
        let (s, t) = surface_of(&primitives::torus(1.0, 0.35, 24, 12));
        assert_disks(&cut(&s, &t, &one_chart(s.faces.len())).unwrap());
        let (s, t) = surface_of(&primitives::cube_sphere(6, 0.0));
        let c = cut(&s, &t, &one_chart(s.faces.len())).unwrap();
        assert_disks(&c);
        assert!(c.interior_cuts > 0);
        let (s, t) = surface_of(&primitives::genus2(24));
        assert_disks(&cut(&s, &t, &one_chart(s.faces.len())).unwrap());
    }

    #[test]
    fn a_whole_tetrahedron_becomes_a_disk() {
        // Its two farthest vertices share an edge: cut along that edge alone, it stayed closed.
        let m = crate::mesh::Mesh::from_triangles(
            vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [0.0, 0.0, 1.0],
            ],
            vec![[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]],
            "",
        );
        let (s, t) = surface_of(&m);
        assert!(t.components[0].boundary_loops == 0 && t.components[0].genus == 0);
        let c = cut(&s, &t, &one_chart(s.faces.len())).unwrap();
        assert_disks(&c);
        assert_eq!(c.interior_cuts, 2);
    }
}
