//! Border straightening: each border between two charts is replaced by the shortest border
//! within a band of faces around it, found as a minimum cut.
//!
//! Region growing leaves borders that zig-zag along mesh edges, teeth a triangle or two deep.
//! Flattened, every tooth is a notch in the chart's outline that the packer cannot fill, and
//! two toothed outlines cannot come closer than their teeth allow; the teeth also lengthen the
//! seams. Removing single-face teeth ([`super::smooth_borders`]) is not enough on fine meshes,
//! where a tooth is a staircase of several faces. Here the faces within [`BAND_RINGS`] rings
//! of the border may change sides, the faces at the band's edge keep theirs, and the labelling
//! with the shortest border in between is a minimum s–t cut of the band's dual graph (edge
//! capacity: the mesh edge's length, discounted across creases by [`crease_discount`]). It is
//! taken only when it is shorter and keeps both charts connected.

use std::collections::VecDeque;

use super::FaceGeom;
use crate::geom::dot;
use crate::mesh::topology::NONE;

/// Rings of faces on each side of a border that may change chart: deep enough for the
/// staircase teeth of region growing, shallow enough that a chart's shape barely moves.
pub(crate) const BAND_RINGS: u32 = 3;

/// What cutting the edge between faces `f` and `g` costs per unit length: 1 where the surface
/// is flat, ((1 + cos θ)/2)³ across a dihedral angle θ (0.42 at 60°, 0.13 at 90°). Growth
/// put many borders on creases, where a seam is cheap for flattening; weighing length alone
/// would pull them off onto flat ground.
fn crease_discount(geom: &FaceGeom, f: u32, g: u32) -> f64 {
    let c = dot(geom.normal[f as usize], geom.normal[g as usize]);
    (0.5 + 0.5 * c).max(0.0).powi(3)
}

/// Straightens every border between two charts that touches a face of `scope` (pairs in
/// order of chart ids), or only the border of the pair `only`. A face may join the other
/// chart only if it lies within `cos_max` of that chart's mean normal (−1: any), is not
/// beside a third chart, and no constraint edge of it would change sides.
pub(crate) fn straighten_borders(
    geom: &FaceGeom,
    twin: &[u32],
    face_chart: &mut [u32],
    cos_max: f64,
    scope: &[u32],
    only: Option<(u32, u32)>,
) {
    let mut sums = super::ChartSums::new(geom, face_chart, scope);
    // Border faces per chart pair.
    let mut borders: crate::hash::FastMap<(u32, u32), Vec<u32>> = Default::default();
    for &f in scope {
        let a = face_chart[f as usize];
        for k in 0..3 {
            let t = twin[(f * 3 + k) as usize];
            if t == NONE {
                continue;
            }
            let b = face_chart[(t / 3) as usize];
            let key = (a.min(b), a.max(b));
            if a != b && only.is_none_or(|o| o == key) {
                borders.entry(key).or_default().push(f);
            }
        }
    }
    let mut pairs: Vec<((u32, u32), Vec<u32>)> = borders.into_iter().collect();
    pairs.sort_unstable_by_key(|p| p.0);
    let mut band = Band {
        local: Slots::new(face_chart.len()),
        ..Band::default()
    };
    let mut visits = Visits::new(face_chart.len());
    for ((a, b), mut seeds) in pairs {
        seeds.sort_unstable();
        seeds.dedup();
        let Some(next) = band.min_cut(geom, twin, face_chart, (a, b), &seeds, cos_max, &sums)
        else {
            continue;
        };
        let old: Vec<u32> = band.faces.iter().map(|&f| face_chart[f as usize]).collect();
        for (&f, &c) in band.faces.iter().zip(&next) {
            face_chart[f as usize] = c;
        }
        let moved_to = |c: u32| {
            next.iter()
                .zip(&old)
                .filter(|(n, o)| **n == c && **o != c)
                .count()
        };
        let (to_a, to_b) = (moved_to(a), moved_to(b));
        // Both charts of a border are the scope's (their border faces are in it); a scope
        // holds them whole (see `ChartSums`).
        let (Some(ca), Some(cb)) = (sums.count(a), sums.count(b)) else {
            continue;
        };
        let (na, nb) = (ca + to_a - to_b, cb + to_b - to_a);
        if !visits.stays_whole(twin, face_chart, &band, a, na)
            || !visits.stays_whole(twin, face_chart, &band, b, nb)
        {
            for (&f, &c) in band.faces.iter().zip(&old) {
                face_chart[f as usize] = c;
            }
            continue;
        }
        for ((&f, &n), &o) in band.faces.iter().zip(&next).zip(&old) {
            if n != o {
                sums.moved(geom, f as usize, o, n);
            }
        }
    }
}

