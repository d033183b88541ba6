//! Segmentation, cutting and flattening on a 100k-face mesh: `cargo bench --bench segment`.

use unfold::cut::cut;
use unfold::mesh::clean::{CleanConfig, clean};
use unfold::mesh::primitives;
use unfold::mesh::topology::Topology;
use unfold::segment::{SegmentConfig, segment};

fn main() {
    divan::main();
}

#[divan::bench(sample_count = 10)]
fn segment_and_cut_100k(b: divan::Bencher) {
    let m = primitives::cube_sphere(91, 0.04);
    let (s, _) = clean(&m, &CleanConfig::default()).expect("sphere cleans");
    let t = Topology::build(&s.faces, s.positions.len()).expect("manifold");
    let cfg = SegmentConfig::default();
    b.counter(divan::counter::ItemsCount::new(s.faces.len()))
        .bench(|| {
            let charts = segment(&m, &s, &t, &cfg);
            cut(&s, &t, &charts).expect("disks")
        });
}

#[divan::bench(sample_count = 10)]
fn segment_only_100k(b: divan::Bencher) {
    let m = primitives::cube_sphere(91, 0.04);
    let (s, _) = clean(&m, &CleanConfig::default()).expect("sphere cleans");
    let t = Topology::build(&s.faces, s.positions.len()).expect("manifold");
    let cfg = SegmentConfig::default();
    b.bench(|| segment(&m, &s, &t, &cfg));
}

#[divan::bench(sample_count = 10)]
fn flatten_100k(b: divan::Bencher) {
    let m = primitives::cube_sphere(91, 0.04);
    let (s, _) = clean(&m, &CleanConfig::default()).expect("sphere cleans");
    let t = Topology::build(&s.faces, s.positions.len()).expect("manifold");
    let cfg = SegmentConfig::default();
    let charts = segment(&m, &s, &t, &cfg);
    b.counter(divan::counter::ItemsCount::new(s.faces.len()))
        .bench(|| {
            unfold::param::flatten(&m, &s, &t, &charts, &cfg, &Default::default())
                .expect("flattens")
        });
}

#[divan::bench(sample_count = 10)]
fn lscm_only_100k(b: divan::Bencher) {
    let m = primitives::cube_sphere(91, 0.04);
    let (s, _) = clean(&m, &CleanConfig::default()).expect("sphere cleans");
    let t = Topology::build(&s.faces, s.positions.len()).expect("manifold");
    let cfg = SegmentConfig::default();
    let c = cut(&s, &t, &segment(&m, &s, &t, &cfg)).expect("disks");
    let inputs: Vec<_> = c
        .charts
        .iter()
        .map(|ch| {
            (
                unfold::param::chart_positions(&s, ch),
                ch.faces.clone(),
                ch.boundary.clone(),
            )
        })
        .collect();
    b.counter(divan::counter::ItemsCount::new(s.faces.len()))
        .bench(|| {
            inputs
                .iter()
                .map(|(p, f, bl)| unfold::param::lscm::lscm(p, f, bl).expect("solves").len())
                .sum::<usize>()
        });
}
