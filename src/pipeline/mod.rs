//! The stages wired together for one asset: clean → topology → segment → cut → flatten →
//! pack → output mesh. Library callers (and the CLI's `unwrap`) use [`unwrap`]; the batch
//! runner ([`batch`]) calls it per asset.

pub mod batch;

use std::time::Instant;

use rayon::prelude::*;
use serde::Serialize;

use crate::config::Config;
use crate::mesh::clean::{self, CleanError, Surface};
use crate::mesh::topology::{Topology, TopologyError};
use crate::mesh::{Asset, Mesh, OutputMesh};
use crate::metrics::{self, Distortion};
use crate::pack::{self, PackError};
use crate::param::{self, Flattened, Method, ParamError};
use crate::report::ChartSummary;
use crate::segment;

/// Why an asset could not be unwrapped.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PipelineError {
    /// Cleanup refused the mesh.
    #[error(transparent)]
    Clean(#[from] CleanError),
    /// The cleaned surface is not manifold (a cleanup bug, reported).
    #[error("cleaned surface is not manifold: {0}")]
    Topology(#[from] TopologyError),
    /// Flattening failed.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// Packing failed.
    #[error(transparent)]
    Pack(#[from] PackError),
    /// The packed atlas failed verification (a packer bug, reported instead of written).
    #[error(
        "packed atlas is invalid: {overlaps} overlapping triangle pairs, {out_of_bounds} UVs \
         outside the atlas, {flipped} flipped triangles, {padding_violations} chart pairs closer \
         than the padding"
    )]
    Verify {
        /// Chart pairs closer than the padding.
        padding_violations: usize,
        /// Flipped triangles.
        flipped: usize,
        /// Overlapping UV triangle pairs.
        overlaps: usize,
        /// UVs outside the unit square.
        out_of_bounds: usize,
    },
}

/// What the unwrap did, for the report.
#[derive(Debug, Clone, Serialize)]
pub struct UnwrapSummary {
    /// What cleanup changed.
    pub cleanup: crate::mesh::clean::CleanupReport,
    /// The cleaned surface's topology.
    pub surface: crate::report::SurfaceSummary,
    /// Charts, seams and segmentation measures (after repair).
    pub charts: ChartSummary,
    /// Charts of the segmentation that needed repair (split or fallback).
    pub repaired_charts: usize,
    /// Charts repair added.
    pub added_charts: usize,
    /// Charts cut in two after flattening because the pieces pack denser
    /// (`[pack] halve_charts`); each adds one chart.
    pub halved_charts: usize,
    /// Charts merged into a neighbour once repair was done: small ones (`absorb_share`),
    /// and any over `[segment] max_charts`.
    pub absorbed_charts: usize,
    /// Charts flattened by the mean-value fallback instead of LSCM.
    pub fallback_charts: usize,
    /// Distortion of the packed atlas, as `atlas_eval.py` defines it.
    pub distortion: Distortion,
    /// Overlapping UV triangle pairs in the output (verified zero).
    pub overlapping_pairs: usize,
    /// Fraction of the atlas's texels touched by chart triangles (padding not counted).
    pub utilization: f64,
    /// Atlas pages (one unless a fixed `texels_per_unit` overflows it).
    pub pages: u32,
    /// Atlas side, texels.
    pub resolution: u32,
    /// Padding, texels.
    pub padding: u32,
    /// Texels per model unit.
    pub texels_per_unit: f64,
    /// Milliseconds per stage: clean, segment, flatten (incl. cut and repair), pack.
    pub milliseconds: [f64; 4],
    /// Per chart: placement, density and distortion.
    pub chart_table: Vec<crate::report::ChartEntry>,
    /// What a person should look at although the asset succeeded: input defects cleanup
    /// worked around, charts that needed the fallback map.
    pub warnings: Vec<String>,
}