/// Breadth-first searches over the faces of one chart, with the visited marks kept between
/// searches (a generation stamp per face), so a search costs the chart's size and no
/// allocation.
struct Visits {
    stamp: Vec<u32>,
    generation: u32,
    queue: Vec<u32>,
}

impl Visits {
    fn new(faces: usize) -> Visits {
        Visits {
            stamp: vec![0; faces],
            generation: 0,
            queue: Vec::new(),
        }
    }

    /// Whether chart `c` (of `n` faces) is still edge-connected after its band was
    /// relabelled. Its faces outside the band all reach the band's outermost ring, which never
    /// moves, so if the chart's faces within the band are connected among themselves the whole
    /// chart is: that search costs the band's size. Only when it fails (the band met the
    /// chart in two places) is the whole chart searched.
    fn stays_whole(
        &mut self,
        twin: &[u32],
        face_chart: &[u32],
        band: &Band,
        c: u32,
        n: usize,
    ) -> bool {
        let Some(&start) = band.faces.iter().find(|&&f| face_chart[f as usize] == c) else {
            return n == 0;
        };
        let inside = band
            .faces
            .iter()
            .filter(|&&f| face_chart[f as usize] == c)
            .count();
        self.reach(twin, face_chart, start, Some(&band.local)) == inside
            || self.reach(twin, face_chart, start, None) == n
    }

    /// How many faces of `start`'s chart a breadth-first search from it reaches, through
    /// faces of `within` only when given.
    fn reach(
        &mut self,
        twin: &[u32],
        face_chart: &[u32],
        start: u32,
        within: Option<&Slots>,
    ) -> usize {
        let c = face_chart[start as usize];
        self.generation += 1;
        let g = self.generation;
        self.queue.clear();
        self.queue.push(start);
        self.stamp[start as usize] = g;
        let mut head = 0;
        while head < self.queue.len() {
            let f = self.queue[head];
            head += 1;
            for k in 0..3 {
                let t = twin[(f * 3 + k) as usize];
                if t == NONE {
                    continue;
                }
                let h = t / 3;
                if face_chart[h as usize] == c
                    && self.stamp[h as usize] != g
                    && within.is_none_or(|w| w.get(h).is_some())
                {
                    self.stamp[h as usize] = g;
                    self.queue.push(h);
                }
            }
        }
        self.queue.len()
    }
}

/// The faces around one border and the flow network over them, reused between borders.
#[derive(Default)]
struct Band {
    faces: Vec<u32>,
    ring: Vec<u32>,
    local: Slots,
    flow: Flow,
}

/// Band-local index per surface face, valid for the current generation only: clearing costs
/// nothing, and a lookup is an array read instead of a hash.
#[derive(Default)]
struct Slots {
    slot: Vec<u32>,
    mark: Vec<u32>,
    generation: u32,
}

impl Slots {
    fn new(faces: usize) -> Slots {
        Slots {
            slot: vec![0; faces],
            mark: vec![0; faces],
            generation: 0,
        }
    }

    fn clear(&mut self) {
        self.generation += 1;
    }

    fn insert(&mut self, f: u32, i: u32) {
        self.slot[f as usize] = i;
        self.mark[f as usize] = self.generation;
    }

    fn get(&self, f: u32) -> Option<u32> {
        let f = f as usize;
        (self.mark.get(f) == Some(&self.generation) && self.generation > 0).then(|| self.slot[f])
    }
}

