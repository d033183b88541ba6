//! Half-edge adjacency of a manifold triangle surface: twins, components, boundary loops,
//! Euler characteristic and genus.
//!
//! Half-edges are implicit: half-edge `3f + i` runs from `faces[f][i]` to `faces[f][(i+1)%3]`,
//! so only the twin table is stored (spade's "directed edges 2k, 2k+1" trick, adapted to
//! triangles). The builder refuses non-manifold input; [`super::clean`] guarantees it never
//! sees any.

use serde::Serialize;

/// Marks a half-edge without a twin: it lies on a boundary.
pub const NONE: u32 = u32::MAX;

/// The half-edge after `h` in its face (same face, next corner).
#[inline]
pub fn next(h: u32) -> u32 {
    if h % 3 == 2 { h - 2 } else { h + 1 }
}

/// The half-edge before `h` in its face.
#[inline]
pub fn prev(h: u32) -> u32 {
    if h.is_multiple_of(3) { h + 2 } else { h - 1 }
}

/// Start and end vertex of half-edge `h`.
#[inline]
pub fn endpoints(faces: &[[u32; 3]], h: u32) -> (u32, u32) {
    let f = faces[(h / 3) as usize];
    let i = (h % 3) as usize;
    (f[i], f[(i + 1) % 3])
}

/// Adjacency and per-component topology of a manifold, consistently oriented triangle surface.
#[derive(Debug, Clone)]
pub struct Topology {
    /// Twin half-edge per half-edge, or [`NONE`] on the boundary.
    pub twin: Vec<u32>,
    /// Component id per face; components are numbered by their first face.
    pub face_component: Vec<u32>,
    /// Boundary loops as CSR: loop `k` is `loop_halfedges[loop_offsets[k]..loop_offsets[k+1]]`,
    /// each half-edge followed by the next one along the boundary.
    pub loop_offsets: Vec<u32>,
    /// Boundary half-edges, loop by loop.
    pub loop_halfedges: Vec<u32>,
    /// Per-component counts.
    pub components: Vec<Component>,
}

/// Counts for one connected component.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Component {
    /// Triangles.
    pub faces: usize,
    /// Vertices used by those triangles.
    pub vertices: usize,
    /// Undirected edges.
    pub edges: usize,
    /// Boundary loops (holes and open borders).
    pub boundary_loops: usize,
    /// Boundary edges over all loops.
    pub boundary_edges: usize,
    /// V − E + F.
    pub euler: i64,
    /// Genus from χ = 2 − 2g − b (the surface is orientable by construction).
    pub genus: i64,
}

impl Component {
    /// A closed component has no boundary: it encloses a volume.
    pub fn is_closed(&self) -> bool {
        self.boundary_loops == 0
    }
    /// A topological disk, what every chart must be: one boundary loop, χ = 1.
    pub fn is_disk(&self) -> bool {
        self.boundary_loops == 1 && self.euler == 1
    }
}

/// Why a face set is not a manifold surface.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum TopologyError {
    /// A face refers to a vertex past the vertex count.
    #[error("face {face} refers to vertex {vertex} of {count}")]
    VertexOutOfRange {
        /// The face.
        face: usize,
        /// The vertex it names.
        vertex: u32,
        /// How many vertices there are.
        count: usize,
    },
    /// A face uses one vertex twice.
    #[error("face {face} uses vertex {vertex} twice")]
    DegenerateFace {
        /// The face.
        face: usize,
        /// The repeated vertex.
        vertex: u32,
    },
    /// Two faces traverse an edge in the same direction, or more than two faces share it.
    #[error("edge {a}-{b} is non-manifold")]
    NonManifoldEdge {
        /// One end.
        a: u32,
        /// The other end.
        b: u32,
    },
    /// A vertex whose faces form more than one fan.
    #[error("vertex {vertex} is non-manifold ({fans} fans)")]
    NonManifoldVertex {
        /// The vertex.
        vertex: u32,
        /// How many separate fans meet there.
        fans: usize,
    },
}

/// Disjoint sets with path halving and union by index (smaller root wins), so the result does
/// not depend on the order of unions — determinism over speed tricks.
#[derive(Debug, Clone)]
pub(crate) struct DisjointSets {
    parent: Vec<u32>,
}

impl DisjointSets {
    pub(crate) fn new(n: usize) -> Self {
        DisjointSets {
            parent: (0..n as u32).collect(),
        }
    }
    pub(crate) fn find(&mut self, mut x: u32) -> u32 {
        while self.parent[x as usize] != x {
            let p = self.parent[x as usize];
            self.parent[x as usize] = self.parent[p as usize];
            x = p;
        }
        x
    }
    pub(crate) fn union(&mut self, a: u32, b: u32) {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra != rb {
            let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
            self.parent[hi as usize] = lo;
        }
    }
}