/// Each chart's texel density multiplier from `[pack] material_density`: the largest among
/// its faces' materials (1 for a material not listed), and the listed names no material of
/// the mesh has (a typo would otherwise change nothing, silently).
fn chart_densities<'c>(
    mesh: &Mesh,
    surface: &crate::mesh::clean::Surface,
    charts: &[crate::cut::ChartMesh],
    by_name: &'c std::collections::BTreeMap<String, f64>,
) -> (Vec<f64>, Vec<&'c str>) {
    if by_name.is_empty() {
        return (vec![1.0; charts.len()], Vec::new());
    }
    let per_material: Vec<f64> = mesh
        .materials
        .iter()
        .map(|m| by_name.get(m).copied().unwrap_or(1.0))
        .collect();
    let density = charts
        .iter()
        .map(|ch| {
            let d = ch
                .face_surface
                .iter()
                .map(|&f| {
                    let m = mesh.face_material[surface.face_source[f as usize] as usize];
                    per_material.get(m as usize).copied().unwrap_or(1.0)
                })
                .fold(f64::NEG_INFINITY, f64::max);
            if d.is_finite() { d } else { 1.0 }
        })
        .collect();
    let unknown = by_name
        .keys()
        .filter(|k| !mesh.materials.contains(k))
        .map(String::as_str)
        .collect();
    (density, unknown)
}

/// The warnings of [`UnwrapSummary::warnings`], worded for an asset-build log.
fn warnings(
    c: &crate::mesh::clean::CleanupReport,
    fallback_charts: usize,
    flat_shaded: bool,
    (charts, max_charts): (usize, u32),
    unknown_materials: &[&str],
) -> Vec<String> {
    let mut w = Vec::new();
    if !unknown_materials.is_empty() {
        w.push(format!(
            "[pack] material_density names {} the asset has no material called (its materials \
             keep density 1)",
            unknown_materials
                .iter()
                .map(|m| format!("\"{m}\""))
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    if max_charts > 0 && charts > max_charts as usize {
        w.push(format!(
            "{charts} charts over [segment] max_charts = {max_charts}: charts merge only \
             within one connected surface, never across a hard edge or material border, and \
             only where the union's map is valid"
        ));
    }
    if flat_shaded {
        w.push(
            "flat-shaded input (normals split across most edges): split normals are not seams"
                .to_string(),
        );
    }
    let mut say = |n: usize, what: &str| {
        if n > 0 {
            w.push(format!("{n} {what}"));
        }
    };
    say(
        c.non_finite_faces,
        "face(s) with NaN or infinite coordinates dropped",
    );
    say(
        c.collapsed_faces + c.zero_area_faces,
        "degenerate face(s) set aside: no UV area, UVs on a point of a neighbour",
    );
    say(
        c.duplicate_faces,
        "duplicate face(s) set aside: UVs on a point of the face they repeat",
    );
    say(
        c.rewound_faces,
        "face(s) wound against their neighbours re-wound to match ([cleanup] orient = \"keep\" \
         keeps their winding and charts them apart)",
    );
    say(
        c.non_manifold_edges,
        "non-manifold edge(s) split into separate sheets",
    );
    say(
        fallback_charts,
        "chart(s) flattened by the mean-value fallback (valid, but more distorted)",
    );
    w
}

/// The unwrapped asset: the mesh to write and what was measured.
#[derive(Debug, Clone)]
pub struct Unwrapped {
    /// Output mesh with the new UV set.
    pub mesh: OutputMesh,
    /// Measures for the report.
    pub summary: UnwrapSummary,
    /// Chart of each output face (for previews and baking).
    pub face_chart: Vec<u32>,
}

/// A stage of one asset's build, as progress reports name it. The batch runner adds the
/// stages around [`unwrap`] (loading the file, writing the outputs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Stage {
    /// Reading and decoding the input file.
    Load,
    /// Cleanup and topology.
    Clean,
    /// Segmentation into charts.
    Segment,
    /// Cutting, flattening, validation and repair.
    Flatten,
    /// Packing and verifying the atlas.
    Pack,
    /// Writing the mesh and previews.
    Write,
}

impl Stage {
    /// Every stage, in the order an asset passes them.
    pub const ALL: [Stage; 6] = [
        Stage::Load,
        Stage::Clean,
        Stage::Segment,
        Stage::Flatten,
        Stage::Pack,
        Stage::Write,
    ];

    /// Lower-case name, for progress lines and logs.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Load => "load",
            Stage::Clean => "clean",
            Stage::Segment => "segment",
            Stage::Flatten => "flatten",
            Stage::Pack => "pack",
            Stage::Write => "write",
        }
    }
}