impl Band {
    /// The shortest relabelling of the band around the border of charts `a` and `b` (one
    /// chart per band face, in `self.faces` order), if it is shorter than the border now.
    #[allow(clippy::too_many_arguments)]
    fn min_cut(
        &mut self,
        geom: &FaceGeom,
        twin: &[u32],
        face_chart: &[u32],
        (a, b): (u32, u32),
        seeds: &[u32],
        cos_max: f64,
        sums: &super::ChartSums,
    ) -> Option<Vec<u32>> {
        let label = |f: u32| face_chart[f as usize];
        self.faces.clear();
        self.ring.clear();
        self.local.clear();
        // Breadth-first rings from the faces on the border, through both charts.
        for &f in seeds {
            let (c, other) = if label(f) == a { (a, b) } else { (b, a) };
            let on_border = (0..3).any(|k| {
                let t = twin[(f * 3 + k) as usize];
                t != NONE && label(t / 3) == other
            });
            if (label(f) == a || label(f) == b) && on_border && c != other {
                self.local.insert(f, self.faces.len() as u32);
                self.faces.push(f);
                self.ring.push(0);
            }
        }
        if self.faces.is_empty() {
            return None;
        }
        let mut head = 0;
        while head < self.faces.len() {
            let (f, r) = (self.faces[head], self.ring[head]);
            head += 1;
            if r == BAND_RINGS {
                continue;
            }
            for k in 0..3 {
                let t = twin[(f * 3 + k) as usize];
                if t == NONE {
                    continue;
                }
                let g = t / 3;
                if label(g) == label(f) && self.local.get(g).is_none() {
                    self.local.insert(g, self.faces.len() as u32);
                    self.faces.push(g);
                    self.ring.push(r + 1);
                }
            }
        }
        let deepest = |c: u32| {
            self.faces
                .iter()
                .zip(&self.ring)
                .filter(|(f, _)| label(**f) == c)
                .map(|(_, &r)| r)
                .max()
        };
        let (deep_a, deep_b) = (deepest(a)?, deepest(b)?);
        let n = self.faces.len();
        let (src, sink) = (n, n + 1);
        self.flow.reset(n + 2);
        let mut border = 0.0;
        let mut scale = 0.0f64;
        for (i, &f) in self.faces.iter().enumerate() {
            let c = label(f);
            let other = if c == a { b } else { a };
            let fits_other = cos_max <= -1.0
                || sums.in_cone(other, geom.normal[f as usize], cos_max) == Some(true);
            let mut tied = self.ring[i] == if c == a { deep_a } else { deep_b } || !fits_other;
            for k in 0..3 {
                let h = (f * 3 + k) as usize;
                let t = twin[h];
                if t == NONE {
                    continue;
                }
                let g = t / 3;
                let lg = label(g);
                if lg != a && lg != b {
                    tied = true;
                    continue;
                }
                if geom.constraint[h] || geom.constraint[t as usize] {
                    tied = true;
                }
                let len = geom.edge_len[h] * crease_discount(geom, f, g);
                scale = scale.max(len);
                if let Some(j) = self.local.get(g)
                    && (j as usize) > i
                {
                    self.flow.add(i, j as usize, len);
                    if lg != c {
                        border += len;
                    }
                }
            }
            if tied {
                if c == a {
                    self.flow.add(src, i, f64::INFINITY);
                } else {
                    self.flow.add(i, sink, f64::INFINITY);
                }
            }
        }
        let cut = self.flow.max_flow(src, sink);
        // Only a strictly shorter border is worth the change (NaN-free: capacities are
        // finite lengths, and an infinite flow means the ties meet, so nothing can move).
        if cut >= border - 1e-9 * scale {
            return None;
        }
        let side = self.flow.source_side(src);
        Some((0..n).map(|i| if side[i] { a } else { b }).collect())
    }
}

/// A small max-flow network (Dinic), capacities in both directions per edge.
#[derive(Default)]
struct Flow {
    head: Vec<usize>,
    next: Vec<usize>,
    to: Vec<usize>,
    cap: Vec<f64>,
    level: Vec<i32>,
    iter: Vec<usize>,
}

const END: usize = usize::MAX;

impl Flow {
    fn reset(&mut self, nodes: usize) {
        self.head.clear();
        self.head.resize(nodes, END);
        self.next.clear();
        self.to.clear();
        self.cap.clear();
    }

    /// An edge u → v of capacity `c` (and v → u of capacity `c` too unless it is a terminal
    /// tie, which only needs one way).
    fn add(&mut self, u: usize, v: usize, c: f64) {
        let back = if c.is_finite() { c } else { 0.0 };
        for (x, y, k) in [(u, v, c), (v, u, back)] {
            self.to.push(y);
            self.cap.push(k);
            self.next.push(self.head[x]);
            self.head[x] = self.to.len() - 1;
        }
    }

