//! Segmentation: the cleaned surface divided into charts that flatten well.
//!
//! Region growing over the face graph, after Lévy et al. (LSCM, 2002, §3) and Sander et al.
//! ("Multi-chart geometry images", 2003), with xatlas's cost terms as a starting point:
//!
//! 1. **Seeds** are placed one per unassigned region at its deepest face (farthest from the
//!    region's border, by breadth-first layers): a farthest-point sampling that costs one pass.
//! 2. **Growth** is global best-first: every chart keeps candidates in one priority queue and the
//!    cheapest face over all charts joins next. The cost adds normal deviation from the chart's
//!    area-weighted mean normal (hard limit `max_angle`), loss of roundness (isoperimetric
//!    ratio), and boundary growth (faces that close gaps are rewarded, which keeps seams short).
//!    Costs are recomputed lazily when a popped candidate's chart has changed.
//! 3. **Lloyd iterations** move each seed to its chart's most central, best-fitting face and
//!    regrow from scratch, so charts stop depending on where the first seeds fell.
//! 4. **Merging** joins neighbours whose union still fits the normal cone, longest shared border
//!    first: fewer charts and less seam.
//! 5. **Straightening** ([`border`]) replaces every border by the shortest one a few face rings
//!    around it, so flattened charts have smooth outlines that pack closely.
//! 6. **Limits**: charts whose stretch estimate exceeds `max_stretch` are split (see
//!    [`split_chart`]), then charts are merged down to `max_charts`.
//!
//! Constraint edges (split-normal "hard" edges, creases, material borders, existing UV seams,
//! each when configured) are never crossed: a face cannot join a chart it touches across one,
//! and two charts sharing one never merge.

mod border;

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use serde::{Deserialize, Serialize};

use crate::geom::{MinDist, add_scaled, cross, dot, norm, norm2, sub};
use crate::mesh::Mesh;
use crate::mesh::clean::Surface;
use crate::mesh::topology::{NONE, Topology, endpoints};

/// `[segment]` settings.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct SegmentConfig {
    /// Largest angle (degrees) between a face normal and its chart's mean normal.
    pub max_angle: f64,
    /// Weight of the normal-deviation cost term.
    pub normal_weight: f64,
    /// Weight of the roundness (compactness) cost term.
    pub roundness_weight: f64,
    /// Weight of the boundary-length cost term.
    pub seam_weight: f64,
    /// A chart stops growing when its cheapest candidate costs more than this.
    pub max_cost: f64,
    /// Re-seed-and-regrow rounds after the first growth.
    pub lloyd_iterations: u32,
    /// Merge neighbouring charts whose union still fits the normal cone.
    pub merge: bool,
    /// Put seams on hard edges: edges where the input's vertex normals are split (unless
    /// the input is flat-shaded, see [`flat_shaded`]).
    pub hard_edges: bool,
    /// Also put seams on edges whose dihedral angle exceeds this (degrees); 0 turns it off.
    pub crease_angle: f64,
    /// Never let a chart span two materials.
    pub material_seams: bool,
    /// Keep the input's existing UV seams (UV set 0) as chart borders.
    pub keep_uv_seams: bool,
    /// At most this many charts (0: no limit). Wins over `max_stretch` when both bind, and
    /// caps the flattened atlas too (see [`crate::param::flatten_with`]).
    pub max_charts: u32,
    /// Split charts whose estimated Sander L2 stretch exceeds this (0: no limit). The estimate
    /// is the chart's projection onto its mean plane, an upper bound for a good flattening.
    pub max_stretch: f64,
}

impl Default for SegmentConfig {
    fn default() -> Self {
        SegmentConfig {
            max_angle: 80.0,
            normal_weight: 1.0,
            roundness_weight: 0.2,
            seam_weight: 0.5,
            max_cost: 1.0,
            lloyd_iterations: 2,
            merge: true,
            hard_edges: true,
            crease_angle: 0.0,
            material_seams: true,
            keep_uv_seams: false,
            max_charts: 0,
            max_stretch: 0.0,
        }
    }
}

/// The segmentation: a chart id per surface face.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Charts {
    /// Chart per surface face, `0..count`, numbered by first face.
    pub face_chart: Vec<u32>,
    /// Number of charts.
    pub count: u32,
}

/// Per-face geometry shared by growth, merging, splitting and the reports.
pub struct FaceGeom {
    /// Unit normal per surface face.
    pub normal: Vec<[f64; 3]>,
    /// Area per surface face.
    pub area: Vec<f64>,
    /// Centroid per surface face.
    pub centroid: Vec<[f64; 3]>,
    /// Length per half-edge.
    pub edge_len: Vec<f64>,
    /// Half-edges that charts may not cross.
    pub constraint: Vec<bool>,
    /// Hard edges were asked for but the input is flat-shaded (see [`flat_shaded`]), so its
    /// split normals are not constraints.
    pub flat_shaded: bool,
}

impl FaceGeom {
    /// Computes face geometry and the constraint edges `cfg` asks for.
    pub fn new(mesh: &Mesh, surface: &Surface, topo: &Topology, cfg: &SegmentConfig) -> Self {
        let nf = surface.faces.len();
        let mut normal = Vec::with_capacity(nf);
        let mut area = Vec::with_capacity(nf);
        let mut centroid = Vec::with_capacity(nf);
        for f in &surface.faces {
            let [a, b, c] = f.map(|v| surface.positions[v as usize]);
            let n = cross(sub(b, a), sub(c, a));
            let l = norm(n);
            area.push(l / 2.0);
            normal.push(if l > 0.0 {
                n.map(|x| x / l)
            } else {
                [0.0, 0.0, 1.0]
            });
            centroid.push([0, 1, 2].map(|k| (a[k] + b[k] + c[k]) / 3.0));
        }
        let edge_len: Vec<f64> = (0..nf as u32 * 3)
            .map(|h| {
                let (a, b) = endpoints(&surface.faces, h);
                norm(sub(
                    surface.positions[a as usize],
                    surface.positions[b as usize],
                ))
            })
            .collect();
        let cos_crease = cfg.crease_angle.to_radians().cos();
        let hard = if cfg.hard_edges {
            hard_edges(mesh, surface, topo)
        } else {
            None
        };
        let constraint = (0..nf as u32 * 3)
            .map(|h| {
                let t = topo.twin[h as usize];
                if t == NONE {
                    return false;
                }
                let (f, g) = ((h / 3) as usize, (t / 3) as usize);
                let (sf, sg) = (
                    surface.face_source[f] as usize,
                    surface.face_source[g] as usize,
                );
                if cfg.material_seams && mesh.face_material[sf] != mesh.face_material[sg] {
                    return true;
                }
                if cfg.crease_angle > 0.0 && dot(normal[f], normal[g]) < cos_crease {
                    return true;
                }
                if hard.as_ref().is_some_and(|hard| hard[h as usize]) {
                    return true;
                }
                if cfg.keep_uv_seams
                    && let Some(uv) = mesh.uv_sets.first()
                    && shared_corners(mesh, surface, h, t)
                        .iter()
                        .any(|&(p, q)| uv[p as usize] != uv[q as usize])
                {
                    return true;
                }
                false
            })
            .collect();
        FaceGeom {
            normal,
            area,
            centroid,
            edge_len,
            constraint,
            flat_shaded: cfg.hard_edges && mesh.normals.is_some() && hard.is_none(),
        }
    }
}

