//! Cleanup: from whatever a file holds to a manifold, consistently oriented surface.
//!
//! Steps, each counted in the [`CleanupReport`]:
//! 1. non-finite coordinates are an error, or (when configured) their faces are set aside;
//! 2. vertices are welded by position within a tolerance relative to the bounding-box diagonal
//!    (files split vertices at UV and normal seams; topology must not see those splits), and
//!    within a tenth of the shortest real edge at them, so small triangles keep their shape;
//! 3. faces that collapse (a repeated welded vertex, or zero area) and faces that repeat another
//!    face with the same winding are set aside, each with a *host* face whose chart it will
//!    borrow UVs from; a face repeating another with the opposite winding (a double-sided
//!    copy: foliage cards, cloth) is a surface of its own, the *back layer*, on vertices of its
//!    own, so each side gets texels of its own instead of a point; with `orient =
//!    "consistent"`, faces wound against their neighbours are turned over (and
//!    [`clean_oriented`] gives the mesh with them turned, for the stages and the output);
//! 4. non-manifold edges (more than two faces, or two faces winding the same way) are split
//!    into manifold pairs and boundaries, and vertices whose faces form several fans are split
//!    into one vertex per fan.
//!
//! The [`Surface`] is what the stages see. The output keeps every input face in input order:
//! set-aside faces are carried in [`CleanupReport::set_aside`], not lost.

use serde::Serialize;

use super::Mesh;
use super::topology::{self, NONE};
use crate::geom::{cross, dist2, dot, norm, sub};
use crate::hash::{FastMap, FastSet};

/// What to do with vertices whose coordinates are NaN or infinite.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum NonFinitePolicy {
    /// Fail with an error naming the first bad vertex.
    #[default]
    Error,
    /// Set aside every face touching a bad vertex and go on.
    DropFaces,
}

/// What to do with faces wound against their neighbours.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Orient {
    /// Re-wind them (the output's too) so each connected surface runs one way, the way most
    /// of its area already does.
    #[default]
    Consistent,
    /// Keep the file's winding: such faces are charted apart from their neighbours.
    Keep,
}

/// Cleanup settings (the `[cleanup]` config section).
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct CleanConfig {
    /// Weld distance as a fraction of the bounding-box diagonal; 0 welds exact duplicates only.
    pub weld_tolerance: f64,
    /// Policy for NaN/Inf coordinates.
    pub non_finite: NonFinitePolicy,
    /// Drop degenerate and duplicate faces from the output instead of giving them UVs borrowed
    /// from a neighbouring chart.
    pub drop_degenerate: bool,
    /// Faces wound against their neighbours: re-wound, or kept (see [`Orient`]).
    pub orient: Orient,
}

impl Default for CleanConfig {
    fn default() -> Self {
        CleanConfig {
            weld_tolerance: 1e-6,
            non_finite: NonFinitePolicy::Error,
            drop_degenerate: false,
            orient: Orient::Consistent,
        }
    }
}

/// Why a face is not part of the surface.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SetAsideReason {
    /// A corner has a NaN or infinite coordinate.
    NonFinite,
    /// Two corners weld to the same point (a zero-length edge).
    CollapsedEdge,
    /// Three distinct points on a line: zero area.
    ZeroArea,
    /// Repeats an earlier face with the same winding.
    Duplicate,
}

/// A face kept out of the surface, and the surface face whose chart will give it UVs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct SetAside {
    /// Input face index.
    pub face: u32,
    /// Why.
    pub reason: SetAsideReason,
    /// An input face of the surface sharing a point with it (for duplicates: the face it
    /// repeats), or `None` when it touches nothing that survived.
    pub host: Option<u32>,
}

/// What cleanup did, counted per step.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct CleanupReport {
    /// Vertices in the input.
    pub input_vertices: usize,
    /// Faces in the input.
    pub input_faces: usize,
    /// Absolute weld distance used (tolerance × bbox diagonal).
    pub weld_distance: f64,
    /// Input vertices merged into another (input vertices − welded points).
    pub welded_vertices: usize,
    /// Vertices with NaN or infinite coordinates.
    pub non_finite_vertices: usize,
    /// V − E + F of the kept faces right after welding, before non-manifold repair.
    pub welded_euler: i64,
    /// Faces touching a non-finite vertex (with `non_finite = "drop_faces"`).
    pub non_finite_faces: usize,
    /// Faces with a zero-length edge after welding.
    pub collapsed_faces: usize,
    /// Faces with zero area.
    pub zero_area_faces: usize,
    /// Faces repeating another with the same winding.
    pub duplicate_faces: usize,
    /// Faces repeating another with opposite winding: kept, as the back layer.
    pub double_sided_faces: usize,
    /// Faces re-wound to run the way their neighbours do (see [`Surface::rewound`]).
    pub rewound_faces: usize,
    /// Edges shared by more than two faces, or by two faces winding the same way.
    pub non_manifold_edges: usize,
    /// Points that had to be split into several surface vertices (non-manifold vertices,
    /// including those at the ends of split edges).
    pub split_vertices: usize,
    /// Surface vertices added by those splits.
    pub added_vertices: usize,
    /// Every set-aside face, in input order.
    pub set_aside: Vec<SetAside>,
}

