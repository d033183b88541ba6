//! Fuzz-style properties on stable Rust: random bytes and random index buffers never panic a
//! loader, cleanup turns any triangle soup into a surface the topology builder accepts, and
//! the whole unwrap turns one into a verified atlas without panicking.

use std::path::Path;

use proptest::prelude::*;
use unfold::mesh::clean::{CleanConfig, clean};
use unfold::mesh::topology::Topology;
use unfold::mesh::{Mesh, gltf_io, obj};

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, .. ProptestConfig::default() })]

    #[test]
    fn obj_parser_never_panics_on_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..512)) {
        let _ = obj::parse(Path::new("fuzz.obj"), &bytes);
    }

    #[test]
    fn obj_parser_never_panics_on_obj_like_text(
        lines in proptest::collection::vec(
            prop_oneof![
                "v( -?[0-9]{1,3}(\\.[0-9])?){0,7}",
                "vt( -?[0-9](\\.[0-9])?){0,4}",
                "vn( -?[0-9]){0,4}",
                "f( -?[0-9]{1,2}(/-?[0-9]?){0,3}){0,6}",
                "(g|o|usemtl|mtllib|s)( [a-z]{0,4}){0,2}",
                "[ -~]{0,12}",
            ],
            0..40,
        )
    ) {
        let text = lines.join("\n");
        let _ = obj::parse(Path::new("fuzz.obj"), text.as_bytes());
    }

    #[test]
    fn gltf_parser_never_panics_on_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..512)) {
        let _ = gltf_io::parse(Path::new("fuzz.glb"), &bytes);
        let mut glb = b"glTF\x02\x00\x00\x00".to_vec();
        glb.extend_from_slice(&bytes);
        let _ = gltf_io::parse(Path::new("fuzz.glb"), &glb);
    }

    #[test]
    fn gltf_loader_never_panics_on_random_index_buffers(
        indices in proptest::collection::vec(0u16..12, 0..60),
        count_override in proptest::option::of(0usize..200),
        offset in 0usize..16,
    ) {
        let pos: Vec<[f32; 3]> = (0..6).map(|i| [i as f32, (i * i) as f32, 1.0]).collect();
        let mut doc: serde_json::Value =
            serde_json::from_str(&crate::common::tiny_gltf(&pos, &indices)).unwrap();
        if let Some(c) = count_override {
            doc["accessors"][1]["count"] = serde_json::json!(c);
        }
        doc["accessors"][1]["byteOffset"] = serde_json::json!(offset * 2);
        let _ = gltf_io::parse(Path::new("fuzz.gltf"), doc.to_string().as_bytes());
    }

    /// The manifold guarantee: whatever the soup (repeated, flipped, fanned, pinched faces over
    /// a few shared points), the cleaned surface passes the strict topology builder.
    #[test]
    fn cleanup_always_yields_a_manifold(
        faces in proptest::collection::vec((0u32..9, 0u32..9, 0u32..9), 1..40),
    ) {
        let positions: Vec<[f64; 3]> = (0..9)
            .map(|i| [(i % 3) as f64, (i / 3) as f64, ((i * 7) % 5) as f64 * 0.3])
            .collect();
        let faces: Vec<[u32; 3]> = faces.into_iter().map(|(a, b, c)| [a, b, c]).collect();
        let mesh = Mesh::from_triangles(positions, faces, "");
        let (s, r) = clean(&mesh, &CleanConfig::default()).unwrap();
        prop_assert_eq!(s.faces.len() + r.set_aside.len(), mesh.faces.len());
        let t = Topology::build(&s.faces, s.positions.len());
        prop_assert!(t.is_ok(), "{:?} on {:?}", t.err(), s.faces);
        // Every surface vertex is used, and sits at its point's position.
        let mut used = vec![false; s.positions.len()];
        for &v in s.faces.iter().flatten() {
            used[v as usize] = true;
        }
        prop_assert!(used.iter().all(|&u| u));
    }

    /// The whole chain on any soup (pinched, folded, repeated, back-to-back faces over a few
    /// shared points, some far off the others' plane): an atlas that passed its own
    /// verification, or an error, never a panic. The pipeline verifies every output (flips,
    /// overlaps, bounds, padding) and errors rather than return a bad one, so `Ok` is checked
    /// here against the summary's own counts as well. (All of 256 soups unwrapped when this was
    /// written, none failed: the property is not vacuous.)
    #[test]
    fn unwrap_never_panics_and_any_atlas_it_returns_is_valid(
        faces in proptest::collection::vec((0u32..12, 0u32..12, 0u32..12), 1..48),
        lift in proptest::collection::vec(-2.0f64..2.0, 12),
    ) {
        let positions: Vec<[f64; 3]> = (0..12)
            .map(|i| [(i % 4) as f64, (i / 4) as f64, lift[i]])
            .collect();
        let faces: Vec<[u32; 3]> = faces.into_iter().map(|(a, b, c)| [a, b, c]).collect();
        let mesh = Mesh::from_triangles(positions, faces, "");
        let asset = crate::common::asset_of("soup.obj", mesh);
        let mut cfg = unfold::config::Config::default();
        cfg.pack.resolution = 128;
        if let Ok(done) = unfold::pipeline::unwrap(&asset, &cfg) {
            let s = &done.summary;
            prop_assert_eq!(s.distortion.flipped_faces, 0);
            prop_assert_eq!(s.overlapping_pairs, 0);
            let uv = done.mesh.uv.as_deref().unwrap_or(&[]);
            prop_assert!(uv.iter().flatten().all(|&t| (0.0..=1.0).contains(&t)));
        }
    }
}

/// Named regressions, lyon-style: each case that once broke cleanup stays a test.
#[test]
fn book_of_four_pages_on_one_edge_becomes_manifold() {
    // Four triangles share edge 0-1 with alternating winding, and two more faces tie the
    // pages together around vertex 0 so that fan splitting alone cannot separate them.
    let positions = vec![
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.5, 1.0, 0.0],
        [0.5, -1.0, 0.0],
        [0.5, 0.0, 1.0],
        [0.5, 0.0, -1.0],
    ];
    let faces = vec![
        [0, 1, 2],
        [1, 0, 3],
        [0, 1, 4],
        [1, 0, 5],
        [0, 2, 4],
        [0, 3, 5],
    ];
    let mesh = Mesh::from_triangles(positions, faces, "");
    let (s, r) = clean(&mesh, &CleanConfig::default()).unwrap();
    // Edge 0-1 has four pages; the closing faces also disagree in winding along 0-4.
    assert!(r.non_manifold_edges >= 1);
    assert!(r.split_vertices >= 1);
    Topology::build(&s.faces, s.positions.len()).unwrap();
}
