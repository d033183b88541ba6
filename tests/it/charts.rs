//! Segmentation and seam cutting: every chart a disk, on every mesh; limits honoured;
//! constraints respected; at least as good as xatlas on chart count and seam length.

use std::path::Path;

use crate::common::*;
use unfold::cut::{self, Cut};
use unfold::geom::{dot, norm};
use unfold::mesh::Asset;
use unfold::mesh::clean::Surface;
use unfold::mesh::topology::{NONE, Topology};
use unfold::report;
use unfold::segment::{self, Charts, SegmentConfig};

fn segment_and_cut(a: &Asset, cfg: &SegmentConfig) -> (Surface, Topology, Charts, Cut) {
    let (s, _, t) = clean_and_build(a);
    let charts = segment::segment(&a.mesh, &s, &t, cfg);
    let c = cut::cut(&s, &t, &charts).unwrap_or_else(|e| panic!("{}: {e}", a.path.display()));
    (s, t, charts, c)
}

/// The disk property, checked with the topology module: one component, one boundary loop,
/// χ = 1; and the charts partition the surface.
fn assert_all_disks(name: &str, s: &Surface, c: &Cut) {
    let mut seen = vec![false; s.faces.len()];
    for (i, ch) in c.charts.iter().enumerate() {
        let t = Topology::build(&ch.faces, ch.vertex_surface.len())
            .unwrap_or_else(|e| panic!("{name} chart {i}: {e}"));
        assert_eq!(t.components.len(), 1, "{name} chart {i}");
        let comp = &t.components[0];
        assert!(comp.is_disk(), "{name} chart {i} is not a disk: {comp:?}");
        assert_eq!(comp.genus, 0, "{name} chart {i} spans a handle");
        for (lf, &sf) in ch.faces.iter().zip(&ch.face_surface) {
            assert!(
                !std::mem::replace(&mut seen[sf as usize], true),
                "{name}: face {sf} in two charts"
            );
            // Local vertices are copies of the surface face's own vertices, in order.
            let back = lf.map(|v| ch.vertex_surface[v as usize]);
            assert_eq!(back, s.faces[sf as usize], "{name} chart {i}");
        }
    }
    assert!(
        seen.iter().all(|&x| x),
        "{name}: a face belongs to no chart"
    );
}

#[test]
fn every_corpus_mesh_and_sample_is_cut_into_disks() {
    let mut paths = all_corpus_meshes();
    for e in std::fs::read_dir(samples_dir()).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "obj") {
            paths.push(p);
        }
    }
    for p in paths {
        let a = load(&p);
        let (s, _, charts, c) = segment_and_cut(&a, &SegmentConfig::default());
        assert_eq!(c.charts.len(), charts.count as usize, "{}", p.display());
        assert_all_disks(&p.display().to_string(), &s, &c);
    }
}

#[test]
fn handles_are_cut_on_rocker_arm_beetle_and_genus2_even_as_one_chart() {
    // With one chart per component the cut graph must open every handle and hole.
    let one = SegmentConfig {
        max_charts: 1,
        ..SegmentConfig::default()
    };
    for p in [
        corpus("rocker-arm.obj"),
        corpus("beetle-alt.obj"),
        samples_dir().join("genus2.obj"),
        samples_dir().join("torus.obj"),
    ] {
        let a = load(&p);
        let (s, _, charts, c) = segment_and_cut(&a, &one);
        assert_eq!(charts.count, 1, "{}", p.display());
        assert!(
            c.interior_cuts > 0,
            "{}: a closed or holed surface needs cuts",
            p.display()
        );
        assert_all_disks(&p.display().to_string(), &s, &c);
    }
}

#[test]
fn max_charts_is_honoured() {
    let a = load(&corpus("cow.obj"));
    let free = segment_and_cut(&a, &SegmentConfig::default()).2.count;
    for limit in [1, 5, 12] {
        assert!(limit < free, "limit {limit} must bind (free: {free})");
        let cfg = SegmentConfig {
            max_charts: limit,
            ..SegmentConfig::default()
        };
        let (s, _, charts, c) = segment_and_cut(&a, &cfg);
        assert!(
            charts.count <= limit,
            "{} charts for max_charts = {limit}",
            charts.count
        );
        assert_all_disks("cow", &s, &c);
    }
}