impl Unwrapped {
    /// The atlas layout as a picture, charts in colours ([`crate::preview::atlas_image`]), at
    /// the atlas's own resolution and page count.
    pub fn atlas_image(&self) -> image::RgbImage {
        crate::preview::atlas_image(
            self.mesh.uv.as_deref().unwrap_or(&[]),
            &self.mesh.faces,
            &self.face_chart,
            self.summary.resolution,
            self.summary.pages,
        )
    }
}

/// The packer's view of the flattened charts.
fn chart_shapes<'a>(flat: &'a Flattened, density: &[f64]) -> Vec<pack::ChartShape<'a>> {
    flat.uv
        .iter()
        .zip(&flat.cut.charts)
        .zip(density.iter().copied())
        .map(|((uv, ch), density)| pack::ChartShape {
            uv,
            faces: &ch.faces,
            boundary: &ch.boundary,
            density,
        })
        .collect()
}

/// Cuts charts in two where that packs the atlas denser (atlases of up to
/// [`HALVE_MAX_CHARTS`] charts): up to `cfg.halve_charts` charts
/// whose straight cut saves the most convex-hull area ([`param::halve::best_cut`]; a C- or
/// L-shaped chart keeps the packer from using what it encloses), each kept when the pieces
/// pack denser than the atlas so far ([`pack::pack_denser`]), never past `[segment]
/// max_charts`. The pieces keep their maps, so distortion does not change at all; the cut adds
/// a seam and a chart.
fn halve_for_packing(
    mesh: &Mesh,
    surface: &Surface,
    topo: &Topology,
    packed: Packed,
    rasters: &mut pack::Rasters,
    max_charts: u32,
    cfg: &pack::PackConfig,
) -> Result<Packed, PipelineError> {
    if cfg.halve_charts == 0
        || cfg.texels_per_unit.is_some()
        || packed.flat.cut.charts.len() > HALVE_MAX_CHARTS
    {
        return Ok(packed);
    }
    let mut cuts: Vec<(f64, usize, Vec<usize>)> = packed
        .flat
        .cut
        .charts
        .par_iter()
        .zip(&packed.flat.uv)
        .enumerate()
        .filter_map(|(c, (m, uv))| param::halve::best_cut(m, uv).map(|(s, saved)| (saved, c, s)))
        .filter(|cut| cut.0 > 0.0)
        .collect();
    // Most hull area saved first; ties by chart.
    cuts.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    let tries: Vec<(usize, Vec<usize>)> = cuts
        .into_iter()
        .take(cfg.halve_charts as usize)
        .map(|(_, c, side)| (c, side))
        .collect();
    // One try: chart `c` of `best` cut, packed denser than `best` or `None`.
    let cut_and_pack = |best: &Packed,
                        (c, side): &(usize, Vec<usize>),
                        rasters: &mut pack::Rasters|
     -> Result<Option<Packed>, PipelineError> {
        // Pieces keep the chart's id and the next free one, so the charts still to try keep
        // theirs.
        let Some(flat) = param::halve::halve(&best.flat, &topo.twin, *c, side) else {
            return Ok(None);
        };
        let (density, _) = chart_densities(mesh, surface, &flat.cut.charts, &cfg.material_density);
        let denser = pack::pack_denser(
            &chart_shapes(&flat, &density),
            cfg,
            best.atlas.texels_per_unit,
            rasters,
        )?;
        Ok(denser.map(|atlas| Packed {
            flat,
            atlas,
            density,
        }))
    };
    keep_in_order(
        packed,
        &tries,
        rasters,
        |best| max_charts > 0 && best.flat.cut.charts.len() >= max_charts as usize,
        cut_and_pack,
    )
}

