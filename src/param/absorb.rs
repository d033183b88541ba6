//! Absorbing small charts into a neighbour once repair is done.
//!
//! Segmentation leaves a few tiny charts: a folded sliver whose normal faces away from every
//! neighbour's cone, a scrap a repair split cut off. Each costs a UV island of its own (a
//! speck at low mip levels), a ring of padding in the atlas and a seam around it, and counts
//! as a chart like any other. Whether one can join a neighbour is a question for the
//! flattening, not the normal cone: the union is cut, flattened and checked like any chart,
//! and it is kept only when its map is valid, within every split limit, and bends angles and
//! stretches areas no more than the two charts did apart.

use crate::hash::FastSet;
use crate::mesh::topology::NONE;
use crate::segment::FaceGeom;

/// One merge to try: chart `small` (the smaller) into `host`, chart ids of the current cut.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct Proposal {
    pub small: usize,
    pub host: usize,
}

/// A small chart's faces and a host's, as a merge already tried (and refused).
pub(super) type Tried = FastSet<(Vec<u32>, Vec<u32>)>;

/// Merges to try this round, each chart in at most one: every chart whose area is under
/// `max_area`, smallest first, proposes the neighbour it shares the longest border with among
/// those it has not been refused by; a border with a constraint edge (a hard edge, a material
/// border) rules that neighbour out, as segmentation never lets a chart cross one.
pub(super) fn proposals(
    geom: &FaceGeom,
    twin: &[u32],
    face_chart: &[u32],
    members: &[&[u32]],
    areas: &[f64],
    max_area: f64,
    tried: &Tried,
) -> Vec<Proposal> {
    let mut small: Vec<usize> = (0..members.len())
        .filter(|&c| areas[c] < max_area)
        .collect();
    small.sort_by(|&a, &b| areas[a].total_cmp(&areas[b]).then(a.cmp(&b)));
    let mut busy = vec![false; members.len()];
    let mut out = Vec::new();
    for c in small {
        if busy[c] {
            continue;
        }
        // Shared border length per neighbour; NaN marks one across a constraint edge.
        let mut border: Vec<(usize, f64)> = Vec::new();
        for &f in members[c] {
            for k in 0..3 {
                let h = (f * 3 + k) as usize;
                let t = twin[h];
                if t == NONE {
                    continue;
                }
                let n = face_chart[(t / 3) as usize] as usize;
                if n == c {
                    continue;
                }
                let len = if geom.constraint[h] {
                    f64::NAN
                } else {
                    geom.edge_len[h]
                };
                match border.iter_mut().find(|e| e.0 == n) {
                    Some(e) => e.1 += len,
                    None => border.push((n, len)),
                }
            }
        }
        border.retain(|e| !e.1.is_nan());
        border.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
        // The best neighbour not yet tried; when another merge holds it this round, the chart
        // waits for the next rather than settle for a shorter border.
        let host = border
            .iter()
            .map(|e| e.0)
            .find(|&n| !tried.contains(&(members[c].to_vec(), members[n].to_vec())));
        if let Some(host) = host.filter(|&n| !busy[n]) {
            busy[c] = true;
            busy[host] = true;
            out.push(Proposal { small: c, host });
        }
    }
    out
}