    fn bfs(&mut self, s: usize, t: usize) -> bool {
        self.level.clear();
        self.level.resize(self.head.len(), -1);
        self.level[s] = 0;
        let mut q = VecDeque::from([s]);
        while let Some(u) = q.pop_front() {
            let mut e = self.head[u];
            while e != END {
                let v = self.to[e];
                if self.cap[e] > 0.0 && self.level[v] < 0 {
                    self.level[v] = self.level[u] + 1;
                    q.push_back(v);
                }
                e = self.next[e];
            }
        }
        self.level[t] >= 0
    }

    /// One augmenting path along the level graph, found depth-first without recursion (a
    /// band can be thousands of faces long), pushed; returns the flow it carried (0: none
    /// left in this phase). `iter` holds each node's next untried edge.
    fn augment(&mut self, s: usize, t: usize) -> f64 {
        let mut path: Vec<usize> = Vec::new();
        let mut u = s;
        loop {
            if u == t {
                let d = path
                    .iter()
                    .map(|&e| self.cap[e])
                    .fold(f64::INFINITY, f64::min);
                for &e in &path {
                    self.cap[e] -= d;
                    self.cap[e ^ 1] += d;
                }
                return d;
            }
            let mut next = None;
            while self.iter[u] != END {
                let e = self.iter[u];
                let v = self.to[e];
                if self.cap[e] > 0.0 && self.level[v] == self.level[u] + 1 {
                    next = Some(e);
                    break;
                }
                self.iter[u] = self.next[e];
            }
            match next {
                Some(e) => {
                    path.push(e);
                    u = self.to[e];
                }
                // A dead end: back up and never try the edge that led here again.
                None => {
                    let Some(e) = path.pop() else {
                        return 0.0;
                    };
                    u = self.to[e ^ 1];
                    self.iter[u] = self.next[e];
                }
            }
        }
    }

    /// The maximum flow from `s` to `t` (infinite when an infinite path joins them).
    fn max_flow(&mut self, s: usize, t: usize) -> f64 {
        let mut total = 0.0;
        while self.bfs(s, t) {
            self.iter.clear();
            self.iter.extend_from_slice(&self.head);
            loop {
                let d = self.augment(s, t);
                if d <= 0.0 {
                    break;
                }
                if !d.is_finite() {
                    return f64::INFINITY;
                }
                total += d;
            }
        }
        total
    }