/// Groups half-edges by the fan of their start vertex: two half-edges leaving the same vertex
/// share a class iff one can rotate from one to the other across twinned edges. Returns the
/// class root (a half-edge id) per half-edge. A manifold vertex has exactly one class.
pub(crate) fn fan_classes(twin: &[u32]) -> DisjointSets {
    let mut ds = DisjointSets::new(twin.len());
    for (h, &t) in twin.iter().enumerate() {
        if t != NONE {
            // `h` leaves v; `t` arrives at v, so the half-edge after `t` also leaves v.
            ds.union(h as u32, next(t));
        }
    }
    ds
}

/// Undirected edge key: both endpoints in one `u64`, smaller first.
#[inline]
pub(crate) fn edge_key(a: u32, b: u32) -> u64 {
    let (lo, hi) = if a < b { (a, b) } else { (b, a) };
    (lo as u64) << 32 | hi as u64
}

/// Every half-edge with its undirected edge key, sorted by key and then by half-edge id, so
/// each run of equal keys lists one edge's half-edges in face order. Sorting beats hashing
/// here: one pass, no per-edge allocation, and the order is deterministic by construction.
/// The sort is a counting sort on the key's smaller vertex (stable, so half-edge ids stay
/// ascending) and then a sort of each vertex's few edges by the larger one, cheaper than one
/// comparison sort of the whole table, which cleanup, topology and every chart's cut build.
pub(crate) fn edge_runs(faces: &[[u32; 3]]) -> Vec<(u64, u32)> {
    let (start, mut out) = by_smaller_vertex(faces, |h, a, b| Some((edge_key(a, b), h)));
    for w in start.windows(2) {
        out[w[0] as usize..w[1] as usize].sort_unstable();
    }
    out
}

/// `item(h, a, b)` for every half-edge `h` (from `a` to `b`) where it is `Some`, grouped by
/// the edge's smaller vertex in a counting sort (stable: ascending `h` within a group), with
/// the groups' bounds: group `v` is `items[start[v]..start[v + 1]]`.
fn by_smaller_vertex<T: Copy + Default>(
    faces: &[[u32; 3]],
    item: impl Fn(u32, u32, u32) -> Option<T>,
) -> (Vec<u32>, Vec<T>) {
    let vertices = faces
        .iter()
        .flatten()
        .map(|&v| v as usize + 1)
        .max()
        .unwrap_or(0);
    let mut start = vec![0u32; vertices + 1];
    for h in 0..faces.len() as u32 * 3 {
        let (a, b) = endpoints(faces, h);
        if item(h, a, b).is_some() {
            start[a.min(b) as usize + 1] += 1;
        }
    }
    for v in 0..vertices {
        start[v + 1] += start[v];
    }
    let mut fill = start.clone();
    let mut items = vec![T::default(); start[vertices] as usize];
    for h in 0..faces.len() as u32 * 3 {
        let (a, b) = endpoints(faces, h);
        if let Some(it) = item(h, a, b) {
            let slot = &mut fill[a.min(b) as usize];
            items[*slot as usize] = it;
            *slot += 1;
        }
    }
    (start, items)
}

/// Splits the sorted output of [`edge_runs`] into runs of one edge each.
pub(crate) fn runs(sorted: &[(u64, u32)]) -> impl Iterator<Item = &[(u64, u32)]> {
    sorted.chunk_by(|a, b| a.0 == b.0)
}

/// Twin table from vertex indices, or the first non-manifold edge.
pub fn twins(faces: &[[u32; 3]]) -> Result<Vec<u32>, TopologyError> {
    let mut twin = vec![NONE; faces.len() * 3];
    for run in runs(&edge_runs(faces)) {
        match run {
            [_] => {}
            [(_, h0), (_, h1)] if endpoints(faces, *h0).0 != endpoints(faces, *h1).0 => {
                twin[*h0 as usize] = *h1;
                twin[*h1 as usize] = *h0;
            }
            _ => {
                let (a, b) = endpoints(faces, run[0].1);
                return Err(TopologyError::NonManifoldEdge { a, b });
            }
        }
    }
    Ok(twin)
}