#[test]
fn max_stretch_is_honoured() {
    let a = load(&corpus("spot.obj"));
    let (s, t, _, _) = segment_and_cut(&a, &SegmentConfig::default());
    for limit in [1.05, 1.01] {
        let cfg = SegmentConfig {
            max_stretch: limit,
            ..SegmentConfig::default()
        };
        let geom = segment::FaceGeom::new(&a.mesh, &s, &t, &cfg);
        let (_, _, charts, c) = segment_and_cut(&a, &cfg);
        let mut worst: f64 = 0.0;
        for ch in &c.charts {
            worst = worst.max(segment::projected_stretch(&geom, &ch.face_surface));
        }
        assert!(worst <= limit, "worst chart stretch {worst} > {limit}");
        assert!(charts.count > 1);
    }
}

/// Normal cones wider than a hemisphere let charts fold over; the segmentation then splits
/// them until none does. A split that polished a face into a third chart once left that face
/// on the new half's list, and the half was split over it forever: hence the time limit.
#[test]
fn wide_normal_cones_still_end_in_charts_that_do_not_fold_over() {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for name in ["cow.obj", "spot.obj"] {
            let a = load(&corpus(name));
            for max_angle in [110.0, 140.0, 170.0] {
                let cfg = SegmentConfig {
                    max_angle,
                    ..SegmentConfig::default()
                };
                let (s, t, charts, c) = segment_and_cut(&a, &cfg);
                let geom = segment::FaceGeom::new(&a.mesh, &s, &t, &cfg);
                tx.send((name, max_angle, s, charts, c, geom)).unwrap();
            }
        }
    });
    for _ in 0..6 {
        let (name, angle, s, charts, c, geom) = rx
            .recv_timeout(std::time::Duration::from_secs(120))
            .expect("segmentation with a wide normal cone did not finish");
        let label = format!("{name} at {angle}°");
        assert_all_disks(&label, &s, &c);
        let mut members = vec![Vec::new(); charts.count as usize];
        for (f, &ch) in charts.face_chart.iter().enumerate() {
            members[ch as usize].push(f as u32);
        }
        for (ch, faces) in members.iter().enumerate().filter(|(_, m)| m.len() > 1) {
            let mean = geom.normal_sum(faces);
            for &f in faces {
                let cos = dot(geom.normal[f as usize], mean) / norm(mean);
                assert!(
                    cos > 0.08,
                    "{label}: face {f} is {:.1}° off chart {ch}'s normal",
                    cos.acos().to_degrees()
                );
            }
        }
    }
}

#[test]
fn hard_edges_and_materials_are_never_crossed() {
    // The crate's box edges carry split normals: each side is its own chart region.
    let a = load(&samples_dir().join("crate.obj"));
    let cfg = SegmentConfig::default();
    let (s, t, charts, _) = segment_and_cut(&a, &cfg);
    let geom = segment::FaceGeom::new(&a.mesh, &s, &t, &cfg);
    let mut constrained = 0;
    for h in 0..t.twin.len() {
        if geom.constraint[h] {
            constrained += 1;
            let g = t.twin[h];
            assert_ne!(g, NONE);
            assert_ne!(
                charts.face_chart[h / 3],
                charts.face_chart[(g / 3) as usize],
                "a chart crosses a hard edge"
            );
        }
    }
    assert_eq!(
        constrained,
        2 * 12 * 4,
        "12 box edges of 4 segments, both half-edges"
    );

    // Two materials on one flat grid: the border between them must be a seam.
    let mut grid = load(&samples_dir().join("cylinder_open.obj"));
    grid.mesh.materials.push("b".into());
    let half = grid.mesh.faces.len() / 2;
    for m in &mut grid.mesh.face_material[half..] {
        *m = 1;
    }
    let (s, _, charts, _) = segment_and_cut(&grid, &cfg);
    for (f, &c) in charts.face_chart.iter().enumerate() {
        let mat = grid.mesh.face_material[s.face_source[f] as usize];
        for (g, &d) in charts.face_chart.iter().enumerate() {
            if c == d {
                assert_eq!(mat, grid.mesh.face_material[s.face_source[g] as usize]);
            }
        }
    }
}

#[test]
fn segmentation_is_deterministic() {
    let a = load(&corpus("rocker-arm.obj"));
    let (_, _, c1, cut1) = segment_and_cut(&a, &SegmentConfig::default());
    let (_, _, c2, cut2) = segment_and_cut(&a, &SegmentConfig::default());
    assert_eq!(c1, c2);
    assert_eq!(cut1, cut2);
}