    /// Nodes reachable from `s` in the residual network: the source side of a minimum cut.
    fn source_side(&self, s: usize) -> Vec<bool> {
        let mut seen = vec![false; self.head.len()];
        seen[s] = true;
        let mut q = VecDeque::from([s]);
        while let Some(u) = q.pop_front() {
            let mut e = self.head[u];
            while e != END {
                let v = self.to[e];
                if self.cap[e] > 0.0 && !seen[v] {
                    seen[v] = true;
                    q.push_back(v);
                }
                e = self.next[e];
            }
        }
        seen
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use crate::mesh::Mesh;
    use crate::mesh::clean::{CleanConfig, clean};
    use crate::mesh::topology::Topology;
    use crate::segment::SegmentConfig;

    /// A flat n×n grid of unit squares (two triangles each, face 2k and 2k+1 in square k), its
    /// face geometry and twins.
    pub(crate) fn grid(n: u32, cfg: &SegmentConfig) -> (FaceGeom, Vec<u32>) {
        let (pos, faces, _) =
            crate::param::tests::grid_surface(n, |u, v| [u * n as f64, v * n as f64, 0.0]);
        let mesh = Mesh::from_triangles(pos, faces, "grid");
        let (surface, _) = clean(&mesh, &CleanConfig::default()).unwrap();
        let topo = Topology::build(&surface.faces, surface.positions.len()).unwrap();
        (FaceGeom::new(&mesh, &surface, &topo, cfg), topo.twin)
    }

    /// Total length of the edges between differently labelled faces.
    fn border_length(geom: &FaceGeom, twin: &[u32], face_chart: &[u32]) -> f64 {
        (0..twin.len())
            .filter(|&h| {
                let t = twin[h];
                t != NONE && h < t as usize && face_chart[h / 3] != face_chart[t as usize / 3]
            })
            .map(|h| geom.edge_len[h])
            .sum()
    }

    #[test]
    fn a_split_leaves_both_halves_non_empty_even_when_the_set_is_disconnected() {
        let n = 4;
        let (geom, twin) = grid(n, &SegmentConfig::default());
        let all = geom.area.len() as u32;
        // Two faces in opposite corners: no path joins them within the set.
        for set in [vec![0, all - 1], vec![0, 1, all - 1]] {
            let mut charts = crate::segment::Charts {
                face_chart: vec![0; all as usize],
                count: 1,
            };
            let new = crate::segment::split_faces(&geom, &twin, &mut charts, &set);
            let moved = set
                .iter()
                .filter(|&&f| charts.face_chart[f as usize] == new)
                .count();
            assert!(0 < moved && moved < set.len(), "{set:?}: {moved} moved");
        }
    }

    #[test]
    fn a_staircase_border_becomes_straight() {
        let n = 12;
        let (geom, twin) = grid(n, &SegmentConfig::default());
        // Left chart 0, right chart 1, the border zig-zagging a square either side of x = 6.
        let mut face_chart: Vec<u32> = (0..geom.area.len())
            .map(|f| {
                let (i, j) = ((f / 2) as u32 % n, (f / 2) as u32 / n);
                let x = if j % 4 < 2 { 5 } else { 7 };
                u32::from(i >= x)
            })
            .collect();
        let before = border_length(&geom, &twin, &face_chart);
        let all: Vec<u32> = (0..face_chart.len() as u32).collect();
        straighten_borders(&geom, &twin, &mut face_chart, -1.0, &all, None);
        let after = border_length(&geom, &twin, &face_chart);
        // The shortest border between the two sides is one straight column line: 12 units.
        assert!((before - 22.0).abs() < 1e-9, "{before}");
        assert!((after - n as f64).abs() < 1e-9, "{before} -> {after}");
        // Both charts keep about half the faces and stay whole.
        let left = face_chart.iter().filter(|&&c| c == 0).count();
        assert!((100..=188).contains(&left), "{left}");
        let mut visits = Visits::new(face_chart.len());
        let first = |c: u32| face_chart.iter().position(|&x| x == c).unwrap() as u32;
        assert_eq!(visits.reach(&twin, &face_chart, first(0), None), left);
        assert_eq!(
            visits.reach(&twin, &face_chart, first(1), None),
            face_chart.len() - left
        );
    }

    #[test]
    fn third_charts_and_constraints_stay_put() {
        let n = 12;
        let (mut geom, twin) = grid(n, &SegmentConfig::default());
        let square = |f: usize| ((f / 2) as u32 % n, (f / 2) as u32 / n);
        // Three charts: a zig-zag left/right border, and a third chart (2) in the bottom rows.
        let mut face_chart: Vec<u32> = (0..geom.area.len())
            .map(|f| {
                let (i, j) = square(f);
                let x = if j % 4 < 2 { 4 } else { 8 };
                if j < 2 { 2 } else { u32::from(i >= x) }
            })
            .collect();
        // Every edge of the column line x = 8 is a constraint (a hard edge there).
        for (h, &t) in twin.iter().enumerate() {
            if t != NONE {
                let (a, b) = (square(h / 3), square(t as usize / 3));
                if a.0.min(b.0) == 7 && a.0.max(b.0) == 8 {
                    geom.constraint[h] = true;
                }
            }
        }
        let before = face_chart.clone();
        let all: Vec<u32> = (0..face_chart.len() as u32).collect();
        straighten_borders(&geom, &twin, &mut face_chart, -1.0, &all, None);
        assert_ne!(
            before, face_chart,
            "the left/right border should have moved"
        );
        for f in 0..face_chart.len() {
            // The third chart is untouched, and no face beside a constraint edge moved.
            assert_eq!(before[f] == 2, face_chart[f] == 2, "face {f}");
            let beside = (0..3).any(|k| geom.constraint[f * 3 + k]);
            if beside {
                assert_eq!(
                    before[f], face_chart[f],
                    "face {f} beside a hard edge moved"
                );
            }
        }
    }
}