/// The input corners on either side of inner half-edge `h` (twin `t`), pairwise the same
/// surface vertex: `h` starts where `t` ends.
fn shared_corners(mesh: &Mesh, surface: &Surface, h: u32, t: u32) -> [(u32, u32); 2] {
    let corner = |h: u32, at_start: bool| {
        let i = (h % 3) as usize;
        let k = if at_start { i } else { (i + 1) % 3 };
        mesh.faces[surface.face_source[(h / 3) as usize] as usize][k]
    };
    [
        (corner(h, true), corner(t, false)),
        (corner(h, false), corner(t, true)),
    ]
}

/// Whether the input's vertex normals are split across inner half-edge `h` (by more than
/// 1°: the exporter split the normal on purpose, a hard edge).
fn normals_split(mesh: &Mesh, surface: &Surface, topo: &Topology, h: u32) -> bool {
    let Some(n) = &mesh.normals else {
        return false;
    };
    let t = topo.twin[h as usize];
    if t == NONE {
        return false;
    }
    shared_corners(mesh, surface, h, t).iter().any(|&(p, q)| {
        let (a, b) = (n[p as usize], n[q as usize]);
        let d = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        (d as f64) < 0.99985
    })
}

/// Share of inner edges with split normals above which a mesh counts as flat-shaded.
const FLAT_SHADED_SHARE: f64 = 0.5;

/// Per surface half-edge, whether it is a hard edge (the input's normals split across it);
/// `None` when the input has no normals or is flat-shaded (see [`flat_shaded`]).
fn hard_edges(mesh: &Mesh, surface: &Surface, topo: &Topology) -> Option<Vec<bool>> {
    mesh.normals.as_ref()?;
    let split: Vec<bool> = (0..topo.twin.len() as u32)
        .map(|h| normals_split(mesh, surface, topo, h))
        .collect();
    let (mut inner, mut hard) = (0usize, 0usize);
    for (h, &t) in topo.twin.iter().enumerate() {
        // Each inner edge once.
        if t != NONE && t as usize > h {
            inner += 1;
            hard += usize::from(split[h]);
        }
    }
    (hard as f64 <= FLAT_SHADED_SHARE * inner as f64).then_some(split)
}

/// Whether the input is flat-shaded: its normals split across most inner edges (every face
/// its own normal), so they mark faceting, not the hard edges an artist chose. Seams on all of
/// them would make nearly every triangle a chart (a flat-shaded spot: 4519 charts of 5856
/// faces, 8.8 s); segmentation then goes by the geometry alone, as for a mesh without normals.
pub fn flat_shaded(mesh: &Mesh, surface: &Surface, topo: &Topology) -> bool {
    mesh.normals.is_some() && hard_edges(mesh, surface, topo).is_none()
}

impl FaceGeom {
    /// Area-weighted sum of the faces' normals (its direction is their mean normal).
    pub fn normal_sum(&self, faces: &[u32]) -> [f64; 3] {
        let mut ns = [0.0; 3];
        for &f in faces {
            add_scaled(&mut ns, self.normal[f as usize], self.area[f as usize]);
        }
        ns
    }
}

/// A chart under construction: running sums from which cost terms are computed.
#[derive(Debug, Clone, Copy)]
struct ChartState {
    normal_sum: [f64; 3],
    area: f64,
    perimeter: f64,
    seed: u32,
    /// The mean normal and roundness of the sums above, kept with them: every candidate face
    /// is priced against them, many times per face added.
    mean: [f64; 3],
    roundness: f64,
}

impl ChartState {
    fn new(seed: u32) -> ChartState {
        let mut st = ChartState {
            normal_sum: [0.0; 3],
            area: 0.0,
            perimeter: 0.0,
            seed,
            mean: [0.0; 3],
            roundness: 0.0,
        };
        st.update();
        st
    }

    fn mean_normal(&self) -> [f64; 3] {
        self.mean
    }

    /// Recomputes the derived terms after the sums changed.
    fn update(&mut self) {
        let l = norm(self.normal_sum);
        self.mean = if l > 0.0 {
            self.normal_sum.map(|x| x / l)
        } else {
            [0.0, 0.0, 1.0]
        };
        self.roundness = roundness(self.perimeter, self.area);
    }
}

