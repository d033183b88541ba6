//! The committed samples match their generator, and each has the topology it is there for.

use crate::common::*;
use unfold::mesh::{self, OutputMesh, primitives};

#[test]
fn samples_match_their_generator() {
    let dir = temp_dir("samples");
    for s in primitives::samples(false) {
        let path = dir.join(s.file);
        let asset = asset_of(path.clone(), s.mesh);
        mesh::write(
            &path,
            &asset,
            &OutputMesh::identity(&asset.mesh),
            Default::default(),
        )
        .unwrap();
        let committed = samples_dir().join(s.file);
        assert!(
            std::fs::read(&committed).unwrap() == std::fs::read(&path).unwrap(),
            "samples/{} drifted from its generator: run `cargo run --release -- samples`",
            s.file
        );
    }
}

#[test]
fn samples_have_the_topology_they_promise() {
    let root = samples_dir();
    // (file, components, closed?, boundary loops, genus)
    let expect = [
        ("torus.obj", 1, true, 0, 1),
        ("genus2.obj", 1, true, 0, 2),
        ("cylinder_open.obj", 1, false, 2, 0),
        ("bumpy_sphere_low.obj", 1, true, 0, 0),
        ("crate.obj", 1, true, 0, 0),
    ];
    for (file, comps, closed, loops, genus) in expect {
        let a = load(&root.join(file));
        let (_, r, t) = clean_and_build(&a);
        assert!(r.set_aside.is_empty(), "{file}: {:?}", r.set_aside);
        assert_eq!(t.components.len(), comps, "{file}");
        let c = &t.components[0];
        assert_eq!(c.is_closed(), closed, "{file}");
        assert_eq!(c.boundary_loops, loops, "{file}");
        assert_eq!(c.genus, genus, "{file}");
    }
}

#[test]
fn high_poly_sphere_is_about_100k_closed_faces() {
    let m = primitives::cube_sphere(91, 0.04);
    assert!(
        (95_000..=105_000).contains(&m.faces.len()),
        "{}",
        m.faces.len()
    );
    let asset = asset_of("high.obj", m);
    let (_, r, t) = clean_and_build(&asset);
    assert!(r.is_clean());
    assert_eq!((t.components.len(), t.components[0].genus), (1, 0));
    assert!(t.components[0].is_closed());
}

#[test]
fn crate_has_hard_edges_welded_into_one_closed_box() {
    let a = load(&samples_dir().join("crate.obj"));
    // Box edges carry one vertex per side normal: welding merges them.
    let (s, r, _) = clean_and_build(&a);
    assert!(r.welded_vertices > 0);
    assert!(s.positions.len() < a.mesh.positions.len());
    let normals = a.mesh.normals.as_ref().unwrap();
    for f in &a.mesh.faces {
        let n = normals[f[0] as usize];
        assert!(
            f.iter().all(|&v| normals[v as usize] == n),
            "a face mixes side normals"
        );
    }
}
