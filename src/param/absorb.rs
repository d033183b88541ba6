//! Absorbing small charts into a neighbour once repair is done.
//!
//! Segmentation leaves a few tiny charts: a folded sliver whose normal faces away from every
//! neighbour's cone, a scrap a repair split cut off. Each costs a UV island of its own (a
//! speck at low mip levels), a ring of padding in the atlas and a seam around it, and counts
//! as a chart like any other. Whether one can join a neighbour is a question for the
//! flattening, not the normal cone: the union is cut, flattened and checked like any chart,
//! and it is kept only when its map is valid, within every split limit, and bends angles and
//! stretches areas no more than the two charts did apart. The same merges, with any valid
//! union kept ([`Bound::Valid`]), bring a chart count over the user's `max_charts` down to it.

use super::{Attempt, Method, ParamConfig, attempt};
use crate::cut::{self, ChartMesh};
use crate::hash::{FastMap, FastSet};
use crate::mesh::clean::Surface;
use crate::mesh::topology::{NONE, Topology};
use crate::segment::FaceGeom;

/// How much more distortion (area-weighted σ1/σ2 − 1, and Sander L2² − 1) a merged chart
/// may have than its two parts had apart.
const SLACK: f64 = 0.02;

/// One merge to try: chart `small` (the smaller) into `host`, chart ids of the current cut.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct Proposal {
    pub small: usize,
    pub host: usize,
}

/// Merges already tried (and refused): per small chart's faces, the hosts' faces. Keyed by
/// faces, not ids, as ids change from round to round; looked up by slice, without copying.
#[derive(Default)]
pub(super) struct Tried(FastMap<Vec<u32>, FastSet<Vec<u32>>>);

impl Tried {
    pub fn insert(&mut self, small: &[u32], host: &[u32]) {
        self.0
            .entry(small.to_vec())
            .or_default()
            .insert(host.to_vec());
    }

    fn contains(&self, small: &[u32], host: &[u32]) -> bool {
        self.0.get(small).is_some_and(|hosts| hosts.contains(host))
    }
}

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
            .find(|&n| !tried.contains(members[c], members[n]));
        if let Some(host) = host.filter(|&n| !busy[n]) {
            busy[c] = true;
            busy[host] = true;
            out.push(Proposal { small: c, host });
        }
    }
    out
}

/// A merge that held: the union cut into a disk, its cuts, and its map.
pub(super) struct Merged {
    pub mesh: ChartMesh,
    pub cuts: Vec<u32>,
    pub map: Attempt,
    /// Angle plus stretch excess (σ1/σ2 − 1 and L2² − 1, area-weighted) the union has over
    /// its two parts apart: what merging costs the atlas's distortion.
    pub added: f64,
}

/// How strict a merge is.
#[derive(Clone, Copy, PartialEq, Eq)]
pub(super) enum Bound {
    /// Only within the split limits and [`SLACK`]: absorbing a small chart for free.
    Limits,
    /// Any valid map: merging down to the user's `max_charts`, whatever it costs.
    Valid,
}

/// The union of `p`'s two charts (their faces `members`, maps `results`, areas `areas`), cut
/// and flattened, when its map is valid and, with [`Bound::Limits`], `needs_split` does not
/// hold for it and its angle and stretch excess are within [`SLACK`] of the two charts'
/// apart.
#[allow(clippy::too_many_arguments)]
pub(super) fn try_merge(
    surface: &Surface,
    topo: &Topology,
    p: Proposal,
    members: &[&[u32]],
    results: &[Option<Attempt>],
    areas: &[f64],
    cfg: &ParamConfig,
    needs_split: &(dyn Fn(&Attempt, f64) -> bool + Sync),
    bound: Bound,
) -> Option<Merged> {
    let mut faces = [members[p.small], members[p.host]].concat();
    faces.sort_unstable();
    let (mesh, cuts) = cut::cut_faces(surface, topo, &faces).ok()?;
    let map = attempt(surface, &mesh, Method::Lscm, cfg)?;
    // A part without a valid map (one that would take the fallback) bounds nothing.
    let parts = [p.small, p.host].map(|k| {
        results[k]
            .as_ref()
            .map_or((f64::INFINITY, f64::INFINITY), |r| (r.stretch, r.conformal))
    });
    let area = areas[p.small] + areas[p.host];
    let excess = |pick: fn((f64, f64)) -> f64| {
        let apart =
            (pick(parts[0]) - 1.0) * areas[p.small] + (pick(parts[1]) - 1.0) * areas[p.host];
        ((pick((map.stretch, map.conformal)) - 1.0) * area, apart)
    };
    let (stretch, angles) = (excess(|d| d.0 * d.0), excess(|d| d.1));
    let within = |(merged, apart): (f64, f64)| merged <= apart * (1.0 + SLACK) + 1e-9 * area;
    let keep = map.check.is_valid()
        && (bound == Bound::Valid
            || (!needs_split(&map, area) && within(stretch) && within(angles)));
    keep.then(|| Merged {
        mesh,
        cuts,
        map,
        added: stretch.0 - stretch.1 + angles.0 - angles.1,
    })
}