#[test]
fn split_chart_makes_two_connected_halves_with_a_short_border() {
    let a = load(&samples_dir().join("cylinder_open.obj"));
    let (s, _, t) = clean_and_build(&a);
    let cfg = SegmentConfig::default();
    let mut charts = Charts {
        face_chart: vec![0; s.faces.len()],
        count: 1,
    };
    let new = segment::split_chart(&a.mesh, &s, &t, &cfg, &mut charts, 0).unwrap();
    assert_eq!((new, charts.count), (1, 2));
    let n1 = charts.face_chart.iter().filter(|&&c| c == 1).count();
    let n0 = s.faces.len() - n1;
    assert!(
        n0 > s.faces.len() / 4 && n1 > s.faces.len() / 4,
        "unbalanced: {n0} / {n1}"
    );
    // Still edge-connected halves: relabelling by connectivity keeps two charts.
    assert_eq!(cut::connected_charts(&t.twin, &charts).count, 2);
    // The border crosses the cylinder: two axial cuts of its height (2) each, give or take
    // the triangulation's diagonals (a staircase is up to 1.4× longer), not a wandering path.
    let len: f64 = segment::chart_borders(&t.twin, &charts)
        .iter()
        .map(|&h| {
            let (a, b) = unfold::mesh::topology::endpoints(&s.faces, h);
            unfold::geom::norm(unfold::geom::sub(
                s.positions[a as usize],
                s.positions[b as usize],
            ))
        })
        .sum();
    assert!(len <= 2.0 * 2.0 * 1.5, "border length {len}");
}

/// xatlas 0.0.11 at default settings, measured by `benches/xatlas/baseline.sh`.
fn xatlas_baseline() -> serde_json::Value {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/xatlas/baseline.json");
    serde_json::from_slice(&std::fs::read(p).expect("baseline.json")).unwrap()
}

#[test]
fn fewer_charts_and_shorter_seams_than_xatlas_on_every_corpus_mesh() {
    let base = xatlas_baseline();
    let meshes = base["meshes"].as_object().unwrap();
    assert_eq!(meshes.len(), 8);
    for (name, xa) in meshes {
        let a = load(&corpus(&format!("{name}.obj")));
        let (s, t, _, _) = segment_and_cut(&a, &SegmentConfig::default());
        let sum = report::chart_summary(&a.mesh, &s, &t, &SegmentConfig::default()).unwrap();
        let xa_charts = xa["charts"].as_u64().unwrap() as usize;
        let xa_seam = xa["seams"]["seam_rel"].as_f64().unwrap();
        assert!(
            sum.charts <= xa_charts,
            "{name}: {} charts vs xatlas {xa_charts}",
            sum.charts
        );
        assert!(
            sum.seam_length_relative <= 0.9 * xa_seam,
            "{name}: seam {:.3} vs xatlas {xa_seam:.3}",
            sum.seam_length_relative
        );
        assert_eq!(sum.disk_charts, sum.charts);
    }
}

#[test]
fn a_flat_shaded_mesh_is_segmented_by_its_geometry_not_its_facets() {
    // A smooth sphere exported flat-shaded: three corners of its own per face, all with the
    // face's normal, so normals split across every edge. Seams there would make each
    // triangle a chart; the mesh must segment as it does without normals at all. The crate,
    // whose normals split only along its box edges, keeps those as seams.
    let smooth = unfold::mesh::primitives::cube_sphere(12, 0.0);
    let (mut positions, mut faces, mut normals) = (Vec::new(), Vec::new(), Vec::new());
    for f in &smooth.faces {
        let p = f.map(|v| smooth.positions[v as usize]);
        let n = unfold::geom::cross(unfold::geom::sub(p[1], p[0]), unfold::geom::sub(p[2], p[0]));
        let l = norm(n);
        let k = positions.len() as u32;
        for q in p {
            positions.push(q);
            normals.push(n.map(|c| (c / l) as f32));
        }
        faces.push([k, k + 1, k + 2]);
    }
    let mut flat = unfold::mesh::Mesh::from_triangles(positions, faces, "flat");
    flat.normals = Some(normals);
    let bare = unfold::mesh::Mesh {
        normals: None,
        ..flat.clone()
    };
    let asset = |mesh| asset_of("sphere.obj", mesh);
    let cfg = SegmentConfig::default();
    let (flat, bare) = (asset(flat), asset(bare));
    let (s, _, t) = clean_and_build(&flat);
    assert!(segment::flat_shaded(&flat.mesh, &s, &t));
    let (_, _, with_normals, _) = segment_and_cut(&flat, &cfg);
    let (_, _, without, _) = segment_and_cut(&bare, &cfg);
    assert_eq!(with_normals, without);
    assert!(with_normals.count < 20, "{} charts", with_normals.count);

    let crate_box = load(&samples_dir().join("crate.obj"));
    let (s, _, t) = clean_and_build(&crate_box);
    assert!(!segment::flat_shaded(&crate_box.mesh, &s, &t));
}
