//! Topology and cleanup on the shared corpus: the genus and boundary facts the later stages
//! rely on, and the promise that cleanup always yields a manifold surface.

use crate::common::*;
use unfold::mesh::clean::SetAsideReason;

#[test]
fn rocker_arm_is_one_closed_genus_1_component() {
    let (_, r, t) = clean_and_build(&load(&corpus("rocker-arm.obj")));
    assert_eq!(t.components.len(), 1);
    let c = &t.components[0];
    assert!(c.is_closed());
    assert_eq!((c.euler, c.genus), (0, 1));
    assert!(r.is_clean(), "{r:?}");
}

/// The corpus notes say "Euler characteristic −11". By the file's own indices it is −9; after
/// exact welding two pairs of coincident boundary vertices pinch boundary loops together and
/// give −11 (what weld-only tools such as trimesh report). Cleanup splits the two pinches
/// again: the beetle is one genus-0 surface with 11 holes (1136 boundary edges).
#[test]
fn beetle_alt_is_a_sphere_with_eleven_holes_and_two_pinches() {
    let a = load(&corpus("beetle-alt.obj"));
    let (_, r, t) = clean_and_build(&a);
    assert_eq!(unfold::mesh::topology::raw_euler(&a.mesh.faces).2, -9);
    assert_eq!(r.welded_vertices, 2);
    assert_eq!(r.welded_euler, -11);
    assert_eq!(r.split_vertices, 2, "both pinches must be split");
    assert_eq!(t.components.len(), 1);
    let c = &t.components[0];
    assert_eq!((c.euler, c.boundary_loops, c.genus), (-9, 11, 0));
    assert_eq!(c.boundary_edges, 1136);
}

#[test]
fn spot_and_cow_are_closed_genus_0() {
    for name in ["spot.obj", "cow.obj"] {
        let (_, _, t) = clean_and_build(&load(&corpus(name)));
        assert_eq!(t.components.len(), 1, "{name}");
        let c = &t.components[0];
        assert!(c.is_closed(), "{name}");
        assert_eq!((c.euler, c.genus), (2, 0), "{name}");
    }
}

#[test]
fn spot_uv_seams_are_welded_away() {
    // spot ships UVs: its OBJ vertices are split at UV seams, which must not become boundaries.
    let a = load(&corpus("spot.obj"));
    assert_eq!(a.mesh.uv_sets.len(), 1);
    let (s, r, _) = clean_and_build(&a);
    assert_eq!(s.positions.len(), 2930);
    assert_eq!(r.welded_vertices, 3225 - 2930);
}

#[test]
fn bunny_holes_are_boundary_loops() {
    let (_, _, t) = clean_and_build(&load(&corpus("stanford-bunny.obj")));
    let total_loops: usize = t.components.iter().map(|c| c.boundary_loops).sum();
    assert_eq!(total_loops, 5, "the scan's holes");
    let main = t.components.iter().max_by_key(|c| c.faces).unwrap();
    assert_eq!(main.genus, 0);
    assert_eq!(t.boundary_loop_count(), 5);
    // Every loop is closed and contiguous.
    let s = clean_and_build(&load(&corpus("stanford-bunny.obj"))).0;
    for k in 0..t.boundary_loop_count() {
        let lp = t.boundary_loop(k);
        for w in 0..lp.len() {
            let (_, b) = unfold::mesh::topology::endpoints(&s.faces, lp[w]);
            let (a, _) = unfold::mesh::topology::endpoints(&s.faces, lp[(w + 1) % lp.len()]);
            assert_eq!(a, b);
        }
    }
}

#[test]
fn every_corpus_mesh_cleans_to_a_manifold() {
    for p in all_corpus_meshes() {
        let a = load(&p);
        let (s, r, t) = clean_and_build(&a);
        // Every input face is accounted for: in the surface or set aside, never both.
        assert_eq!(
            s.faces.len() + r.set_aside.len(),
            a.mesh.faces.len(),
            "{}",
            p.display()
        );
        let mut seen = vec![false; a.mesh.faces.len()];
        for &f in s
            .face_source
            .iter()
            .chain(r.set_aside.iter().map(|x| &x.face))
        {
            assert!(
                !std::mem::replace(&mut seen[f as usize], true),
                "{}: face {f} twice",
                p.display()
            );
        }
        for c in &t.components {
            assert_eq!(
                c.euler,
                2 - 2 * c.genus - c.boundary_loops as i64,
                "{}",
                p.display()
            );
            assert!(c.genus >= 0, "{}", p.display());
        }
    }
}

