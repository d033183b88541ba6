//! Packing 1000 charts into a 2048² atlas, and 8000 small ones into 1024²:
//! `cargo bench --bench pack`.
//!
//! The charts are star-shaped polygons (concave, like real charts) and rectangles of random
//! sizes over two orders of magnitude of area, so the packer does both hole filling and the
//! scale bisection it does on real meshes.

use unfold::pack::{ChartShape, PackConfig, pack};

fn main() {
    divan::main();
}

type Owned = (Vec<[f64; 2]>, Vec<[u32; 3]>, Vec<u32>);

fn charts(n: usize) -> Vec<Owned> {
    let mut s = 0x9e37_79b9_7f4a_7c15u64;
    let mut r = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..n)
        .map(|i| {
            let size = 0.1 + 3.0 * r() * r();
            if i % 3 == 0 {
                let (w, h) = (size * (0.3 + r()), size * (0.3 + r()));
                (
                    vec![[0.0, 0.0], [w, 0.0], [w, h], [0.0, h]],
                    vec![[0, 1, 2], [0, 2, 3]],
                    vec![0, 1, 2, 3],
                )
            } else {
                let k = 8 + (r() * 40.0) as u32;
                let mut uv = vec![[0.0, 0.0]];
                for j in 0..k {
                    let a = j as f64 / k as f64 * std::f64::consts::TAU;
                    let rad = size * (0.4 + 0.6 * r());
                    uv.push([rad * a.cos(), rad * a.sin()]);
                }
                let faces = (0..k).map(|j| [0, 1 + j, 1 + (j + 1) % k]).collect();
                (uv, faces, (1..=k).collect())
            }
        })
        .collect()
}

/// The packer's view of owned charts, at density 1.
fn shapes(owned: &[Owned]) -> Vec<ChartShape<'_>> {
    owned
        .iter()
        .map(|(uv, faces, boundary)| ChartShape {
            uv,
            faces,
            boundary,
            density: 1.0,
        })
        .collect()
}

#[divan::bench(sample_count = 5)]
fn pack_1000_charts_2048(b: divan::Bencher) {
    let owned = charts(1000);
    let shapes = shapes(&owned);
    let cfg = PackConfig {
        resolution: 2048,
        ..PackConfig::default()
    };
    b.bench(|| pack(&shapes, &cfg).expect("1000 charts fit 2048²"));
}

/// Many small charts on a small page (a scene of small parts): 8000 of the same shapes at
/// 1024², a few dozen texels each, where the searches are short and waking threads for them
/// cost more than they did.
#[divan::bench(sample_count = 3)]
fn pack_8000_small_charts_1024(b: divan::Bencher) {
    let owned = charts(8000);
    let shapes = shapes(&owned);
    b.bench(|| pack(&shapes, &PackConfig::default()).expect("8000 charts fit 1024²"));
}