/// Boundary loops of the half-edges `twin` describes (boundary ones have no twin), as CSR:
/// loop `k` is `halfedges[offsets[k]..offsets[k + 1]]`, each starting at its lowest
/// half-edge, loops in the order of those. From a boundary half-edge a→b, the next is found by
/// rotating around b, so a vertex where the boundary passes twice (two fans) keeps each pass
/// in its own loop.
pub fn boundary_loops(twin: &[u32]) -> (Vec<u32>, Vec<u32>) {
    let mut on_loop = vec![false; twin.len()];
    let mut offsets = vec![0u32];
    let mut halfedges = Vec::new();
    for start in 0..twin.len() as u32 {
        if twin[start as usize] != NONE || on_loop[start as usize] {
            continue;
        }
        let mut h = start;
        loop {
            on_loop[h as usize] = true;
            halfedges.push(h);
            let mut x = next(h);
            while twin[x as usize] != NONE {
                x = next(twin[x as usize]);
            }
            h = x;
            if h == start {
                break;
            }
        }
        offsets.push(halfedges.len() as u32);
    }
    (offsets, halfedges)
}

impl Topology {
    /// Builds adjacency for `faces` over `vertex_count` vertices, rejecting non-manifold input.
    pub fn build(faces: &[[u32; 3]], vertex_count: usize) -> Result<Topology, TopologyError> {
        for (f, t) in faces.iter().enumerate() {
            if let Some(&v) = t.iter().find(|&&v| v as usize >= vertex_count) {
                return Err(TopologyError::VertexOutOfRange {
                    face: f,
                    vertex: v,
                    count: vertex_count,
                });
            }
            if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
                let vertex = if t[0] == t[1] || t[0] == t[2] {
                    t[0]
                } else {
                    t[1]
                };
                return Err(TopologyError::DegenerateFace { face: f, vertex });
            }
        }
        let twin = twins(faces)?;

        // Every vertex must be one fan.
        let mut fans = fan_classes(&twin);
        let mut root_of_vertex = vec![NONE; vertex_count];
        for h in 0..twin.len() as u32 {
            let v = endpoints(faces, h).0;
            let r = fans.find(h);
            match root_of_vertex[v as usize] {
                NONE => root_of_vertex[v as usize] = r,
                r0 if r0 != r => {
                    let mut roots: Vec<u32> = (0..twin.len() as u32)
                        .filter(|&x| endpoints(faces, x).0 == v)
                        .map(|x| fans.find(x))
                        .collect();
                    roots.sort_unstable();
                    roots.dedup();
                    return Err(TopologyError::NonManifoldVertex {
                        vertex: v,
                        fans: roots.len(),
                    });
                }
                _ => {}
            }
        }

        // Components over face adjacency.
        let mut ds = DisjointSets::new(faces.len());
        for (h, &t) in twin.iter().enumerate() {
            if t != NONE {
                ds.union(h as u32 / 3, t / 3);
            }
        }
        let mut comp_of_root = vec![NONE; faces.len()];
        let mut face_component = vec![0u32; faces.len()];
        let mut ncomp = 0u32;
        for (f, comp) in face_component.iter_mut().enumerate() {
            let r = ds.find(f as u32) as usize;
            if comp_of_root[r] == NONE {
                comp_of_root[r] = ncomp;
                ncomp += 1;
            }
            *comp = comp_of_root[r];
        }

        let (loop_offsets, loop_halfedges) = boundary_loops(&twin);
        let loop_component: Vec<u32> = loop_offsets[..loop_offsets.len() - 1]
            .iter()
            .map(|&o| face_component[(loop_halfedges[o as usize] / 3) as usize])
            .collect();

        let mut components = vec![
            Component {
                faces: 0,
                vertices: 0,
                edges: 0,
                boundary_loops: 0,
                boundary_edges: 0,
                euler: 0,
                genus: 0,
            };
            ncomp as usize
        ];
        let mut vertex_seen = vec![false; vertex_count];
        for (f, t) in faces.iter().enumerate() {
            let c = &mut components[face_component[f] as usize];
            c.faces += 1;
            for &v in t {
                if !std::mem::replace(&mut vertex_seen[v as usize], true) {
                    c.vertices += 1;
                }
            }
            for i in 0..3 {
                if twin[f * 3 + i] == NONE {
                    c.boundary_edges += 1;
                }
            }
        }
        for &c in &loop_component {
            components[c as usize].boundary_loops += 1;
        }
        for c in &mut components {
            c.edges = (c.faces * 3 + c.boundary_edges) / 2;
            c.euler = c.vertices as i64 - c.edges as i64 + c.faces as i64;
            c.genus = (2 - c.euler - c.boundary_loops as i64) / 2;
        }
        Ok(Topology {
            twin,
            face_component,
            loop_offsets,
            loop_halfedges,
            components,
        })
    }

    /// The half-edges of boundary loop `k`, in order.
    pub fn boundary_loop(&self, k: usize) -> &[u32] {
        &self.loop_halfedges[self.loop_offsets[k] as usize..self.loop_offsets[k + 1] as usize]
    }

    /// Number of boundary loops over all components.
    pub fn boundary_loop_count(&self) -> usize {
        self.loop_offsets.len() - 1
    }
}