#[test]
fn xatlas_edge_cases_come_out_clean() {
    let case = |n: &str| {
        let a = load(&corpus(&format!("xatlas-edge-cases/{n}")));
        let (s, r, t) = clean_and_build(&a);
        (a, s, r, t)
    };
    let reasons = |r: &unfold::mesh::clean::CleanupReport| {
        r.set_aside.iter().map(|x| x.reason).collect::<Vec<_>>()
    };

    // Two vertices at one position: the second face collapses onto an edge; its host is the
    // surviving face.
    for n in ["degenerate_edge.obj", "zero_length_edge.obj"] {
        let (_, s, r, t) = case(n);
        assert_eq!(reasons(&r), vec![SetAsideReason::CollapsedEdge], "{n}");
        assert_eq!(r.set_aside[0].host, Some(0), "{n}");
        assert_eq!(s.faces.len(), 1, "{n}");
        assert!(t.components[0].is_disk(), "{n}");
    }

    // A lone collinear triangle: set aside, nothing left, and that is not an error.
    let (_, s, r, t) = case("zero_area_face.obj");
    assert_eq!(reasons(&r), vec![SetAsideReason::ZeroArea]);
    assert_eq!(r.set_aside[0].host, None);
    assert!(s.faces.is_empty() && t.components.is_empty());

    // A plane written twice with opposite winding: the back copy is a layer of its own, a
    // second disk on vertices of its own at the same places, and nothing is set aside.
    let (_, s, r, t) = case("double_sided.obj");
    assert!(r.set_aside.is_empty());
    assert_eq!((r.double_sided_faces, r.split_vertices), (2, 0));
    assert_eq!((s.faces.len(), s.positions.len()), (4, 8));
    assert_eq!(t.components.len(), 2);
    assert!(t.components.iter().all(|c| c.is_disk()));

    // Two faces meeting along an edge whose vertices are duplicated: welding joins them.
    let (_, s, r, t) = case("duplicate_edge.obj");
    assert!(r.set_aside.is_empty());
    assert_eq!(r.welded_vertices, 2);
    assert_eq!(s.faces.len(), 2);
    assert_eq!(t.components.len(), 1);
    assert!(t.components[0].is_disk());

    // The cube: 24 OBJ vertices (split by UV and normal) weld to 8; closed genus 0.
    let (_, s, _, t) = case("cube.obj");
    assert_eq!(s.positions.len(), 8);
    assert_eq!((t.components.len(), t.components[0].euler), (1, 2));

    // The gazebo: many small closed parts.
    let (_, _, r, t) = case("gazebo.obj");
    assert!(r.set_aside.is_empty());
    assert!(t.components.len() > 50);
    assert!(t.components.iter().all(|c| c.genus == 0));
}

#[test]
fn damaged_helmet_loads_with_uvs_normals_and_textures() {
    let path = corpus("damaged-helmet/DamagedHelmet.gltf");
    let a = load(&path);
    let m = &a.mesh;
    assert_eq!(m.faces.len(), 15452);
    assert_eq!(m.uv_sets.len(), 1);
    assert!(m.normals.is_some());
    // UVs are inside the texture (the file's v range 1.0..2.0 flips to -1.0..0.0, as glTF v is
    // downwards; the texture repeats, so only the span matters).
    let (lo, hi) = m.uv_sets[0]
        .iter()
        .fold((f32::MAX, f32::MIN), |(lo, hi), t| {
            (lo.min(t[0]), hi.max(t[0]))
        });
    assert!(lo >= 0.0 && hi <= 1.0, "u in [{lo}, {hi}]");
    let unfold::mesh::Origin::Gltf(src) = &a.origin else {
        panic!("helmet is glTF");
    };
    let images = src.json["images"].as_array().expect("images");
    assert_eq!(images.len(), 5);
    for img in images {
        let uri = img["uri"].as_str().expect("external image");
        assert!(
            path.parent().unwrap().join(uri).exists(),
            "{uri} referenced but missing"
        );
    }
    // The node's 90° rotation about X is applied: file y becomes world z, file z world −y.
    let (lo, hi) = m.bounds().unwrap();
    assert!(
        (lo[2] - -1.187155).abs() < 1e-5 && (hi[2] - 0.812845).abs() < 1e-5,
        "{lo:?} {hi:?}"
    );
    assert!(
        (lo[1] - -0.900974).abs() < 1e-5 && (hi[1] - 0.900995).abs() < 1e-5,
        "{lo:?} {hi:?}"
    );
    let (_, _, t) = clean_and_build(&a);
    assert!(!t.components.is_empty());
}
