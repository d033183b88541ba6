//! Halving a flattened chart along a line in its UV plane, keeping every UV: the pieces of a
//! valid map are valid maps (no triangle moves, so none flips, and the pieces of an injective
//! map cannot cross), so a chart can be cut for the packer's sake without being flattened
//! again, and without its distortion changing at all.

use super::Flattened;
use crate::cut::ChartMesh;
use crate::mesh::topology::NONE;
use crate::validate;

/// Area of the convex hull `h` (counter-clockwise).
fn hull_area(h: &[[f64; 2]]) -> f64 {
    let n = h.len();
    if n < 3 {
        return 0.0;
    }
    (0..n)
        .map(|i| {
            let (p, q) = (h[i], h[(i + 1) % n]);
            p[0] * q[1] - p[1] * q[0]
        })
        .sum::<f64>()
        .abs()
        * 0.5
}

/// The sub-chart of `mesh` over the local faces `keep`: its mesh and UVs, or `None` when the
/// faces are not one disk (one edge-connected piece with one boundary loop, χ = 1).
fn piece(mesh: &ChartMesh, uv: &[[f64; 2]], keep: &[usize]) -> Option<(ChartMesh, Vec<[f64; 2]>)> {
    let mut id = vec![NONE; mesh.vertex_surface.len()];
    let (mut vertex_surface, mut new_uv) = (Vec::new(), Vec::new());
    let mut faces = Vec::with_capacity(keep.len());
    for &f in keep {
        let nf = mesh.faces[f].map(|v| {
            if id[v as usize] == NONE {
                id[v as usize] = vertex_surface.len() as u32;
                vertex_surface.push(mesh.vertex_surface[v as usize]);
                new_uv.push(uv[v as usize]);
            }
            id[v as usize]
        });
        faces.push(nf);
    }
    let nv = vertex_surface.len();
    // Directed edges; an edge whose reverse is absent is on the boundary.
    let mut edges: Vec<(u32, u32, u32)> = Vec::with_capacity(faces.len() * 3);
    for (fi, f) in faces.iter().enumerate() {
        for k in 0..3 {
            edges.push((f[k], f[(k + 1) % 3], fi as u32));
        }
    }
    edges.sort_unstable();
    let mut next = vec![NONE; nv];
    let mut boundary_edges = 0usize;
    let mut parent: Vec<u32> = (0..faces.len() as u32).collect();
    fn find(p: &mut [u32], mut x: u32) -> u32 {
        while p[x as usize] != x {
            p[x as usize] = p[p[x as usize] as usize];
            x = p[x as usize];
        }
        x
    }
    for &(a, b, f) in &edges {
        match edges.binary_search_by(|e| (e.0, e.1).cmp(&(b, a))) {
            Ok(i) => {
                let (x, y) = (find(&mut parent, f), find(&mut parent, edges[i].2));
                if x != y {
                    parent[x.max(y) as usize] = x.min(y);
                }
            }
            Err(_) => {
                if next[a as usize] != NONE {
                    return None; // two boundary edges leave one vertex: a pinch.
                }
                next[a as usize] = b;
                boundary_edges += 1;
            }
        }
    }
    if (0..faces.len() as u32).any(|f| find(&mut parent, f) != 0) {
        return None;
    }
    let start = next.iter().position(|&n| n != NONE)? as u32;
    let mut boundary = vec![start];
    let mut v = next[start as usize];
    while v != start {
        if v == NONE || boundary.len() > boundary_edges {
            return None;
        }
        boundary.push(v);
        v = next[v as usize];
    }
    let undirected = (edges.len() + boundary_edges) / 2;
    let euler = nv as i64 - undirected as i64 + faces.len() as i64;
    if boundary.len() != boundary_edges || euler != 1 {
        return None;
    }
    let face_surface = keep.iter().map(|&f| mesh.face_surface[f]).collect();
    Some((
        ChartMesh {
            faces,
            vertex_surface,
            face_surface,
            boundary,
        },
        new_uv,
    ))
}

