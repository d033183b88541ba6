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
                .map(|(p, f, bl)| {
                    unfold::param::lscm::lscm(p, f, bl, true)
                        .expect("solves")
                        .len()
                })
                .sum::<usize>()
        });
}

/// A scene of many small parts (a kitbash, foliage, bolts): 4000 separate boxes of
/// varied sizes, 48k faces, about 8000 charts. Merging visited every chart border per merge,
/// so this grew with the square of the parts (16k charts took 9 s).
#[divan::bench(sample_count = 10)]
fn segment_4000_parts(b: divan::Bencher) {
    let (mut positions, mut faces) = (Vec::new(), Vec::new());
    for k in 0..4000u32 {
        let h = |s: u32| ((k.wrapping_mul(2654435761).wrapping_add(s)) % 1000) as f64 / 1000.0;
        let part = primitives::crate_box([0.2 + 1.8 * h(1), 0.2 + 1.8 * h(2), 0.2 + 1.8 * h(3)], 1);
        let base = positions.len() as u32;
        let at = [
            (k % 20) as f64 * 3.0,
            (k / 20 % 20) as f64 * 3.0,
            (k / 400) as f64 * 3.0,
        ];
        positions.extend(
            part.positions
                .iter()
                .map(|p| [p[0] + at[0], p[1] + at[1], p[2] + at[2]]),
        );
        faces.extend(part.faces.iter().map(|f| f.map(|v| v + base)));
    }
    let m = unfold::mesh::Mesh::from_triangles(positions, faces, "parts");
    let (s, _) = clean(&m, &CleanConfig::default()).expect("parts clean");
    let t = Topology::build(&s.faces, s.positions.len()).expect("manifold");
    let cfg = SegmentConfig::default();
    b.counter(divan::counter::ItemsCount::new(s.faces.len()))
        .bench(|| segment(&m, &s, &t, &cfg));
}