impl CleanupReport {
    /// True when cleanup changed nothing but exact-duplicate welding.
    pub fn is_clean(&self) -> bool {
        self.set_aside.is_empty()
            && self.double_sided_faces == 0
            && self.non_manifold_edges == 0
            && self.split_vertices == 0
    }
}

/// The manifold surface the stages work on.
#[derive(Debug, Clone, PartialEq)]
pub struct Surface {
    /// Position per surface vertex.
    pub positions: Vec<[f64; 3]>,
    /// Triangles over surface vertices, consistently oriented within each component.
    pub faces: Vec<[u32; 3]>,
    /// Input face per surface face.
    pub face_source: Vec<u32>,
    /// Welded point per surface vertex: vertices split apart by cleanup share a point, and so do
    /// seam copies later on.
    pub vertex_point: Vec<u32>,
    /// Welded point per input vertex.
    pub input_point: Vec<u32>,
    /// Input faces whose surface face runs their corners the other way (`orient =
    /// "consistent"`), ascending: the output writes them that way too.
    pub rewound: Vec<u32>,
}

/// A cleanup failure the configuration does not allow us to work around.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CleanError {
    /// A vertex coordinate is NaN or infinite and the policy is `error`.
    #[error(
        "vertex {vertex} has a non-finite coordinate ({value}); {count} such vertices in all \
         (set [cleanup] non_finite = \"drop_faces\" to drop their faces)"
    )]
    NonFinite {
        /// First offending vertex (0-based).
        vertex: usize,
        /// Its bad coordinate.
        value: f64,
        /// How many vertices are affected.
        count: usize,
    },
    /// The non-manifold resolution did not converge (a bug, reported instead of looping).
    #[error("could not make the surface manifold after {0} rounds")]
    NonManifold(usize),
}

/// The faces (indices into `faces`, triangles over welded points) to re-wind so that every
/// edge two faces share runs one way in one and the other way in the other, as on any
/// orientable surface a file winds consistently. Files exported from CAD and scans sometimes
/// wind a scatter of faces backwards; left as they are, each such face meets its neighbours
/// along edges that run the same way, which cleanup must split, and the surface falls apart
/// into islands of a face or two.
///
/// Faces are joined across edges exactly two of them share. Each connected set keeps the
/// winding of the larger area (`area` per face), its other faces are listed, in order. A set
/// that cannot be wound consistently (a Möbius band) keeps the winding its first face reached
/// each face with; its remaining conflicts are split by cleanup as before.
fn against_neighbours(faces: &[[u32; 3]], area: impl Fn(usize) -> f64) -> Vec<usize> {
    let n = faces.len();
    let mut pairs: Vec<(u32, u32, bool)> = Vec::new();
    let mut start = vec![0u32; n + 1];
    let from = |h: u32| topology::endpoints(faces, h).0;
    for run in topology::runs(&topology::edge_runs(faces)) {
        if let [(_, h0), (_, h1)] = run {
            let (f, g) = (h0 / 3, h1 / 3);
            if f != g {
                // Both run it the same way: one of the two is wound against the other.
                pairs.push((f, g, from(*h0) == from(*h1)));
                start[f as usize + 1] += 1;
                start[g as usize + 1] += 1;
            }
        }
    }
    if pairs.iter().all(|p| !p.2) {
        return Vec::new();
    }
    for f in 0..n {
        start[f + 1] += start[f];
    }
    let mut fill = start.clone();
    let mut adj = vec![(0u32, false); start[n] as usize];
    for &(f, g, against) in &pairs {
        adj[fill[f as usize] as usize] = (g, against);
        fill[f as usize] += 1;
        adj[fill[g as usize] as usize] = (f, against);
        fill[g as usize] += 1;
    }
    // Flood each connected set from its first face: `turned` marks faces wound against it.
    let mut turned: Vec<Option<bool>> = vec![None; n];
    let mut out = Vec::new();
    let mut queue = std::collections::VecDeque::new();
    for root in 0..n {
        if turned[root].is_some() {
            continue;
        }
        turned[root] = Some(false);
        queue.push_back(root as u32);
        let mut members = Vec::new();
        let mut area_turned = [0.0f64; 2];
        while let Some(f) = queue.pop_front() {
            let t = turned[f as usize].unwrap_or(false);
            members.push(f as usize);
            area_turned[usize::from(t)] += area(f as usize);
            for &(g, against) in &adj[start[f as usize] as usize..start[f as usize + 1] as usize] {
                if turned[g as usize].is_none() {
                    turned[g as usize] = Some(t ^ against);
                    queue.push_back(g);
                }
            }
        }
        // Keep the winding most of the area has (the first face's on a tie).
        let flip = area_turned[1] <= area_turned[0];
        out.extend(members.into_iter().filter(|&f| turned[f] == Some(flip)));
    }
    out.sort_unstable();
    out
}