/// The best straight cut of one chart for packing: across its minimum bounding rectangle's
/// long or short axis, at a few stations, the one leaving the least convex-hull area
/// together; returned as the local faces on one side and the hull area it saves.
pub fn best_cut(mesh: &ChartMesh, uv: &[[f64; 2]]) -> Option<(Vec<usize>, f64)> {
    let whole = hull_area(&crate::pack::hull(uv));
    let ang = crate::pack::min_rect_angle(uv);
    // Each piece's hull is that of the vertices its faces use (of those, the ones on its
    // boundary: see `piece_hull`): the vertices sorted once, each piece's filtered in order,
    // and a vertex is on the low side of a cut when its lowest face centroid is, on the high
    // side when its highest is.
    let mut rim = vec![false; uv.len()];
    mesh.boundary.iter().for_each(|&v| rim[v as usize] = true);
    let mut sorted: Vec<usize> = (0..uv.len()).collect();
    sorted.sort_by(|&a, &b| crate::pack::lexical(&uv[a], &uv[b]));
    let centroid: Vec<[f64; 2]> = mesh
        .faces
        .iter()
        .map(|f| {
            let [a, b, c] = f.map(|v| uv[v as usize]);
            [(a[0] + b[0] + c[0]) / 3.0, (a[1] + b[1] + c[1]) / 3.0]
        })
        .collect();
    let mut cuts: Vec<(f64, Vec<usize>)> = Vec::new();
    for axis in [ang, ang + std::f64::consts::FRAC_PI_2] {
        let (c, s) = (axis.cos(), axis.sin());
        let proj: Vec<f64> = centroid.iter().map(|p| p[0] * c - p[1] * s).collect();
        let (lo, hi) = proj
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &x| {
                (l.min(x), h.max(x))
            });
        let mut reach = vec![(f64::INFINITY, f64::NEG_INFINITY); uv.len()];
        for (f, &p) in mesh.faces.iter().zip(&proj) {
            for &v in f {
                let r = &mut reach[v as usize];
                *r = (r.0.min(p), r.1.max(p));
            }
        }
        // A piece's hull is its boundary's: the chart's boundary vertices on its side and the
        // vertices along the cut (with faces on both sides). Any other vertex has all its
        // faces on one side, around it in the plane (the map is injective): inside its piece.
        let piece_hull = |on: &dyn Fn((f64, f64)) -> bool, t: f64| {
            let pts = sorted
                .iter()
                .filter(|&&v| {
                    let r = reach[v];
                    on(r) && (rim[v] || (r.0 < t && r.1 >= t))
                })
                .map(|&v| uv[v]);
            hull_area(&crate::pack::hull_of_sorted(pts.collect()))
        };
        for station in 1..STATIONS {
            let t = lo + (hi - lo) * station as f64 / STATIONS as f64;
            let (side, rest): (Vec<usize>, Vec<usize>) =
                (0..proj.len()).partition(|&f| proj[f] < t);
            if side.is_empty() || rest.is_empty() {
                continue;
            }
            let saved = whole - piece_hull(&|r| r.0 < t, t) - piece_hull(&|r| r.1 >= t, t);
            cuts.push((saved, side));
        }
    }
    // The cut saving most whose pieces are both disks (ties: the first tried).
    cuts.sort_by(|a, b| b.0.total_cmp(&a.0));
    cuts.into_iter().find_map(|(saved, side)| {
        let mut in_side = vec![false; mesh.faces.len()];
        side.iter().for_each(|&f| in_side[f] = true);
        let rest: Vec<usize> = (0..mesh.faces.len()).filter(|&f| !in_side[f]).collect();
        (piece(mesh, uv, &side).is_some() && piece(mesh, uv, &rest).is_some())
            .then_some((side, saved))
    })
}

/// Stations along each axis a cut is tried at: every sixteenth of the chart's extent.
const STATIONS: usize = 16;