/// Perimeter² over 4π·area: 1 for a disk, larger the less round (1 for no area).
fn roundness(p: f64, a: f64) -> f64 {
    if a > 0.0 {
        p * p / (4.0 * std::f64::consts::PI * a)
    } else {
        1.0
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Candidate {
    cost: f64,
    face: u32,
    chart: u32,
}
impl Eq for Candidate {}
impl Ord for Candidate {
    fn cmp(&self, o: &Self) -> Ordering {
        // Min-heap on cost, ties broken by face then chart: a total, deterministic order.
        o.cost
            .total_cmp(&self.cost)
            .then(o.face.cmp(&self.face))
            .then(o.chart.cmp(&self.chart))
    }
}
impl PartialOrd for Candidate {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}

struct Grower<'a> {
    geom: &'a FaceGeom,
    twin: &'a [u32],
    cfg: &'a SegmentConfig,
    cos_max: f64,
    face_chart: Vec<u32>,
    charts: Vec<ChartState>,
}

impl<'a> Grower<'a> {
    fn new(geom: &'a FaceGeom, twin: &'a [u32], cfg: &'a SegmentConfig) -> Grower<'a> {
        Grower {
            geom,
            twin,
            cfg,
            cos_max: cfg.max_angle.clamp(1.0, 179.0).to_radians().cos(),
            face_chart: vec![NONE; geom.area.len()],
            charts: Vec::new(),
        }
    }

    /// Cost of adding face `f` to chart `c`, or `None` when a hard limit forbids it.
    fn cost(&self, f: u32, c: u32) -> Option<f64> {
        let g = self.geom;
        let st = &self.charts[c as usize];
        let n = st.mean_normal();
        let cos = dot(g.normal[f as usize], n);
        if cos < self.cos_max {
            return None;
        }
        let (mut l_in, mut l_out) = (0.0, 0.0);
        for k in 0..3 {
            let h = f * 3 + k;
            let t = self.twin[h as usize];
            let l = g.edge_len[h as usize];
            if t != NONE && self.face_chart[(t / 3) as usize] == c {
                if g.constraint[h as usize] {
                    return None;
                }
                l_in += l;
            } else {
                l_out += l;
            }
        }
        if l_in == 0.0 {
            return None;
        }
        let normal_term = (1.0 - cos) / (1.0 - self.cos_max).max(1e-9);
        let (a1, p1) = (st.area + g.area[f as usize], st.perimeter + l_out - l_in);
        let round_term = (1.0 - st.roundness / roundness(p1, a1).max(1e-12)).max(0.0);
        let seam_term = (l_out - l_in) / (l_out + l_in);
        Some(
            self.cfg.normal_weight * normal_term
                + self.cfg.roundness_weight * round_term
                + self.cfg.seam_weight * seam_term,
        )
    }

    fn add(&mut self, f: u32, c: u32) {
        let g = self.geom;
        let mut l_in = 0.0;
        let mut l_all = 0.0;
        for k in 0..3 {
            let h = (f * 3 + k) as usize;
            l_all += g.edge_len[h];
            let t = self.twin[h];
            if t != NONE && self.face_chart[(t / 3) as usize] == c {
                l_in += g.edge_len[h];
            }
        }
        self.face_chart[f as usize] = c;
        let st = &mut self.charts[c as usize];
        let (n, a) = (g.normal[f as usize], g.area[f as usize]);
        add_scaled(&mut st.normal_sum, n, a.max(1e-300));
        st.area += a;
        st.perimeter += l_all - 2.0 * l_in;
        st.update();
    }

    fn push_neighbours(&self, f: u32, heap: &mut BinaryHeap<Candidate>) {
        let c = self.face_chart[f as usize];
        for k in 0..3 {
            let t = self.twin[(f * 3 + k) as usize];
            if t == NONE {
                continue;
            }
            let g = t / 3;
            if self.face_chart[g as usize] == NONE
                && let Some(cost) = self.cost(g, c)
                && cost <= self.cfg.max_cost
            {
                heap.push(Candidate {
                    cost,
                    face: g,
                    chart: c,
                });
            }
        }
    }

    fn start_chart(&mut self, seed: u32) -> u32 {
        let c = self.charts.len() as u32;
        self.charts.push(ChartState::new(seed));
        self.add(seed, c);
        c
    }

    /// Grows every chart from its seed until no candidate is cheap enough, then seeds the
    /// leftover regions and repeats until every face belongs to a chart. Returns the faces
    /// its sweeps for seeds visited, at most [`SWEEP_BUDGET`] per face and one last sweep.
    fn grow_all(&mut self, seeds: &[u32]) -> usize {
        let nf = self.face_chart.len();
        self.face_chart = vec![NONE; nf];
        self.charts.clear();
        let mut heap = BinaryHeap::new();
        let mut pending: Vec<u32> = seeds.to_vec();
        // Faces the rounds' sweeps for new seeds have visited.
        let mut swept = 0usize;
        loop {
            for &s in &pending {
                if self.face_chart[s as usize] == NONE {
                    self.start_chart(s);
                    self.push_neighbours(s, &mut heap);
                }
            }
            self.grow(&mut heap);
            let unassigned = self.face_chart.iter().filter(|&&c| c == NONE).count();
            if unassigned == 0 {
                return swept;
            }
            if swept + unassigned > SWEEP_BUDGET * nf {
                // Rounds have stopped paying for their sweeps: seed the rest deepest first,
                // each grown before the next, from one sweep.
                for f in unassigned_by_depth(&self.face_chart, self.twin) {
                    if self.face_chart[f as usize] == NONE {
                        self.start_chart(f);
                        self.push_neighbours(f, &mut heap);
                        self.grow(&mut heap);
                    }
                }
                return swept + unassigned;
            }
            swept += unassigned;
            pending = deepest_unassigned(&self.face_chart, self.twin);
        }
    }

    /// Takes the queued candidates, cheapest first, while they stay within `max_cost`.
    fn grow(&mut self, heap: &mut BinaryHeap<Candidate>) {
        while let Some(cand) = heap.pop() {
            if self.face_chart[cand.face as usize] != NONE {
                continue;
            }
            // The chart may have changed since this was pushed: re-price it, and queue it
            // again when it has grown dearer (beyond REPRICE_SLACK).
            match self.cost(cand.face, cand.chart) {
                Some(cost) if cost <= self.cfg.max_cost => {
                    if cost > cand.cost + REPRICE_SLACK {
                        heap.push(Candidate { cost, ..cand });
                        continue;
                    }
                    self.add(cand.face, cand.chart);
                    self.push_neighbours(cand.face, heap);
                }
                _ => {}
            }
        }
    }

    /// A better seed per chart: the face nearest the chart's centroid among those whose normal
    /// is close to the chart's mean normal.
    fn reseed(&self) -> Vec<u32> {
        let g = self.geom;
        let nc = self.charts.len();
        let mut centroid = vec![[0.0f64; 3]; nc];
        for (f, &c) in self.face_chart.iter().enumerate() {
            let a = g.area[f].max(1e-300);
            add_scaled(&mut centroid[c as usize], g.centroid[f], a);
        }
        let mut best: Vec<(f64, u32)> = vec![(f64::INFINITY, NONE); nc];
        for (f, &c) in self.face_chart.iter().enumerate() {
            let st = &self.charts[c as usize];
            let ctr = centroid[c as usize].map(|x| x / st.area.max(1e-300));
            let d2 = norm2(sub(g.centroid[f], ctr)) / (st.area.max(1e-300) / std::f64::consts::PI);
            let score = d2 + 4.0 * (1.0 - dot(g.normal[f], st.mean_normal()));
            if score < best[c as usize].0 {
                best[c as usize] = (score, f as u32);
            }
        }
        best.iter()
            .zip(&self.charts)
            .map(|(&(_, f), st)| if f == NONE { st.seed } else { f })
            .collect()
    }
}

/// Faces, per face of the mesh, that the rounds of [`Grower::grow_all`] may sweep for seeds.
/// Each round seeds every region of unassigned faces once and sweeps them all; where growth
/// stalls (costs that barely let a seed take a neighbour, a max_cost near 0), each round adds a
/// few faces and the sweeps turn quadratic: `max_cost = 0.0001` kept stanford-bunny's
/// segmentation busy for 71 s, `seam_weight = 3` for 28 s (6.4 s and 2.8 s now, most of it
/// merging the small charts). Past the budget, the rest is seeded from one sweep. The corpus,
/// CGAL's demo meshes and DamagedHelmet sweep at most 87 faces per face at default settings.
const SWEEP_BUDGET: usize = 256;

/// How much dearer than its queued price a candidate may have grown and still be taken
/// (costs are sums of terms of order 1). Every face a chart takes shifts its roundness a
/// little, so on one large chart nearly every candidate comes out a hair dearer than it was
/// queued: at an exact comparison a 100k-face plane re-queued each 12 times (1.26M pushes a
/// growing pass, 420 ms of segmentation), at this slack 0.9 times (88 ms). No output of the
/// corpus, DamagedHelmet, the samples or the xatlas edge cases changed.
const REPRICE_SLACK: f64 = 1e-6;

/// One seed per connected region of unassigned faces: the face reached last by a
/// breadth-first sweep inward from the region's border (its deepest face), ties to the lowest
/// index. Regions with no border (a whole untouched component) start from their lowest face.
fn deepest_unassigned(face_chart: &[u32], twin: &[u32]) -> Vec<u32> {
    let mut seeds = Vec::new();
    sweep_unassigned(face_chart, twin, |members, depth| {
        let max_depth = depth.iter().copied().filter(|&d| d != u32::MAX).max();
        let deepest = members
            .iter()
            .zip(depth)
            .filter(|&(_, &d)| Some(d) == max_depth)
            .map(|(&f, _)| f)
            .min();
        seeds.extend(deepest);
    });
    seeds
}

/// Every unassigned face, deepest first (its depth as [`deepest_unassigned`] measures it), ties
/// to the lowest index: the seeds, in order, of growth that has stopped paying for its sweeps
/// (see [`SWEEP_BUDGET`]).
fn unassigned_by_depth(face_chart: &[u32], twin: &[u32]) -> Vec<u32> {
    let mut by_depth: Vec<(u32, u32)> = Vec::new();
    sweep_unassigned(face_chart, twin, |members, depth| {
        by_depth.extend(depth.iter().zip(members).map(|(&d, &f)| (d, f)));
    });
    by_depth.sort_unstable_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
    by_depth.into_iter().map(|(_, f)| f).collect()
}

/// Calls `visit(members, depth)` for each connected region of unassigned faces, in the order of
/// their lowest faces: the region's faces, and each one's breadth-first distance (in faces)
/// from the region's border (a face next to an assigned face or on the mesh boundary), or
/// from its first face when it has no border.
fn sweep_unassigned(face_chart: &[u32], twin: &[u32], mut visit: impl FnMut(&[u32], &[u32])) {
    let nf = face_chart.len();
    let mut region = vec![NONE; nf];
    let mut queue = std::collections::VecDeque::new();
    // Each face's position in its region's member list (valid while that region is swept).
    let mut local = vec![NONE; nf];
    for start in 0..nf as u32 {
        if face_chart[start as usize] != NONE || region[start as usize] != NONE {
            continue;
        }
        // Collect the region.
        let rid = start;
        let mut members = vec![start];
        region[start as usize] = rid;
        let mut i = 0;
        while i < members.len() {
            let f = members[i];
            i += 1;
            for k in 0..3 {
                let t = twin[(f * 3 + k) as usize];
                if t != NONE {
                    let g = t / 3;
                    if face_chart[g as usize] == NONE && region[g as usize] == NONE {
                        region[g as usize] = rid;
                        members.push(g);
                    }
                }
            }
        }
        // Breadth-first from its border faces.
        let mut depth = vec![u32::MAX; members.len()];
        for (i, &f) in members.iter().enumerate() {
            local[f as usize] = i as u32;
        }
        queue.clear();
        for (i, &f) in members.iter().enumerate() {
            let border = (0..3).any(|k| {
                let t = twin[(f * 3 + k) as usize];
                t == NONE || face_chart[(t / 3) as usize] != NONE
            });
            if border {
                depth[i] = 0;
                queue.push_back(i);
            }
        }
        if queue.is_empty() {
            depth[0] = 0;
            queue.push_back(0);
        }
        while let Some(i) = queue.pop_front() {
            let f = members[i];
            for k in 0..3 {
                let t = twin[(f * 3 + k) as usize];
                if t != NONE
                    && region[(t / 3) as usize] == rid
                    && let j = local[(t / 3) as usize] as usize
                    && depth[j] == u32::MAX
                {
                    depth[j] = depth[i] + 1;
                    queue.push_back(j);
                }
            }
        }
        visit(&members, &depth);
    }
}

/// Segments the surface into charts (see the module docs).
pub fn segment(mesh: &Mesh, surface: &Surface, topo: &Topology, cfg: &SegmentConfig) -> Charts {
    let geom = FaceGeom::new(mesh, surface, topo, cfg);
    segment_with(&geom, &topo.twin, cfg)
}

/// [`segment`] with the surface's [`FaceGeom`] already built (by the caller, who needs it
/// again for flattening and measuring).
pub fn segment_with(geom: &FaceGeom, twin: &[u32], cfg: &SegmentConfig) -> Charts {
    let nf = geom.area.len();
    if nf == 0 {
        return Charts {
            face_chart: Vec::new(),
            count: 0,
        };
    }
    let mut g = Grower::new(geom, twin, cfg);
    g.grow_all(&[]);
    for _ in 0..cfg.lloyd_iterations {
        let seeds = g.reseed();
        g.grow_all(&seeds);
    }
    let mut face_chart = g.face_chart;
    if cfg.merge {
        merge_charts(
            geom,
            twin,
            &mut face_chart,
            g.cos_max,
            cfg.max_stretch,
            0,
            None,
        );
        // Slivers and lone faces at sharp features: absorbed by the neighbour they share the
        // most border with, as long as no face of the union comes near perpendicular to it.
        let total: f64 = geom.area.iter().sum();
        merge_charts(
            geom,
            twin,
            &mut face_chart,
            SMALL_CHART_COS,
            cfg.max_stretch,
            0,
            Some(SMALL_CHART_SHARE * total),
        );
        let all: Vec<u32> = (0..nf as u32).collect();
        smooth_borders(geom, twin, &mut face_chart, g.cos_max, &all);
        border::straighten_borders(geom, twin, &mut face_chart, g.cos_max, &all, None);
    }
    let mut charts = renumber(face_chart);
    // Mean normals drift while charts grow and merge; a chart whose early faces ended up
    // folded against its final mean normal is split until every chart lies over its plane.
    split_while(geom, twin, &mut charts, |fs| folds_over(geom, fs));
    if cfg.max_stretch > 0.0 {
        split_while(geom, twin, &mut charts, |fs| {
            projected_stretch(geom, fs) > cfg.max_stretch
        });
    }
    if cfg.max_charts > 0 && charts.count > cfg.max_charts {
        let mut fc = charts.face_chart;
        merge_charts(
            geom,
            twin,
            &mut fc,
            -1.0,
            0.0,
            cfg.max_charts as usize,
            None,
        );
        charts = renumber(fc);
    }
    charts
}

/// Charts below this share of the surface area count as slivers to absorb.
const SMALL_CHART_SHARE: f64 = 0.002;
/// A sliver may join a chart if every face of the union stays within 85° of its mean normal:
/// beyond the growth cone, but never folded over, so the chart still projects without flips.
const SMALL_CHART_COS: f64 = 0.087_155_742_747_658_17;

/// Area-weighted normal sum and face count of each chart of a scope's faces, which border
/// moves keep up to date. Summed over the scope alone: whole for every chart the scope holds
/// all of (every chart when it is the surface, the two halves of a split), while a chart
/// outside it has no entry. Summing the whole surface for every split made repairing a
/// scene of thousands of small parts quadratic (1500 spheres, 384k faces: an eighth of the
/// run in these sums).
pub(crate) struct ChartSums(crate::hash::FastMap<u32, ([f64; 3], usize)>);

impl ChartSums {
    pub(crate) fn new(geom: &FaceGeom, face_chart: &[u32], scope: &[u32]) -> ChartSums {
        let mut sums: crate::hash::FastMap<u32, ([f64; 3], usize)> = Default::default();
        for &f in scope {
            let e = sums.entry(face_chart[f as usize]).or_insert(([0.0; 3], 0));
            add_scaled(&mut e.0, geom.normal[f as usize], geom.area[f as usize]);
            e.1 += 1;
        }
        ChartSums(sums)
    }

    /// Chart `c`'s normal sum (`None` outside the scope).
    pub(crate) fn normal(&self, c: u32) -> Option<[f64; 3]> {
        self.0.get(&c).map(|e| e.0)
    }

    /// Whether a face of unit `normal` lies within `cos_max` of chart `c`'s mean normal (not
    /// when the chart's normals cancel out); `None` outside the scope.
    pub(crate) fn in_cone(&self, c: u32, normal: [f64; 3], cos_max: f64) -> Option<bool> {
        self.normal(c).map(|n| {
            let l = norm(n);
            l > 0.0 && dot(normal, n) / l >= cos_max
        })
    }

    /// Chart `c`'s face count (`None` outside the scope).
    pub(crate) fn count(&self, c: u32) -> Option<usize> {
        self.0.get(&c).map(|e| e.1)
    }

    /// Face `f` moved from chart `from` to chart `to`.
    pub(crate) fn moved(&mut self, geom: &FaceGeom, f: usize, from: u32, to: u32) {
        for (c, sign) in [(from, -1.0), (to, 1.0)] {
            if let Some(e) = self.0.get_mut(&c) {
                add_scaled(&mut e.0, geom.normal[f], sign * geom.area[f]);
                if sign > 0.0 {
                    e.1 += 1;
                } else {
                    e.1 -= 1;
                }
            }
        }
    }
}

/// Straightens chart borders: a face with two of its edges on one neighbouring chart's border
/// (a tooth of a zig-zag) moves to that chart when it fits its normal cone and no constraint
/// edge is in the way. Such a face touches its own chart along one edge only, so moving it
/// never disconnects the chart; each move shortens the border. A few passes reach a fixed
/// point.
fn smooth_borders(
    geom: &FaceGeom,
    twin: &[u32],
    face_chart: &mut [u32],
    cos_max: f64,
    candidates: &[u32],
) {
    let mut sums = ChartSums::new(geom, face_chart, candidates);
    for _pass in 0..8 {
        let mut moved = false;
        for &f in candidates {
            let f = f as usize;
            let own = face_chart[f];
            // A chart outside the candidates' took this face earlier: it has more.
            if sums.count(own).is_some_and(|n| n <= 1) {
                continue;
            }
            let mut other = NONE;
            let mut n_other = 0;
            let mut blocked = false;
            for k in 0..3 {
                let h = f * 3 + k;
                let t = twin[h];
                if t == NONE {
                    continue;
                }
                let c = face_chart[(t / 3) as usize];
                if c != own {
                    if other == NONE || other == c {
                        other = c;
                        n_other += 1;
                        blocked |= geom.constraint[h];
                    } else {
                        blocked = true;
                    }
                }
            }
            if other == NONE || n_other < 2 || blocked {
                continue;
            }
            // A chart outside the candidates' (whose sum is not kept) takes the face only
            // without a cone to fit.
            let fits = sums.in_cone(other, geom.normal[f], cos_max);
            if !fits.unwrap_or(cos_max <= -1.0) {
                continue;
            }
            face_chart[f] = other;
            sums.moved(geom, f, own, other);
            moved = true;
        }
        if !moved {
            break;
        }
    }
}

/// Renumbers chart ids to `0..count` in order of first face.
fn renumber(mut face_chart: Vec<u32>) -> Charts {
    let mut map: crate::hash::FastMap<u32, u32> = crate::hash::FastMap::default();
    for c in &mut face_chart {
        let next = map.len() as u32;
        *c = *map.entry(*c).or_insert(next);
    }
    Charts {
        count: map.len() as u32,
        face_chart,
    }
}

/// Sander L2 stretch of projecting a face set onto the plane of its mean normal, each chart
/// rescaled to its own area (as `atlas_eval.py`'s per-chart L2). A face at angle θ to the
/// plane's normal maps with singular values 1 and cos θ, so the inverse map's stretch is
/// (1 + sec²θ)/2 per face. Infinite if any face is perpendicular or turned away.
pub fn projected_stretch(geom: &FaceGeom, faces: &[u32]) -> f64 {
    let ns = geom.normal_sum(faces);
    let l = norm(ns);
    if l == 0.0 {
        return f64::INFINITY;
    }
    let n = ns.map(|x| x / l);
    let (mut a3, mut auv, mut acc) = (0.0, 0.0, 0.0);
    for &f in faces {
        let c = dot(geom.normal[f as usize], n);
        if c <= 1e-6 {
            return f64::INFINITY;
        }
        let a = geom.area[f as usize];
        a3 += a;
        auv += a * c;
        acc += a * (1.0 + 1.0 / (c * c)) / 2.0;
    }
    if a3 <= 0.0 {
        return 1.0;
    }
    ((auv / a3) * acc / a3).sqrt()
}

/// Greedy merging of adjacent charts, longest shared border (relative to the smaller
/// perimeter) first. A merge needs every face of the union within the normal cone `cos_max`
/// (pass −1 to ignore the cone), no constraint edge on the shared border, and, when
/// `max_stretch > 0`, a projected stretch within it. With `small = Some(a)` only pairs where
/// one chart has less area than `a` qualify (absorbing slivers and single faces left at sharp
/// features). Stops early once `target` charts remain (0: merge while anything qualifies).
fn merge_charts(
    geom: &FaceGeom,
    twin: &[u32],
    face_chart: &mut [u32],
    cos_max: f64,
    max_stretch: f64,
    target: usize,
    small: Option<f64>,
) {
    let nc = face_chart
        .iter()
        .map(|&c| c as usize + 1)
        .max()
        .unwrap_or(0);
    let mut members: Vec<Vec<u32>> = vec![Vec::new(); nc];
    for (f, &c) in face_chart.iter().enumerate() {
        members[c as usize].push(f as u32);
    }
    let mut area: Vec<f64> = members
        .iter()
        .map(|fs| fs.iter().map(|&f| geom.area[f as usize]).sum())
        .collect();
    let mut alive = nc;
    let mut perimeter = vec![0.0f64; nc];
    // Shared border per chart pair; `blocked` pairs share a constraint edge.
    let mut shared: crate::hash::FastMap<(u32, u32), (f64, bool)> = crate::hash::FastMap::default();
    for h in 0..twin.len() {
        let c = face_chart[h / 3];
        let t = twin[h];
        if t == NONE || face_chart[(t / 3) as usize] != c {
            perimeter[c as usize] += geom.edge_len[h];
        }
        if t != NONE && (h as u32) < t {
            let d = face_chart[(t / 3) as usize];
            if d != c {
                let e = shared.entry((c.min(d), c.max(d))).or_insert((0.0, false));
                e.0 += geom.edge_len[h];
                e.1 |= geom.constraint[h];
            }
        }
    }
    // The charts each chart shares a border with: the pairs of `shared` it is in, so a merge
    // visits its two charts' borders, not every border (with thousands of charts, a scene
    // of small parts, the scan made merging quadratic: 16k charts took 9 s).
    let mut neighbours: Vec<Vec<u32>> = vec![Vec::new(); nc];
    for &(a, b) in shared.keys() {
        neighbours[a as usize].push(b);
        neighbours[b as usize].push(a);
    }
    let mut normal_sum: Vec<[f64; 3]> = members.iter().map(|fs| geom.normal_sum(fs)).collect();
    let mut parent: Vec<u32> = (0..nc as u32).collect();
    let find = |parent: &Vec<u32>, mut x: u32| {
        while parent[x as usize] != x {
            x = parent[x as usize];
        }
        x
    };
    let mut heap: BinaryHeap<(OrdF64, u32, u32)> = BinaryHeap::new();
    let mut keys: Vec<((u32, u32), (f64, bool))> = shared.iter().map(|(k, v)| (*k, *v)).collect();
    keys.sort_by_key(|e| e.0);
    for ((a, b), (len, blocked)) in keys {
        if !blocked {
            let score = border_score(len, &perimeter, (a, b));
            heap.push((OrdF64(score), u32::MAX - a, u32::MAX - b));
        }
    }
    // Entries go stale as charts merge: a popped pair is mapped to its current charts and
    // re-scored; if the score moved it is pushed back instead of merged.
    while alive > target {
        let Some((OrdF64(score), ia, ib)) = heap.pop() else {
            break;
        };
        let (ra, rb) = (find(&parent, u32::MAX - ia), find(&parent, u32::MAX - ib));
        if ra == rb {
            continue;
        }
        let (a, b) = (ra.min(rb), ra.max(rb));
        let Some(&(len, blocked)) = shared.get(&(a, b)) else {
            continue;
        };
        if blocked {
            continue;
        }
        let s = border_score(len, &perimeter, (a, b));
        if (s - score).abs() > 1e-12 * s.abs().max(1.0) {
            heap.push((OrdF64(s), u32::MAX - a, u32::MAX - b));
            continue;
        }
        if small.is_some_and(|lim| area[a as usize].min(area[b as usize]) >= lim) {
            continue;
        }
        let mut ns = normal_sum[a as usize];
        for k in 0..3 {
            ns[k] += normal_sum[b as usize][k];
        }
        let l = norm(ns);
        if cos_max > -1.0 {
            if l == 0.0 {
                continue;
            }
            let n = ns.map(|x| x / l);
            let ok = members[a as usize]
                .iter()
                .chain(&members[b as usize])
                .all(|&f| dot(geom.normal[f as usize], n) >= cos_max);
            if !ok {
                continue;
            }
        }
        if max_stretch > 0.0 {
            let union: Vec<u32> = members[a as usize]
                .iter()
                .chain(&members[b as usize])
                .copied()
                .collect();
            if projected_stretch(geom, &union) > max_stretch {
                continue;
            }
        }
        // Merge b into a.
        let moved = std::mem::take(&mut members[b as usize]);
        for &f in &moved {
            face_chart[f as usize] = a;
        }
        members[a as usize].extend(moved);
        members[a as usize].sort_unstable();
        normal_sum[a as usize] = ns;
        area[a as usize] += area[b as usize];
        perimeter[a as usize] += perimeter[b as usize] - 2.0 * len;
        parent[b as usize] = a;
        alive -= 1;
        // Move b's borders to a.
        for key in borders_of(&neighbours, b) {
            let Some(val) = shared.remove(&key) else {
                continue;
            };
            let other = if key.0 == b { key.1 } else { key.0 };
            neighbours[other as usize].retain(|&x| x != b);
            if other == a {
                continue;
            }
            let nk = (a.min(other), a.max(other));
            if !shared.contains_key(&nk) {
                neighbours[a as usize].push(other);
                neighbours[other as usize].push(a);
            }
            let e = shared.entry(nk).or_insert((0.0, false));
            e.0 += val.0;
            e.1 |= val.1;
            if !e.1 {
                let s = border_score(e.0, &perimeter, nk);
                heap.push((OrdF64(s), u32::MAX - nk.0, u32::MAX - nk.1));
            }
        }
        // a's other borders changed score (its perimeter changed): re-push them.
        neighbours[b as usize].clear();
        for nk in borders_of(&neighbours, a) {
            let e = shared[&nk];
            if !e.1 {
                let s = border_score(e.0, &perimeter, nk);
                heap.push((OrdF64(s), u32::MAX - nk.0, u32::MAX - nk.1));
            }
        }
        shared.remove(&(a, b));
    }
    // When a target must be reached, constraint borders and separate components may still
    // block it; nothing more can merge without crossing a constraint.
}

/// Merge priority of two charts: their shared border relative to the smaller perimeter.
fn border_score(len: f64, perimeter: &[f64], (a, b): (u32, u32)) -> f64 {
    len / perimeter[a as usize].min(perimeter[b as usize]).max(1e-300)
}

/// The chart pairs (sorted, so merging is deterministic) that involve chart `c`.
fn borders_of(neighbours: &[Vec<u32>], c: u32) -> Vec<(u32, u32)> {
    let mut v: Vec<(u32, u32)> = neighbours[c as usize]
        .iter()
        .map(|&o| (c.min(o), c.max(o)))
        .collect();
    v.sort_unstable();
    v
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct OrdF64(f64);
impl Eq for OrdF64 {}
impl Ord for OrdF64 {
    fn cmp(&self, o: &Self) -> Ordering {
        self.0.total_cmp(&o.0)
    }
}
impl PartialOrd for OrdF64 {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}

/// Splits every chart for which `too_bad` holds, recursively; single faces are never split
/// (they project isometrically, so both uses below end).
fn split_while(
    geom: &FaceGeom,
    twin: &[u32],
    charts: &mut Charts,
    too_bad: impl Fn(&[u32]) -> bool,
) {
    let mut members: Vec<Vec<u32>> = vec![Vec::new(); charts.count as usize];
    for (f, &c) in charts.face_chart.iter().enumerate() {
        members[c as usize].push(f as u32);
    }
    let mut c = 0;
    while c < members.len() {
        if members[c].len() > 1 && too_bad(&members[c]) {
            let new_id = split_faces(geom, twin, charts, &members[c]) as usize;
            members.push(Vec::new());
            debug_assert_eq!(members.len(), new_id + 1);
            // Border smoothing may also hand faces to third charts: every list stays exact, or
            // a chart would be split again over faces it no longer has, forever.
            for f in std::mem::take(&mut members[c]) {
                members[charts.face_chart[f as usize] as usize].push(f);
            }
            // Re-check the same chart: it kept one half.
            continue;
        }
        c += 1;
    }
}

/// True when some face of the set is within 5° of perpendicular to the set's mean normal (or
/// beyond): such a chart folds over itself and cannot be projected without flips.
fn folds_over(geom: &FaceGeom, faces: &[u32]) -> bool {
    let ns = geom.normal_sum(faces);
    let l = norm(ns);
    l == 0.0
        || faces
            .iter()
            .any(|&f| dot(geom.normal[f as usize], ns) / l < SMALL_CHART_COS)
}

/// Splits chart `chart` into two along a short cut and returns the new chart's id.
///
/// The two faces farthest apart (two sweeps of Dijkstra over face centroids) seed a two-source
/// Dijkstra; each face goes to the nearer seed. The border between the two halves crosses the
/// chart's long axis, so it is about as short as a cut can be, and both halves are connected.
/// The validate/repair stage calls this for charts that flatten badly.
pub fn split_chart(
    mesh: &Mesh,
    surface: &Surface,
    topo: &Topology,
    cfg: &SegmentConfig,
    charts: &mut Charts,
    chart: u32,
) -> Option<u32> {
    let geom = FaceGeom::new(mesh, surface, topo, cfg);
    let faces: Vec<u32> = (0..charts.face_chart.len() as u32)
        .filter(|&f| charts.face_chart[f as usize] == chart)
        .collect();
    if faces.len() < 2 {
        return None;
    }
    Some(split_faces(&geom, &topo.twin, charts, &faces))
}

/// Splits the chart made of `faces` in two (see [`split_chart`]); returns the new chart id.
pub fn split_faces(geom: &FaceGeom, twin: &[u32], charts: &mut Charts, faces: &[u32]) -> u32 {
    split_from(geom, twin, charts, faces, None)
}

/// [`split_faces`] with the halves grown from the surface faces `seeds` (both in `faces`,
/// distinct) instead of the two farthest apart: two faces on either side of a vertex where
/// the chart pinches, say, put that vertex on the new border.
pub fn split_faces_between(
    geom: &FaceGeom,
    twin: &[u32],
    charts: &mut Charts,
    faces: &[u32],
    seeds: (u32, u32),
) -> u32 {
    split_from(geom, twin, charts, faces, Some(seeds))
}

fn split_from(
    geom: &FaceGeom,
    twin: &[u32],
    charts: &mut Charts,
    faces: &[u32],
    seeds: Option<(u32, u32)>,
) -> u32 {
    let local: crate::hash::FastMap<u32, u32> = faces
        .iter()
        .enumerate()
        .map(|(i, &f)| (f, i as u32))
        .collect();
    let dijkstra = |sources: &[u32]| -> (Vec<f64>, Vec<u32>) {
        let mut dist = vec![f64::INFINITY; faces.len()];
        let mut owner = vec![NONE; faces.len()];
        let mut heap = BinaryHeap::new();
        for (k, &s) in sources.iter().enumerate() {
            dist[s as usize] = 0.0;
            owner[s as usize] = k as u32;
            heap.push(MinDist(0.0, s));
        }
        while let Some(MinDist(d, i)) = heap.pop() {
            if d > dist[i as usize] {
                continue;
            }
            let f = faces[i as usize];
            for k in 0..3 {
                let t = twin[(f * 3 + k) as usize];
                if t == NONE {
                    continue;
                }
                if let Some(&j) = local.get(&(t / 3)) {
                    let w = norm(sub(
                        geom.centroid[f as usize],
                        geom.centroid[(t / 3) as usize],
                    ));
                    let nd = d + w;
                    if nd < dist[j as usize] {
                        dist[j as usize] = nd;
                        owner[j as usize] = owner[i as usize];
                        heap.push(MinDist(nd, j));
                    }
                }
            }
        }
        (dist, owner)
    };
    let far = |dist: &[f64]| {
        (0..dist.len() as u32)
            .filter(|&i| dist[i as usize].is_finite())
            .max_by(|&a, &b| {
                dist[a as usize]
                    .total_cmp(&dist[b as usize])
                    .then(b.cmp(&a))
            })
            .unwrap_or(0)
    };
    let given = seeds
        .and_then(|(a, b)| Some((*local.get(&a)?, *local.get(&b)?)))
        .filter(|(a, b)| a != b);
    let (a, b) = match given {
        Some((a, b)) => (a, Some(b)),
        None => {
            let (d0, _) = dijkstra(&[0]);
            let a = far(&d0);
            let (d1, _) = dijkstra(&[a]);
            // Callers split until charts are good enough, so both halves must be non-empty. The
            // second seed is another face, even where distances tie at zero; when `a` reaches
            // no other face the set is disconnected and `a`'s part stays, alone. The polish
            // below keeps both: smoothing never moves a chart's last face, straightening never
            // moves a chart's deepest band faces.
            let b = Some(far(&d1)).filter(|&b| b != a).or_else(|| {
                (0..faces.len() as u32).find(|&i| i != a && d1[i as usize].is_finite())
            });
            (a, b)
        }
    };
    let (_, owner) = match b {
        Some(b) => dijkstra(&[a, b]),
        None => dijkstra(&[a]),
    };
    let own = charts.face_chart[faces[0] as usize];
    let new_id = charts.count;
    charts.count += 1;
    for (i, &f) in faces.iter().enumerate() {
        // Faces unreachable from either seed (a disconnected chart) also move, so the split
        // always separates.
        if owner[i] != 0 {
            charts.face_chart[f as usize] = new_id;
        }
    }
    // The Voronoi border zig-zags across triangle rows; straighten it.
    smooth_borders(geom, twin, &mut charts.face_chart, -1.0, faces);
    border::straighten_borders(
        geom,
        twin,
        &mut charts.face_chart,
        -1.0,
        faces,
        Some((own.min(new_id), own.max(new_id))),
    );
    new_id
}

/// Half-edges of seam edges between charts (one per undirected edge, the smaller id).
pub fn chart_borders(twin: &[u32], charts: &Charts) -> Vec<u32> {
    (0..twin.len() as u32)
        .filter(|&h| {
            let t = twin[h as usize];
            t != NONE
                && h < t
                && charts.face_chart[(h / 3) as usize] != charts.face_chart[(t / 3) as usize]
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stalled_growth_sweeps_for_seeds_a_bounded_number_of_times() {
        // So low a cost limit that no seed takes a neighbour: every face becomes a chart of
        // its own, and each round of seeding had added one face per sweep of the rest.
        let cfg = SegmentConfig {
            max_cost: 1e-9,
            ..Default::default()
        };
        let (geom, twin) = border::tests::grid(40, &cfg);
        let nf = geom.area.len();
        // Round-by-round seeding would sweep about nf / 2 faces per face here.
        assert!(4 * SWEEP_BUDGET < nf, "a grid too small to tell");
        let mut g = Grower::new(&geom, &twin, &cfg);
        let swept = g.grow_all(&[]);
        assert!(g.face_chart.iter().all(|&c| c != NONE));
        assert_eq!(g.charts.len(), nf, "no chart grew past its seed");
        assert!(
            swept <= (SWEEP_BUDGET + 1) * nf,
            "{swept} faces swept for seeds, {nf} faces"
        );
    }

    #[test]
    fn growth_that_pays_seeds_each_region_at_its_deepest_face() {
        // Default costs on a flat grid: one chart grows over everything from one seed, the
        // deepest face of the whole grid, and the sweeps stay far below the budget.
        let cfg = SegmentConfig::default();
        let (geom, twin) = border::tests::grid(20, &cfg);
        let nf = geom.area.len();
        let mut g = Grower::new(&geom, &twin, &cfg);
        let swept = g.grow_all(&[]);
        assert!(swept <= 2 * nf, "{swept}");
        let seed = g.charts[0].seed;
        let first = deepest_unassigned(&vec![NONE; nf], &twin);
        assert_eq!(first, vec![seed]);
    }
}