/// V − E + F of a face list taken by its indices alone, with no manifold requirement: what a
/// file's connectivity says before cleanup. Vertices are those referenced by a face.
pub fn raw_euler(faces: &[[u32; 3]]) -> (usize, usize, i64) {
    // Distinct edges: each (not collapsed) edge's larger vertex, grouped by its smaller one;
    // the groups span every vertex id up to the largest a face uses.
    let (start, mut his) = by_smaller_vertex(faces, |_, a, b| (a != b).then_some(a.max(b)));
    let mut used = vec![false; start.len() - 1];
    faces
        .iter()
        .flatten()
        .for_each(|&v| used[v as usize] = true);
    let verts = used.iter().filter(|&&u| u).count();
    let mut edges = 0;
    for w in start.windows(2) {
        let group = &mut his[w[0] as usize..w[1] as usize];
        group.sort_unstable();
        edges += group.chunk_by(|a, b| a == b).count();
    }
    let euler = verts as i64 - edges as i64 + faces.len() as i64;
    (verts, edges, euler)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn raw_euler_counts_distinct_vertices_and_edges() {
        // Two triangles sharing an edge, one repeated, one collapsed, an unused vertex id.
        let faces = [[0, 1, 2], [2, 1, 3], [0, 1, 2], [3, 3, 5]];
        // Vertices 0, 1, 2, 3, 5; edges 01 12 20 13 32 35.
        assert_eq!(raw_euler(&faces), (5, 6, 5 - 6 + 4));
        assert_eq!(raw_euler(&[]), (0, 0, 0));
    }

    #[test]
    fn edge_runs_sort_by_key_then_half_edge() {
        // Random triangles over few vertices: shared, repeated and non-manifold edges, unused
        // vertex ids, a high-valence vertex.
        let mut r = crate::pack::tests::rng(0x9e37_79b9_7f4a_7c15);
        let mut rnd = |n: u32| (r() * n as f64) as u32;
        for n in [3u32, 7, 40, 500] {
            let faces: Vec<[u32; 3]> = (0..300)
                .map(|_| [rnd(n), rnd(n), rnd(n) + if rnd(4) == 0 { 3 * n } else { 0 }])
                .collect();
            let mut want: Vec<(u64, u32)> = (0..faces.len() as u32 * 3)
                .map(|h| {
                    let (a, b) = endpoints(&faces, h);
                    (edge_key(a, b), h)
                })
                .collect();
            want.sort();
            assert_eq!(edge_runs(&faces), want, "{n} vertices");
        }
        assert!(edge_runs(&[]).is_empty());
    }

    #[test]
    fn tetrahedron_is_a_closed_sphere() {
        let faces = [[0, 2, 1], [0, 1, 3], [1, 2, 3], [2, 0, 3]];
        let t = Topology::build(&faces, 4).unwrap();
        assert_eq!(t.components.len(), 1);
        let c = &t.components[0];
        assert_eq!(
            (c.vertices, c.edges, c.faces, c.euler, c.genus),
            (4, 6, 4, 2, 0)
        );
        assert!(c.is_closed());
    }

    #[test]
    fn square_is_a_disk_with_one_loop_in_order() {
        let faces = [[0, 1, 2], [0, 2, 3]];
        let t = Topology::build(&faces, 4).unwrap();
        assert!(t.components[0].is_disk());
        let lp = t.boundary_loop(0);
        assert_eq!(lp.len(), 4);
        for w in 0..4 {
            let (_, b) = endpoints(&faces, lp[w]);
            let (a, _) = endpoints(&faces, lp[(w + 1) % 4]);
            assert_eq!(a, b, "loop is not contiguous");
        }
    }

    #[test]
    fn bowtie_vertex_is_rejected() {
        // Two triangles touching only at vertex 0.
        let faces = [[0, 1, 2], [0, 3, 4]];
        assert!(matches!(
            Topology::build(&faces, 5),
            Err(TopologyError::NonManifoldVertex { vertex: 0, fans: 2 })
        ));
    }

    #[test]
    fn same_direction_edge_is_rejected() {
        let faces = [[0, 1, 2], [0, 1, 3]];
        assert!(matches!(
            Topology::build(&faces, 4),
            Err(TopologyError::NonManifoldEdge { .. })
        ));
    }
}