/// Runs `tries` in order, each on the state the ones kept before it left (`attempt` returns
/// the new state to keep a try, `None` to drop it), stopping when `done`: what a plain loop
/// would keep, faster. Most of the packer's tries find nothing denser (about 55 % on the corpus
/// and CGAL's meshes), and the try after a dropped one starts from the same state, so each try
/// runs beside the next (on a core the packing leaves idle: one packing keeps about 1.2 cores
/// busy). When the first is kept, the second's work is dropped and it is tried again on the
/// new state; when no idle thread took the second, it runs after the first on the same thread,
/// and only if the first was dropped, so a busy machine does no extra work. `scratch` is
/// working memory an attempt may reuse from the one before (the packer's rasters): a copy for
/// the second.
fn keep_in_order<S, T, R, E>(
    mut state: S,
    tries: &[T],
    scratch: &mut R,
    done: impl Fn(&S) -> bool,
    attempt: impl Fn(&S, &T, &mut R) -> Result<Option<S>, E> + Sync,
) -> Result<S, E>
where
    S: Send + Sync,
    T: Sync,
    R: Clone + Send,
    E: Send,
{
    use std::sync::atomic::{AtomicBool, Ordering};
    let mut k = 0;
    while k < tries.len() && !done(&state) {
        let Some(next) = tries.get(k + 1) else {
            if let Some(s) = attempt(&state, &tries[k], scratch)? {
                state = s;
            }
            break;
        };
        let kept = AtomicBool::new(false);
        let mut spare = scratch.clone();
        let (first, second) = rayon::join(
            || {
                let r = attempt(&state, &tries[k], scratch);
                if matches!(r, Ok(Some(_))) {
                    kept.store(true, Ordering::Release);
                }
                r
            },
            || {
                if kept.load(Ordering::Acquire) {
                    return Ok(None);
                }
                attempt(&state, next, &mut spare)
            },
        );
        if let Some(s) = first? {
            state = s;
            k += 1;
            continue;
        }
        // The first was dropped, so the second ran on the state it would have run on.
        *scratch = spare;
        if let Some(s) = second? {
            state = s;
        }
        k += 2;
    }
    Ok(state)
}

/// Atlases of more charts than this are not cut for packing: one chart's cut moves little of
/// such a layout, and each try costs a packing of every chart. Measured on CGAL's demo meshes:
/// the 7 of 134-460 charts gained 0.17 points of utilization on average (5 of them none) for
/// 1.1-2.9 s more pack time each, and DamagedHelmet (874 charts) nothing for 2.8 s; those of
/// 41-128 charts 1.2 points for 1.5 s, those of up to 40 charts 4.8 points for 0.4 s.
const HALVE_MAX_CHARTS: usize = 128;

/// Flattened charts as packed: the atlas and each chart's density multiplier.
struct Packed {
    flat: Flattened,
    atlas: pack::Atlas,
    density: Vec<f64>,
}

/// Unwraps one asset with `cfg`.
pub fn unwrap(asset: &Asset, cfg: &Config) -> Result<Unwrapped, PipelineError> {
    unwrap_observed(asset, cfg, &|_| {})
}