/// [`clean`], and the mesh with the faces cleanup re-wound ([`Surface::rewound`]) re-wound,
/// when there are any: the mesh the stages and the output then work on, whose faces' corners
/// match the surface's.
pub fn clean_oriented(
    mesh: &Mesh,
    cfg: &CleanConfig,
) -> Result<(Option<Mesh>, Surface, CleanupReport), CleanError> {
    let (surface, report) = clean(mesh, cfg)?;
    let rewound = (!surface.rewound.is_empty()).then(|| {
        let mut m = mesh.clone();
        for &f in &surface.rewound {
            m.faces[f as usize].swap(1, 2);
        }
        m
    });
    Ok((rewound, surface, report))
}

/// Cleans `mesh` into a manifold [`Surface`] and reports what was done.
pub fn clean(mesh: &Mesh, cfg: &CleanConfig) -> Result<(Surface, CleanupReport), CleanError> {
    let mut report = CleanupReport {
        input_vertices: mesh.positions.len(),
        input_faces: mesh.faces.len(),
        ..CleanupReport::default()
    };
    let finite: Vec<bool> = mesh
        .positions
        .iter()
        .map(|p| p.iter().all(|c| c.is_finite()))
        .collect();
    report.non_finite_vertices = finite.iter().filter(|&&f| !f).count();
    if report.non_finite_vertices > 0 && cfg.non_finite == NonFinitePolicy::Error {
        let vertex = finite.iter().position(|&f| !f).unwrap_or(0);
        let value = mesh.positions[vertex]
            .iter()
            .copied()
            .find(|c| !c.is_finite())
            .unwrap_or(f64::NAN);
        return Err(CleanError::NonFinite {
            vertex,
            value,
            count: report.non_finite_vertices,
        });
    }

    // 2. Weld.
    let diag = mesh.bounds().map_or(0.0, |(lo, hi)| norm(sub(hi, lo)));
    report.weld_distance = cfg.weld_tolerance.max(0.0) * diag;
    let (input_point, point_pos) =
        weld(&mesh.positions, &mesh.faces, &finite, report.weld_distance);
    let finite_inputs = finite.iter().filter(|&&f| f).count();
    // Non-finite vertices each keep a point of their own at the end of the point list.
    report.welded_vertices = finite_inputs - (point_pos.len() - report.non_finite_vertices);

    // 3. Classify faces in input order.
    let mut active: Vec<u32> = Vec::with_capacity(mesh.faces.len());
    let mut seen: FastMap<[u32; 3], u32> = FastMap::default();
    let mut pending: Vec<(u32, SetAsideReason, Option<u32>)> = Vec::new();
    let mut back: FastSet<u32> = FastSet::default();
    for (f, tri) in mesh.faces.iter().enumerate() {
        let f = f as u32;
        if tri.iter().any(|&v| !finite[v as usize]) {
            pending.push((f, SetAsideReason::NonFinite, None));
            continue;
        }
        let p = tri.map(|v| input_point[v as usize]);
        if p[0] == p[1] || p[1] == p[2] || p[0] == p[2] {
            pending.push((f, SetAsideReason::CollapsedEdge, None));
            continue;
        }
        let [a, b, c] = p.map(|i| point_pos[i as usize]);
        let lmax2 = dist2(a, b).max(dist2(b, c)).max(dist2(c, a));
        let cr = cross(sub(b, a), sub(c, a));
        // Double area against the longest edge squared: scale-free, so a tiny but well-shaped
        // triangle survives and only a true needle (height < 1e-9 of its length) is dropped.
        if dot(cr, cr).sqrt() <= 1e-9 * lmax2 {
            pending.push((f, SetAsideReason::ZeroArea, None));
            continue;
        }
        // Canonical rotation (smallest index first) keeps the winding in the key.
        let r = (0..3).min_by_key(|&i| p[i]).unwrap_or(0);
        let key = [p[r], p[(r + 1) % 3], p[(r + 2) % 3]];
        let flipped = [key[0], key[2], key[1]];
        if let Some(&orig) = seen.get(&key) {
            pending.push((f, SetAsideReason::Duplicate, Some(orig)));
            continue;
        }
        // (A repeat of either side matched `key` above: the flipped key is always a front face's.)
        if seen.contains_key(&flipped) {
            back.insert(f);
            report.double_sided_faces += 1;
        }
        seen.insert(key, f);
        active.push(f);
    }
    // χ right after welding, before any repair: what tools that only weld (trimesh, xatlas)
    // see. Welding can pinch two boundaries together, which the repair below undoes.
    let welded: Vec<[u32; 3]> = active
        .iter()
        .map(|&f| mesh.faces[f as usize].map(|v| input_point[v as usize]))
        .collect();
    report.welded_euler = topology::raw_euler(&welded).2;
    // The back layer runs on a second copy of the points. Sharing the front's would glue the
    // two sides into a zero-thickness closed sheet along every edge, four faces to an edge.
    let points = point_pos.len() as u32;
    let welded: Vec<[u32; 3]> = active
        .iter()
        .zip(welded)
        .map(|(f, t)| {
            if back.contains(f) {
                t.map(|p| p + points)
            } else {
                t
            }
        })
        .collect();

    // 3b. Faces wound against their neighbours (see `against_neighbours`), turned over.
    let mut welded = welded;
    let mut rewound = Vec::new();
    if cfg.orient == Orient::Consistent {
        let area = |i: usize| {
            let [a, b, c] = mesh.faces[active[i] as usize].map(|v| mesh.positions[v as usize]);
            norm(cross(sub(b, a), sub(c, a)))
        };
        for i in against_neighbours(&welded, area) {
            welded[i].swap(1, 2);
            rewound.push(active[i]);
        }
    }
    report.rewound_faces = rewound.len();

    // Host faces for collapsed ones: any surviving face sharing a point, lowest index first.
    let mut point_face: Vec<u32> = vec![NONE; point_pos.len()];
    for &f in &active {
        for &v in &mesh.faces[f as usize] {
            let p = input_point[v as usize] as usize;
            if point_face[p] == NONE {
                point_face[p] = f;
            }
        }
    }
    for (face, reason, host) in pending {
        let host = host.or_else(|| {
            mesh.faces[face as usize]
                .iter()
                .filter(|&&v| finite[v as usize])
                .map(|&v| point_face[input_point[v as usize] as usize])
                .find(|&h| h != NONE)
        });
        match reason {
            SetAsideReason::NonFinite => report.non_finite_faces += 1,
            SetAsideReason::CollapsedEdge => report.collapsed_faces += 1,
            SetAsideReason::ZeroArea => report.zero_area_faces += 1,
            SetAsideReason::Duplicate => report.duplicate_faces += 1,
        }
        report.set_aside.push(SetAside { face, reason, host });
    }

    // 4. Manifold resolution.
    let mut faces = welded;
    // Unused ids (most of the back copy) vanish in the first round's renumbering.
    let mut vertex_point: Vec<u32> = (0..points).chain(0..points).collect();
    let mut forced: FastSet<u64> = FastSet::default();
    const MAX_ROUNDS: usize = 64;
    let mut round = 0;
    loop {
        round += 1;
        if round > MAX_ROUNDS {
            return Err(CleanError::NonManifold(MAX_ROUNDS));
        }
        let (twin, bad_edges) = pair_halfedges(&faces, &forced);
        if round == 1 {
            report.non_manifold_edges = bad_edges;
        }
        // One vertex per fan.
        let mut fans = topology::fan_classes(&twin);
        let mut new_id: Vec<u32> = vec![NONE; twin.len()];
        let mut new_point: Vec<u32> = Vec::with_capacity(vertex_point.len());
        let mut new_faces = faces.clone();
        for h in 0..twin.len() as u32 {
            let root = fans.find(h) as usize;
            if new_id[root] == NONE {
                let old = faces[(h / 3) as usize][(h % 3) as usize];
                new_point.push(vertex_point[old as usize]);
                new_id[root] = (new_point.len() - 1) as u32;
            }
            new_faces[(h / 3) as usize][(h % 3) as usize] = new_id[root];
        }
        faces = new_faces;
        vertex_point = new_point;
        // With no non-manifold edge the pairing is the index structure's own, and a fan split
        // keeps twins on shared vertex ids (both ends of a twin pair are in one fan), so the
        // check below cannot fail: skip its sort.
        if bad_edges == 0 && forced.is_empty() {
            break;
        }
        // Does the index structure now agree with the pairing? Edges where it does not are
        // unpaired outright in the next round, which always separates them further; two
        // opposite half-edges the pairing left apart are simply glued next round.
        forced.clear();
        let mut all_consistent = true;
        for run in topology::runs(&topology::edge_runs(&faces)) {
            let start = |h: u32| topology::endpoints(&faces, h).0;
            match run {
                [_] => {}
                [(_, h0), (_, h1)] if twin[*h0 as usize] == *h1 => {}
                [(_, h0), (_, h1)] if start(*h0) != start(*h1) => all_consistent = false,
                _ => {
                    all_consistent = false;
                    forced.insert(run[0].0);
                }
            }
        }
        if all_consistent {
            break;
        }
    }

    // Copies per point and layer: the back layer's own copy is not a split.
    let mut in_back = vec![false; vertex_point.len()];
    for (t, f) in faces.iter().zip(&active) {
        if back.contains(f) {
            t.iter().for_each(|&v| in_back[v as usize] = true);
        }
    }
    let mut copies = vec![0usize; 2 * point_pos.len()];
    for (&p, &b) in vertex_point.iter().zip(&in_back) {
        copies[p as usize + if b { point_pos.len() } else { 0 }] += 1;
    }
    report.split_vertices = copies.iter().filter(|&&c| c > 1).count();
    report.added_vertices = copies.iter().map(|&c| c.saturating_sub(1)).sum();

    let surface = Surface {
        positions: vertex_point
            .iter()
            .map(|&p| point_pos[p as usize])
            .collect(),
        faces,
        face_source: active,
        vertex_point,
        input_point,
        rewound,
    };
    Ok((surface, report))
}

