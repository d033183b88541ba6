//! Slits: cuts from a chart's boundary to the inner vertices where its curvature sits.
//!
//! A flat map must give every inner vertex 2π of angle. A vertex whose triangles hold less
//! (a cone point: a box corner, the tip of a fillet blend, a pole) forces the angles of the
//! triangles around it open, and that bend spreads over the chart as angle distortion; on the
//! boundary the same vertex costs nothing, as the map is free to leave a notch there. So a
//! chart whose map bends angles is cut from the boundary to its sharpest cone point, the
//! cheapest way there, and flattened again; the slit is kept when the chart's distortion
//! drops clearly, and the next cone point is tried. Unlike a split this adds no chart.

use std::collections::BinaryHeap;

use super::{Attempt, Method, ParamConfig, chart_positions, first_map, refined};
use crate::cut::{self, ChartMesh};
use crate::geom::{MinDist, cross, norm, sub};
use crate::mesh::clean::Surface;
use crate::mesh::topology::{NONE, Topology};

/// Slits tried per chart, at most.
const MAX_SLITS: usize = 12;

/// A slit is kept when it leaves at most this share of the chart's angle distortion
/// (area-weighted σ1/σ2 − 1). Measured against 0.85 and 0.95: 0.93 lowers spot's conformal
/// mean 1.0189 -> 1.0165 and suzanne's 1.0204 -> 1.0189 for the same utilization; at 0.95
/// suzanne's utilization drops 1.3 points (notches the packer cannot fill).
const KEEP_SHARE: f64 = 0.93;

/// A chart stretched beyond the split limit is slit instead of split only when the slits also
/// leave at most this share of its angle distortion: the sign that its distortion sat in cone
/// points. Where it is spread over the chart, halving is the better repair: on cow, slitting
/// its three stretched charts (angle distortion down by a sixth to a half) cost 3 points of
/// utilization, while keeping suzanne's six small ones whole (down by 95-100 %) saves nine
/// charts, as a split chart often splits again.
pub(super) const RESCUE_SHARE: f64 = 0.5;

/// The angle deficit (2π minus the 3D angle sum) below which a vertex is not worth a slit:
/// about 3°, a vertex that bends its ring's angles by less than 1%.
const MIN_DEFICIT: f64 = 0.05;

/// A vertex is tried only when its deficit times its triangles' area is at least this share
/// of the chart's angle distortion times its area (Σ area·(σ1/σ2 − 1)). Measured over 255
/// tries on seven corpus meshes: below 0.06 three in 56 helped, above 0.56 nearly all. It
/// spares the bunny (a fine scan whose sharpest vertices are noise) most of its tries: its
/// slit pass takes 30 ms instead of 122, with the same output.
const MIN_GAIN: f64 = 0.1;

/// A chart slit open, with its refined map and the slits as seam edges (surface half-edges).
#[derive(Clone)]
pub(super) struct Slit {
    pub chart: ChartMesh,
    pub map: Attempt,
    pub seams: Vec<u32>,
}

/// What slits aim to lower, measured on first maps: `excess(stretch, conformal)`, slitting
/// while it is above `above`.
pub(super) struct Goal {
    excess: fn(f64, f64) -> f64,
    above: f64,
}

impl Goal {
    /// Angle distortion (σ1/σ2 − 1) above `above`: the pass every kept LSCM chart gets.
    pub fn angles(above: f64) -> Goal {
        Goal {
            excess: |_, conformal| conformal - 1.0,
            above,
        }
    }

    /// Stretch (Sander L2 − 1), as far as slits lower it: tried on a stretched chart before
    /// it is split, as a cone point stretches an LSCM map's areas too.
    pub fn stretch() -> Goal {
        Goal {
            excess: |stretch, _| stretch - 1.0,
            above: 0.0,
        }
    }
}