/// `flat` with chart `c` cut in two: the local faces `side` become a new chart (the last),
/// the rest stay chart `c`. `twin` is the surface's half-edge twins; the cut's edges become
/// seams. `None` when either piece is not a disk.
pub fn halve(flat: &Flattened, twin: &[u32], c: usize, side: &[usize]) -> Option<Flattened> {
    let mesh = &flat.cut.charts[c];
    let mut in_side = vec![false; mesh.faces.len()];
    side.iter().for_each(|&f| in_side[f] = true);
    let rest: Vec<usize> = (0..mesh.faces.len()).filter(|&f| !in_side[f]).collect();
    let (a, uv_a) = piece(mesh, &flat.uv[c], &rest)?;
    let (b, uv_b) = piece(mesh, &flat.uv[c], side)?;
    let mut out = flat.clone();
    // New seams: surface edges between a face on each side.
    let side_faces: crate::hash::FastSet<u32> = b.face_surface.iter().copied().collect();
    for &f in &a.face_surface {
        for k in 0..3 {
            let h = f * 3 + k;
            let t = twin[h as usize];
            if t != NONE && side_faces.contains(&(t / 3)) {
                out.cut.seams.push(h.min(t));
            }
        }
    }
    out.cut.seams.sort_unstable();
    out.cut.seams.dedup();
    let new_id = out.cut.charts.len() as u32;
    for &f in &b.face_surface {
        out.charts.face_chart[f as usize] = new_id;
    }
    out.charts.count += 1;
    out.checks[c] = validate::check_chart(&a.faces, &uv_a, &a.boundary);
    out.checks
        .push(validate::check_chart(&b.faces, &uv_b, &b.boundary));
    if !(out.checks[c].is_valid() && out.checks[new_id as usize].is_valid()) {
        return None;
    }
    out.cut.charts[c] = a;
    out.cut.charts.push(b);
    out.uv[c] = uv_a;
    out.uv.push(uv_b);
    let m = out.method[c];
    out.method.push(m);
    out.halved_charts += 1;
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A planar grid of `n`×`n` unit cells as one chart mesh (UV = xy), and each face's cell.
    fn grid(n: u32) -> (ChartMesh, Vec<[f64; 2]>, Vec<(u32, u32)>) {
        let (pos, faces, boundary) =
            crate::param::tests::grid_surface(n, |u, v| [u * n as f64, v * n as f64, 0.0]);
        let uv: Vec<[f64; 2]> = pos.iter().map(|p| [p[0], p[1]]).collect();
        let cells = faces
            .iter()
            .map(|f| {
                let c = f.map(|v| uv[v as usize]);
                let x = (c[0][0] + c[1][0] + c[2][0]) / 3.0;
                let y = (c[0][1] + c[1][1] + c[2][1]) / 3.0;
                (x.floor() as u32, y.floor() as u32)
            })
            .collect();
        let mesh = ChartMesh {
            face_surface: (0..faces.len() as u32).collect(),
            vertex_surface: (0..pos.len() as u32).collect(),
            faces,
            boundary,
        };
        (mesh, uv, cells)
    }

    fn faces_where(cells: &[(u32, u32)], keep: impl Fn(u32, u32) -> bool) -> Vec<usize> {
        (0..cells.len())
            .filter(|&f| keep(cells[f].0, cells[f].1))
            .collect()
    }

    #[test]
    fn only_disks_are_pieces() {
        let (mesh, uv, cells) = grid(6);
        let whole: Vec<usize> = (0..cells.len()).collect();
        let (p, puv) = piece(&mesh, &uv, &whole).unwrap();
        assert_eq!(p.boundary.len(), 24);
        assert!(validate::check_chart(&p.faces, &puv, &p.boundary).is_valid());
        // A ring (the middle cells left out), two blocks apart, and two blocks meeting at one
        // corner are not disks.
        let ring = faces_where(&cells, |i, j| !((2..4).contains(&i) && (2..4).contains(&j)));
        let apart = faces_where(&cells, |i, _| !(2..=3).contains(&i));
        let pinch = faces_where(&cells, |i, j| (i < 3 && j < 3) || (i >= 3 && j >= 3));
        for (name, fs) in [("ring", ring), ("apart", apart), ("pinch", pinch)] {
            assert!(piece(&mesh, &uv, &fs).is_none(), "{name}");
        }
    }

    /// An L-shaped chart (a 3×9 arm on a 9×3 base) leaves 18 of its 63 units of hull empty;
    /// its best cut takes the arm off (along a row of cells, to within the station spacing),
    /// and the pieces keep every vertex's UV.
    #[test]
    fn an_l_is_cut_where_the_hull_shrinks_most() {
        let (mesh, uv, cells) = grid(9);
        let l = faces_where(&cells, |i, j| j < 3 || i < 3);
        let (chart, cuv) = piece(&mesh, &uv, &l).unwrap();
        let (side, saved) = best_cut(&chart, &cuv).unwrap();
        let hull = hull_area(&crate::pack::hull(&cuv));
        assert!((hull - 63.0).abs() < 1e-9, "{hull}");
        assert!(saved >= 15.0, "saved {saved} of {hull}");
        let mut in_side = vec![false; chart.faces.len()];
        side.iter().for_each(|&f| in_side[f] = true);
        let rest: Vec<usize> = (0..chart.faces.len()).filter(|&f| !in_side[f]).collect();
        for fs in [&side, &rest] {
            let (p, puv) = piece(&chart, &cuv, fs).unwrap();
            assert!(validate::check_chart(&p.faces, &puv, &p.boundary).is_valid());
            for (v, t) in puv.iter().enumerate() {
                assert_eq!(*t, uv[p.vertex_surface[v] as usize]);
            }
        }
        assert_eq!(saved, saved_by_every_vertex(&chart, &cuv, &side));
    }

    /// What cutting off `side` saves, from the hulls of all the pieces' vertices.
    fn saved_by_every_vertex(mesh: &ChartMesh, uv: &[[f64; 2]], side: &[usize]) -> f64 {
        let mut in_side = vec![false; mesh.faces.len()];
        side.iter().for_each(|&f| in_side[f] = true);
        let rest: Vec<usize> = (0..mesh.faces.len()).filter(|&f| !in_side[f]).collect();
        let hull_of = |fs: &[usize]| hull_area(&crate::pack::hull(&piece(mesh, uv, fs).unwrap().1));
        hull_area(&crate::pack::hull(uv)) - hull_of(side) - hull_of(&rest)
    }

    #[test]
    fn a_cut_saves_what_the_hulls_of_all_its_pieces_vertices_say() {
        // Cuts measure each piece's hull from its boundary alone: the chart's boundary on its
        // side and the vertices along the cut. Warped grids, their hulls bent by the warp.
        for (k, amp) in [0.0, 0.2, 0.45, 0.7].into_iter().enumerate() {
            let (mesh, flat, _) = grid(8 + k as u32);
            let uv: Vec<[f64; 2]> = flat
                .iter()
                .map(|p| {
                    [
                        p[0] + amp * (p[1] * 0.9).sin(),
                        p[1] + amp * (p[0] * 1.3).cos(),
                    ]
                })
                .collect();
            assert!(validate::check_chart(&mesh.faces, &uv, &mesh.boundary).is_valid());
            let (side, saved) = best_cut(&mesh, &uv).unwrap();
            assert_eq!(
                saved,
                saved_by_every_vertex(&mesh, &uv, &side),
                "amplitude {amp}"
            );
        }
    }
}