/// Pairs half-edges into twins: along each undirected edge, each half-edge is matched with the
/// first later unmatched half-edge running the other way (face order, so deterministic).
/// Edges in `forced` stay unpaired. Returns the twin table and how many edges were
/// non-manifold (more than two half-edges, or a same-direction pair).
fn pair_halfedges(faces: &[[u32; 3]], forced: &FastSet<u64>) -> (Vec<u32>, usize) {
    let mut twin = vec![NONE; faces.len() * 3];
    let mut bad = 0;
    let start = |h: u32| topology::endpoints(faces, h).0;
    for run in topology::runs(&topology::edge_runs(faces)) {
        let nonmanifold = run.len() > 2 || (run.len() == 2 && start(run[0].1) == start(run[1].1));
        bad += usize::from(nonmanifold);
        if forced.contains(&run[0].0) {
            continue;
        }
        for i in 0..run.len() {
            let h = run[i].1;
            if twin[h as usize] != NONE {
                continue;
            }
            if let Some(&(_, t)) = run[i + 1..]
                .iter()
                .find(|&&(_, t)| twin[t as usize] == NONE && start(t) != start(h))
            {
                twin[h as usize] = t;
                twin[t as usize] = h;
            }
        }
    }
    (twin, bad)
}

/// An edge shorter than this share of its face's longest edge is a needle's; the weld may
/// collapse it (the face was degenerate in all but rounding).
const NEEDLE_EDGE: f64 = 0.1;