/// The chart `ch`, whose first (LSCM) map has stretch and mean σ1/σ2 `first`, slit while each
/// slit leaves at most [`KEEP_SHARE`] of the `goal`'s excess (see the module docs); `None`
/// when no slit helped or the slit chart's refined map fails `fits`.
#[allow(clippy::too_many_arguments)]
pub(super) fn slit_chart(
    surface: &Surface,
    topo: &Topology,
    chart: u32,
    ch: &ChartMesh,
    first: (f64, f64),
    goal: &Goal,
    cfg: &ParamConfig,
    fits: &(dyn Fn(&Attempt) -> bool + Sync),
) -> Option<Slit> {
    let mut excess = (goal.excess)(first.0, first.1);
    // Most charts need no slit: decide that before setting anything up.
    if excess <= goal.above {
        return None;
    }
    let mut seams = Vec::new();
    let mut tried = vec![false; surface.positions.len()];
    // Slits are judged on first maps (one solve each); the chart is refined once, at the end.
    let mut best: Option<(ChartMesh, super::FirstMap)> = None;
    for _ in 0..MAX_SLITS {
        if excess <= goal.above {
            break;
        }
        let cur = best.as_ref().map_or(ch, |(c, _)| c);
        let Some(path) = cheapest_slit(surface, cur, excess, &mut tried) else {
            break;
        };
        let Ok((slit_ch, slit_seams)) = cut::slit(surface, topo, chart, cur, &path) else {
            break;
        };
        let Some(first) = first_map(surface, &slit_ch, Method::Lscm, cfg.portable_solves) else {
            break;
        };
        let e = (goal.excess)(first.distortion.0, first.distortion.1);
        if e > KEEP_SHARE * excess {
            break;
        }
        excess = e;
        seams.extend(slit_seams);
        best = Some((slit_ch, first));
    }
    let (slit_ch, first) = best?;
    let a = refined(surface, &slit_ch, Method::Lscm, first, cfg);
    (a.check.is_valid() && fits(&a)).then_some(Slit {
        chart: slit_ch,
        map: a,
        seams,
    })
}

/// The path of interior half-edges (local ids) from the inner vertex with the largest angle
/// deficit not yet `tried` (surface ids) to the nearest boundary vertex, by edge length.
/// `None` when that vertex's deficit times the area of its triangles (what a slit there can
/// relieve) is under [`MIN_GAIN`] of the chart's distortion, `excess` over its area.
fn cheapest_slit(
    surface: &Surface,
    ch: &ChartMesh,
    excess: f64,
    tried: &mut [bool],
) -> Option<Vec<u32>> {
    let pos = chart_positions(surface, ch);
    let nv = pos.len();
    let mut on_boundary = vec![false; nv];
    for &v in &ch.boundary {
        on_boundary[v as usize] = true;
    }
    // Angle sum and the area of the faces around each vertex.
    let (mut angle, mut ring, mut total) = (vec![0.0f64; nv], vec![0.0f64; nv], 0.0);
    for f in &ch.faces {
        let p = f.map(|v| pos[v as usize]);
        let area = 0.5 * norm(cross(sub(p[1], p[0]), sub(p[2], p[0])));
        total += area;
        for (&v, a) in f.iter().zip(crate::metrics::corner_angles3(&p)) {
            angle[v as usize] += a;
            ring[v as usize] += area;
        }
    }
    let (score, tip) = (0..nv)
        .filter(|&v| !on_boundary[v] && !tried[ch.vertex_surface[v] as usize])
        .map(|v| (std::f64::consts::TAU - angle[v], v))
        .filter(|&(d, _)| d > MIN_DEFICIT)
        .max_by(|x, y| x.0.total_cmp(&y.0).then(y.1.cmp(&x.1)))
        .map(|(d, v)| (d * ring[v], v))?;
    if score < MIN_GAIN * excess * total {
        return None;
    }
    tried[ch.vertex_surface[tip] as usize] = true;
    // Outgoing half-edges per vertex (CSR), then Dijkstra from the tip to the boundary.
    let mut start = vec![0u32; nv + 1];
    for f in &ch.faces {
        for &v in f {
            start[v as usize + 1] += 1;
        }
    }
    for v in 0..nv {
        start[v + 1] += start[v];
    }
    let mut out = vec![0u32; ch.faces.len() * 3];
    let mut fill = start.clone();
    for (fi, f) in ch.faces.iter().enumerate() {
        for (k, &v) in f.iter().enumerate() {
            out[fill[v as usize] as usize] = (fi * 3 + k) as u32;
            fill[v as usize] += 1;
        }
    }
    let to = |h: u32| ch.faces[(h / 3) as usize][((h % 3 + 1) % 3) as usize];
    let mut dist = vec![f64::INFINITY; nv];
    let mut via = vec![NONE; nv];
    let mut heap = BinaryHeap::new();
    dist[tip] = 0.0;
    heap.push(MinDist(0.0, tip as u32));
    while let Some(MinDist(d, v)) = heap.pop() {
        let v = v as usize;
        if d > dist[v] {
            continue;
        }
        if on_boundary[v] {
            let mut path = Vec::new();
            let mut w = v;
            while w != tip {
                let h = via[w];
                path.push(h);
                w = ch.faces[(h / 3) as usize][(h % 3) as usize] as usize;
            }
            return Some(path);
        }
        for &h in &out[start[v] as usize..start[v + 1] as usize] {
            let w = to(h) as usize;
            let nd = d + norm(sub(pos[w], pos[v]));
            if nd < dist[w] {
                dist[w] = nd;
                via[w] = h;
                heap.push(MinDist(nd, w as u32));
            }
        }
    }
    None
}