/// [`unwrap`], calling `stage_done` as each stage finishes, so a caller can draw progress
/// without the library owning a terminal.
pub fn unwrap_observed(
    asset: &Asset,
    cfg: &Config,
    stage_done: &dyn Fn(Stage),
) -> Result<Unwrapped, PipelineError> {
    let t0 = Instant::now();
    let (rewound, surface, cleanup) = clean::clean_oriented(&asset.mesh, &cfg.cleanup)?;
    // Faces re-wound to match their neighbours are written re-wound too.
    let mesh = rewound.as_ref().unwrap_or(&asset.mesh);
    let topo = Topology::build(&surface.faces, surface.positions.len())?;
    stage_done(Stage::Clean);
    let t1 = Instant::now();
    // The surface's geometry serves segmentation, flattening and the chart summary.
    let geom = segment::FaceGeom::new(mesh, &surface, &topo, &cfg.segment);
    let charts = segment::segment_with(&geom, &topo.twin, &cfg.segment);
    stage_done(Stage::Segment);
    let t2 = Instant::now();
    let flat = param::flatten_with(
        &geom,
        &surface,
        &topo,
        &charts,
        cfg.segment.max_charts,
        &cfg.param,
    )?;
    stage_done(Stage::Flatten);
    let t3 = Instant::now();
    let (density, unknown_materials) =
        chart_densities(mesh, &surface, &flat.cut.charts, &cfg.pack.material_density);
    let mut rasters = pack::Rasters::default();
    let atlas = pack::pack_keeping(&chart_shapes(&flat, &density), &cfg.pack, &mut rasters)?;
    let Packed {
        flat,
        atlas,
        density,
    } = halve_for_packing(
        mesh,
        &surface,
        &topo,
        Packed {
            flat,
            atlas,
            density,
        },
        &mut rasters,
        cfg.segment.max_charts,
        &cfg.pack,
    )?;
    // Written as f32: rounded so that no sliver of a triangle turns over (see
    // `pack::round_to_f32`).
    let mut packed_uv = atlas.tiled_uv();
    let chart_faces: Vec<&[[u32; 3]]> = flat.cut.charts.iter().map(|ch| &ch.faces[..]).collect();
    pack::round_to_f32(&chart_faces, &mut packed_uv);
    let t4 = Instant::now();
    let out = param::output_mesh(
        mesh,
        &surface,
        &cleanup.set_aside,
        &flat,
        &packed_uv,
        cfg.cleanup.drop_degenerate,
    );
    // Distortion of what is written (f32 UVs), per output face, charts by output vertex.
    let mut chart_of_face = vec![0u32; mesh.faces.len()];
    for (c, ch) in flat.cut.charts.iter().enumerate() {
        for &sf in &ch.face_surface {
            chart_of_face[surface.face_source[sf as usize] as usize] = c as u32;
        }
    }
    // A set-aside face sits on a point of its host, so it belongs to the host's chart.
    for s in &cleanup.set_aside {
        if let Some(h) = s.host {
            chart_of_face[s.face as usize] = chart_of_face[h as usize];
        }
    }
    let uv = out.uv.as_deref().unwrap_or(&[]);
    let xyz: Vec<[[f64; 3]; 3]> = out
        .faces
        .iter()
        .map(|f| f.map(|v| mesh.positions[out.vertex_source[v as usize] as usize]))
        .collect();
    let tuv: Vec<[[f64; 2]; 3]> = out
        .faces
        .iter()
        .map(|f| f.map(|v| uv[v as usize].map(f64::from)))
        .collect();
    let fchart: Vec<u32> = out
        .face_source
        .iter()
        .map(|&fi| chart_of_face[fi as usize])
        .collect();
    // Verify what is written: the packer guarantees these, this proves it on every output.
    // The three checks are independent; run side by side they cost the slowest one.
    let (((distortion, per_chart), overlaps), raster) = rayon::join(
        || {
            rayon::join(
                || metrics::distortion_by_chart(&xyz, &tuv, &fchart),
                || crate::validate::overlapping_pairs(&tuv),
            )
        },
        || crate::validate::atlas_raster(&tuv, &fchart, cfg.pack.resolution, cfg.pack.padding),
    );
    let pages = atlas.pages as f32;
    let out_of_bounds = uv
        .iter()
        .filter(|t| !(0.0..=pages).contains(&t[0]) || !(0.0..=1.0).contains(&t[1]))
        .count();
    if overlaps > 0
        || out_of_bounds > 0
        || distortion.flipped_faces > 0
        || raster.padding_violations > 0
    {
        return Err(PipelineError::Verify {
            flipped: distortion.flipped_faces,
            overlaps,
            out_of_bounds,
            padding_violations: raster.padding_violations,
        });
    }
    stage_done(Stage::Pack);
    let (chart_summary, area_shares) =
        crate::report::measure_cut_and_shares(&geom, &flat.cut, [t2 - t1, t3 - t2]);
    let chart_table = flat
        .cut
        .charts
        .iter()
        .zip(flat.method.iter().zip(&flat.checks))
        .zip(atlas.placements.iter().zip(&density))
        .zip(area_shares)
        .enumerate()
        .map(|(c, (((ch, (&method, check)), (p, &d)), area_share))| {
            let measured = per_chart.get(c).copied().unwrap_or_default();
            crate::report::ChartEntry {
                faces: ch.face_surface.len(),
                area_share,
                method,
                page: p.page,
                x: p.x,
                y: p.y,
                width: p.width,
                height: p.height,
                rotation_degrees: p.angle.to_degrees().rem_euclid(360.0),
                texels_per_unit: atlas.texels_per_unit * d,
                stretch_l2: measured.stretch_l2,
                conformal_mean: measured.conformal_mean,
                flipped_faces: measured.flipped_faces,
                boundary_intersections: check.boundary_intersections,
            }
        })
        .collect();
    let ms = |a: Instant, b: Instant| (b - a).as_secs_f64() * 1e3;
    let fallback_charts = flat
        .method
        .iter()
        .filter(|&&m| m == Method::MeanValue)
        .count();
    Ok(Unwrapped {
        face_chart: fchart,
        mesh: out,
        summary: UnwrapSummary {
            surface: crate::report::SurfaceSummary::of(&surface, &topo),
            cleanup: cleanup.clone(),
            charts: chart_summary,
            repaired_charts: flat.repaired_charts,
            added_charts: flat.added_charts,
            halved_charts: flat.halved_charts,
            absorbed_charts: flat.absorbed_charts,
            fallback_charts,
            distortion,
            overlapping_pairs: overlaps,
            utilization: raster.utilization,
            pages: atlas.pages,
            resolution: cfg.pack.resolution,
            padding: cfg.pack.padding,
            texels_per_unit: atlas.texels_per_unit,
            milliseconds: [ms(t0, t1), ms(t1, t2), ms(t2, t3), ms(t3, t4)],
            chart_table,
            warnings: warnings(
                &cleanup,
                fallback_charts,
                geom.flat_shaded,
                (flat.cut.charts.len(), cfg.segment.max_charts),
                &unknown_materials,
            ),
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The plain loop [`keep_in_order`] stands for.
    fn one_by_one(
        mut state: Vec<u64>,
        tries: &[u64],
        done: impl Fn(&Vec<u64>) -> bool,
        attempt: impl Fn(&Vec<u64>, &u64) -> Result<Option<Vec<u64>>, u64>,
    ) -> Result<Vec<u64>, u64> {
        for t in tries {
            if done(&state) {
                break;
            }
            if let Some(s) = attempt(&state, t)? {
                state = s;
            }
        }
        Ok(state)
    }

    #[test]
    fn tries_run_in_pairs_keep_what_a_loop_keeps() {
        // A try is kept, dropped or fails by a hash of the state it runs on and itself, so a
        // try run on the wrong state, or a kept result taken from the wrong try, changes the
        // outcome.
        let mix = |s: &Vec<u64>, t: u64| {
            s.iter()
                .chain([&t])
                .fold(0x9e37_79b9_7f4a_7c15u64, |h, &x| {
                    let z = (h ^ x).wrapping_mul(0xbf58_476d_1ce4_e5b9);
                    (z ^ (z >> 31)).wrapping_mul(0x94d0_49bb_1331_11eb)
                })
        };
        let attempt = |s: &Vec<u64>, &t: &u64| -> Result<Option<Vec<u64>>, u64> {
            match mix(s, t) % 40 {
                0 => Err(t),
                h if h < 18 => Ok(Some(s.iter().copied().chain([t]).collect())),
                _ => Ok(None),
            }
        };
        let pools = [1, 2, 3].map(|n| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .unwrap()
        });
        let (mut kept, mut failed) = (0, 0);
        for seed in 0..300u64 {
            let tries: Vec<u64> = (0..seed % 11).map(|i| seed * 1000 + i).collect();
            let cap = (seed % 4) as usize + 1;
            let done = |s: &Vec<u64>| seed % 3 == 0 && s.len() >= cap;
            let expected = one_by_one(Vec::new(), &tries, done, attempt);
            match &expected {
                Ok(s) => kept += s.len(),
                Err(_) => failed += 1,
            }
            for pool in &pools {
                let got = pool.install(|| {
                    keep_in_order(Vec::new(), &tries, &mut (), done, |s, t, _| attempt(s, t))
                });
                assert_eq!(
                    got,
                    expected,
                    "seed {seed}, {} threads",
                    pool.current_num_threads()
                );
            }
        }
        // The cases cover keeping, dropping and failing.
        assert!(kept > 100 && failed > 10, "{kept} kept, {failed} failed");
    }
}