/// Welds positions within `distance` (exact duplicates when 0). Returns the point per input
/// vertex (non-finite vertices get their own points) and the point positions. Sequential in
/// vertex order, so the first vertex of a cluster is its representative, deterministically.
///
/// Two vertices weld only when they are also closer than [`NEEDLE_EDGE`] times the shortest
/// edge of real shape (not a needle's) at either of them: the weld joins copies of a point
/// (split at UV and normal seams, or rounded apart), and collapses needles, but a small part
/// of a large scene, whose triangles are smaller than the weld distance, keeps its shape (a
/// 1 cm sphere beside a 1 km plane was welded into a non-manifold knot).
fn weld(
    positions: &[[f64; 3]],
    faces: &[[u32; 3]],
    finite: &[bool],
    distance: f64,
) -> (Vec<u32>, Vec<[f64; 3]>) {
    let mut point_of = vec![NONE; positions.len()];
    let mut points: Vec<[f64; 3]> = Vec::new();
    let mut non_finite_points = Vec::new();
    if distance > 0.0 {
        // Each vertex's own weld distance, from the real edges around it.
        let nv = positions.len();
        let mut reach_of = vec![distance; nv];
        for f in faces {
            if f.iter().any(|&v| v as usize >= nv || !finite[v as usize]) {
                continue;
            }
            let len = |e: usize| {
                let (a, b) = (f[e] as usize, f[(e + 1) % 3] as usize);
                dist2(positions[a], positions[b]).sqrt()
            };
            let lens = [len(0), len(1), len(2)];
            let longest = lens.iter().copied().fold(0.0, f64::max);
            for (e, &l) in lens.iter().enumerate() {
                if l > NEEDLE_EDGE * longest {
                    for v in [f[e], f[(e + 1) % 3]] {
                        let r = &mut reach_of[v as usize];
                        *r = r.min(NEEDLE_EDGE * l);
                    }
                }
            }
        }
        // Per point, its representative's weld distance.
        let mut point_reach: Vec<f64> = Vec::new();
        // Cells twice the distance wide: a point's neighbours within the distance lie in the
        // cells its box of half-width 1.01 × distance (the margin for rounding) overlaps,
        // two per axis nearly always, 8 lookups where cells of the distance took 27.
        let cell = 2.0 * distance;
        let at = |c: f64| (c / cell).floor() as i64;
        let key = |p: [f64; 3]| p.map(at);
        let reach = 1.01 * distance;
        let mut grid: FastMap<[i64; 3], Vec<u32>> = FastMap::default();
        for (i, &p) in positions.iter().enumerate() {
            if !finite[i] {
                non_finite_points.push(i);
                continue;
            }
            let k = key(p);
            let (lo, hi) = (p.map(|c| at(c - reach)), p.map(|c| at(c + reach)));
            let mut best: Option<u32> = None;
            for x in lo[0]..=hi[0] {
                for y in lo[1]..=hi[1] {
                    for z in lo[2]..=hi[2] {
                        if let Some(cands) = grid.get(&[x, y, z]) {
                            for &q in cands {
                                let r = reach_of[i].min(point_reach[q as usize]);
                                if dist2(points[q as usize], p) <= r * r
                                    && best.is_none_or(|b| q < b)
                                {
                                    best = Some(q);
                                }
                            }
                        }
                    }
                }
            }
            point_of[i] = match best {
                Some(q) => q,
                None => {
                    points.push(p);
                    point_reach.push(reach_of[i]);
                    let q = (points.len() - 1) as u32;
                    grid.entry(k).or_default().push(q);
                    q
                }
            };
        }
    } else {
        let mut exact: FastMap<[u64; 3], u32> = FastMap::default();
        for (i, &p) in positions.iter().enumerate() {
            if !finite[i] {
                non_finite_points.push(i);
                continue;
            }
            // +0.0 and -0.0 are the same place.
            let k = p.map(|c| if c == 0.0 { 0 } else { c.to_bits() });
            point_of[i] = *exact.entry(k).or_insert_with(|| {
                points.push(p);
                (points.len() - 1) as u32
            });
        }
    }
    for i in non_finite_points {
        points.push(positions[i]);
        point_of[i] = (points.len() - 1) as u32;
    }
    (point_of, points)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::topology::Topology;

    #[test]
    fn weld_joins_each_vertex_to_the_first_point_within_the_distance() {
        // Clusters of points at 0.3-1.6 × the distance from a centre, centres on and beside
        // cell boundaries: the grid must find exactly what a brute-force scan finds.
        let d = 0.1;
        let mut rnd = crate::pack::tests::rng(0x2545_f491_4f6c_dd1d);
        let mut pos = Vec::new();
        for c in 0..60 {
            let centre = [
                c as f64 * 0.2,
                (c % 7) as f64 * 0.2 + 0.1 * (c % 2) as f64,
                0.05,
            ];
            pos.push(centre);
            for _ in 0..4 {
                let (r, a, b) = (
                    d * (0.3 + 1.3 * rnd()),
                    rnd() * std::f64::consts::TAU,
                    rnd() * std::f64::consts::PI,
                );
                pos.push([
                    centre[0] + r * a.cos() * b.sin(),
                    centre[1] + r * a.sin() * b.sin(),
                    centre[2] + r * b.cos(),
                ]);
            }
        }
        let finite = vec![true; pos.len()];
        let (point_of, points) = weld(&pos, &[], &finite, d);
        let mut want_points: Vec<[f64; 3]> = Vec::new();
        for (i, &p) in pos.iter().enumerate() {
            let q = want_points.iter().position(|&q| dist2(q, p) <= d * d);
            let q = q.unwrap_or_else(|| {
                want_points.push(p);
                want_points.len() - 1
            });
            assert_eq!(point_of[i] as usize, q, "vertex {i}");
        }
        assert_eq!(points, want_points);
        assert!(
            points.len() > 60 && points.len() < pos.len(),
            "{}",
            points.len()
        );
    }

    #[test]
    fn a_small_part_of_a_large_scene_keeps_its_shape_and_its_seam_copies_still_weld() {
        // A 1000-unit floor and a ball of radius 0.01 above it, written the way flat-shaded
        // exports write meshes: every face on corners of its own, the copies of a point
        // rounded apart by 1e-9. The ball's edges (about 8e-4) are shorter than the weld
        // distance (1e-6 of the 1414-unit diagonal): welding by distance alone joined
        // vertices across the ball into a non-manifold knot.
        let floor = crate::mesh::primitives::patch(10, |u, v| [1000.0 * u, 1000.0 * v, 0.0]);
        let ball = crate::mesh::primitives::cube_sphere(20, 0.0);
        let mut positions = floor.positions.clone();
        let mut faces = floor.faces.clone();
        let mut jitter = crate::pack::tests::rng(0x9e37_79b9_7f4a_7c15);
        for f in &ball.faces {
            let base = positions.len() as u32;
            for &v in f {
                let p = ball.positions[v as usize];
                positions.push(
                    [0, 1, 2]
                        .map(|k| [500.0, 500.0, 1.0][k] + 0.01 * p[k] + 1e-9 * (jitter() - 0.5)),
                );
            }
            faces.push([base, base + 1, base + 2]);
        }
        let mesh = Mesh::from_triangles(positions, faces, "scene");
        let (s, r) = clean(&mesh, &CleanConfig::default()).unwrap();
        assert!(r.set_aside.is_empty(), "{:?}", r.set_aside.len());
        assert_eq!(r.non_manifold_edges, 0);
        assert_eq!(
            r.welded_vertices,
            3 * ball.faces.len() - ball.positions.len()
        );
        let t = Topology::build(&s.faces, s.positions.len()).unwrap();
        assert_eq!(t.components.len(), 2);
        assert_eq!(
            t.components
                .iter()
                .filter(|c| c.is_closed() && c.genus == 0)
                .count(),
            1
        );
    }

    fn tetrahedron() -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
        let p = vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
        ];
        (p, vec![[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]])
    }

    fn reversed(f: &[[u32; 3]]) -> Vec<[u32; 3]> {
        f.iter().map(|&[a, b, c]| [a, c, b]).collect()
    }

    #[test]
    fn faces_wound_against_their_neighbours_are_rewound_to_the_majority() {
        // A torus with every fifth face written backwards: kept, each meets its neighbours
        // along same-direction edges and the surface falls apart; re-wound, it is one closed
        // torus again, each edge run once each way.
        let m = crate::mesh::primitives::torus(1.0, 0.4, 24, 12);
        let mut bad = m.clone();
        let turned: Vec<u32> = (0..m.faces.len() as u32).filter(|f| f % 5 == 2).collect();
        for &f in &turned {
            bad.faces[f as usize].swap(1, 2);
        }
        let cfg = CleanConfig::default();
        assert!(clean(&m, &cfg).unwrap().0.rewound.is_empty());
        let (fixed, s, r) = clean_oriented(&bad, &cfg).unwrap();
        assert_eq!(s.rewound, turned);
        assert_eq!(r.rewound_faces, turned.len());
        assert_eq!(fixed.map(|f| f.faces), Some(m.faces.clone()));
        assert_eq!(r.non_manifold_edges, 0);
        let t = Topology::build(&s.faces, s.positions.len()).unwrap();
        assert_eq!(t.components.len(), 1);
        assert!(t.components[0].is_closed() && t.components[0].genus == 1);
        // Kept, the same faces are charted apart: non-manifold edges, many components.
        let keep = CleanConfig {
            orient: Orient::Keep,
            ..cfg
        };
        let (none, s, r) = clean_oriented(&bad, &keep).unwrap();
        assert!(none.is_none() && r.rewound_faces == 0 && r.non_manifold_edges > 0);
        let t = Topology::build(&s.faces, s.positions.len()).unwrap();
        assert!(t.components.len() > 1);
    }

    #[test]
    fn rewinding_leaves_double_sided_copies_duplicates_and_mobius_bands_alone() {
        let (p, f) = tetrahedron();
        let cfg = CleanConfig::default();
        // Inside-out copy: a back layer, not faces to turn; a same-winding repeat: a duplicate.
        let mut faces = f.clone();
        faces.extend(reversed(&f));
        faces.push(f[1]);
        let rewound = |faces: Vec<[u32; 3]>| {
            let (s, _) = clean(&Mesh::from_triangles(p.clone(), faces, "t"), &cfg).unwrap();
            s.rewound
        };
        assert!(rewound(faces).is_empty());
        // The larger side keeps its winding: one reversed face of four turns back, whichever.
        let mut faces = f.clone();
        faces[3].swap(1, 2);
        assert_eq!(rewound(faces), vec![3]);
        // A Möbius band (a strip of 8 quads joined with a half twist) cannot be wound one
        // way: cleanup still makes a valid surface of it.
        let n = 8;
        let mut pos = Vec::new();
        for i in 0..n {
            let a = i as f64 / n as f64 * std::f64::consts::TAU;
            let tw = a / 2.0;
            for s in [-0.3f64, 0.3] {
                let r = 1.0 + s * tw.cos();
                pos.push([r * a.cos(), r * a.sin(), s * tw.sin()]);
            }
        }
        let mut faces = Vec::new();
        for i in 0..n {
            let (a, b) = (2 * i, 2 * i + 1);
            let (c, d) = if i + 1 < n {
                (2 * i + 2, 2 * i + 3)
            } else {
                (1, 0)
            };
            faces.push([a as u32, c as u32, d as u32]);
            faces.push([a as u32, d as u32, b as u32]);
        }
        let band = Mesh::from_triangles(pos, faces, "m");
        let (_, s, _) = clean_oriented(&band, &cfg).unwrap();
        assert_eq!(s.faces.len(), 2 * n);
        assert!(Topology::build(&s.faces, s.positions.len()).is_ok());
    }

    #[test]
    fn a_closed_shell_written_inside_out_as_well_is_two_closed_shells() {
        let (p, f) = tetrahedron();
        let mut faces = f.clone();
        faces.extend(reversed(&f));
        let mesh = Mesh::from_triangles(p, faces, "t");
        let (s, r) = clean(&mesh, &CleanConfig::default()).unwrap();
        assert!(r.set_aside.is_empty());
        assert_eq!(r.double_sided_faces, 4);
        // Each side on vertices of its own: no edge with four faces, nothing split.
        assert_eq!((r.non_manifold_edges, r.split_vertices), (0, 0));
        assert_eq!((s.faces.len(), s.positions.len()), (8, 8));
        assert_eq!(s.face_source, (0..8).collect::<Vec<u32>>());
        let t = Topology::build(&s.faces, s.positions.len()).unwrap();
        assert_eq!(t.components.len(), 2);
        assert!(t.components.iter().all(|c| c.is_closed() && c.genus == 0));
        // Every point has one vertex per side, at its place.
        let mut per_point = vec![0; 4];
        for (v, &pt) in s.vertex_point.iter().enumerate() {
            per_point[pt as usize] += 1;
            assert_eq!(s.positions[v], mesh.positions[pt as usize]);
        }
        assert_eq!(per_point, vec![2; 4]);
        assert!(!r.is_clean());
    }

    #[test]
    fn a_third_copy_of_a_double_sided_face_is_a_duplicate() {
        let (p, f) = tetrahedron();
        // Face 0, its back, then both again: a repeat of either side is a duplicate of it.
        let faces = vec![f[0], reversed(&f[..1])[0], f[0], reversed(&f[..1])[0]];
        let mesh = Mesh::from_triangles(p, faces, "t");
        let (s, r) = clean(&mesh, &CleanConfig::default()).unwrap();
        assert_eq!(r.double_sided_faces, 1);
        let got: Vec<(u32, SetAsideReason, Option<u32>)> = r
            .set_aside
            .iter()
            .map(|x| (x.face, x.reason, x.host))
            .collect();
        assert_eq!(
            got,
            vec![
                (2, SetAsideReason::Duplicate, Some(0)),
                (3, SetAsideReason::Duplicate, Some(1)),
            ]
        );
        assert_eq!(s.faces.len(), 2);
    }
}
