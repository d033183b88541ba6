//! Foundation benches: loading, cleanup and topology on corpus-sized meshes.
//!
//! `cargo bench --bench foundation`. Corpus meshes come from `UNFOLD_MESHES` or
//! `../shared/meshes`; synthetic ones from `mesh::primitives`, so the bench runs anywhere.

use std::path::PathBuf;

use unfold::mesh::clean::{CleanConfig, clean};
use unfold::mesh::topology::Topology;
use unfold::mesh::{self, primitives};

fn main() {
    divan::main();
}

fn corpus(name: &str) -> Option<PathBuf> {
    let dir = std::env::var_os("UNFOLD_MESHES")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/meshes"));
    let p = dir.join(name);
    p.exists().then_some(p)
}

#[divan::bench(sample_count = 10)]
fn load_bunny_obj(b: divan::Bencher) {
    let Some(p) = corpus("stanford-bunny.obj") else {
        return;
    };
    b.bench(|| mesh::load(&p).expect("bunny loads"));
}

#[divan::bench(sample_count = 10)]
fn load_helmet_gltf(b: divan::Bencher) {
    let Some(p) = corpus("damaged-helmet/DamagedHelmet.gltf") else {
        return;
    };
    b.bench(|| mesh::load(&p).expect("helmet loads"));
}

#[divan::bench(sample_count = 10, args = [30, 91])]
fn clean_and_topology_sphere(b: divan::Bencher, n: u32) {
    let m = primitives::cube_sphere(n, 0.04);
    b.counter(divan::counter::ItemsCount::new(m.faces.len()))
        .bench(|| {
            let (s, _) = clean(&m, &CleanConfig::default()).expect("sphere cleans");
            Topology::build(&s.faces, s.positions.len()).expect("manifold")
        });
}

#[divan::bench(sample_count = 10)]
fn clean_and_topology_bunny(b: divan::Bencher) {
    let Some(p) = corpus("stanford-bunny.obj") else {
        return;
    };
    let a = mesh::load(&p).expect("bunny loads");
    b.bench(|| {
        let (s, _) = clean(&a.mesh, &CleanConfig::default()).expect("bunny cleans");
        Topology::build(&s.faces, s.positions.len()).expect("manifold")
    });
}

/// Writing an unwrapped-sized OBJ: the bunny with a UV per vertex (its positions' x and y),
/// so positions, texture coordinates and faces are all formatted, into the system's temp
/// folder.
#[divan::bench(sample_count = 10)]
fn write_bunny_obj(b: divan::Bencher) {
    let Some(p) = corpus("stanford-bunny.obj") else {
        return;
    };
    let a = mesh::load(&p).expect("bunny loads");
    let mut out = mesh::OutputMesh::identity(&a.mesh);
    out.uv = Some(
        a.mesh
            .positions
            .iter()
            .map(|q| [q[0] as f32, q[1] as f32])
            .collect(),
    );
    let dst = std::env::temp_dir().join(format!("unfold-bench-{}.obj", std::process::id()));
    b.bench(|| mesh::write(&dst, &a, &out, mesh::WriteOptions::default()).expect("written"));
    let _ = std::fs::remove_file(&dst);
}
