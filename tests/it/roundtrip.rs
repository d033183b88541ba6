//! Writers reproduce what loaders read: positions, indices and every existing attribute, per
//! face corner (vertex numbering may differ, what each corner carries may not).

use crate::common::*;
use unfold::mesh::{self, Mesh, OutputMesh, WriteOptions};

/// Per face corner: position, normal, UV sets and colour must match exactly.
fn assert_same_corners(a: &Mesh, b: &Mesh, what: &str) {
    assert_eq!(a.faces.len(), b.faces.len(), "{what}: face count");
    assert_eq!(a.uv_sets.len(), b.uv_sets.len(), "{what}: uv set count");
    assert_eq!(a.normals.is_some(), b.normals.is_some(), "{what}: normals");
    assert_eq!(a.colors.is_some(), b.colors.is_some(), "{what}: colours");
    for (f, (fa, fb)) in a.faces.iter().zip(&b.faces).enumerate() {
        for k in 0..3 {
            let (va, vb) = (fa[k] as usize, fb[k] as usize);
            assert_eq!(
                a.positions[va], b.positions[vb],
                "{what}: face {f} corner {k} position"
            );
            if let (Some(na), Some(nb)) = (&a.normals, &b.normals) {
                assert_eq!(na[va], nb[vb], "{what}: face {f} corner {k} normal");
            }
            for (sa, sb) in a.uv_sets.iter().zip(&b.uv_sets) {
                assert_eq!(sa[va], sb[vb], "{what}: face {f} corner {k} uv");
            }
            if let (Some(ca), Some(cb)) = (&a.colors, &b.colors) {
                assert_eq!(ca[va], cb[vb], "{what}: face {f} corner {k} colour");
            }
        }
    }
    assert_eq!(a.face_material, b.face_material, "{what}: materials");
}

/// Writes the asset back unchanged.
fn write_identity(path: &std::path::Path, a: &unfold::mesh::Asset) {
    mesh::write(
        path,
        a,
        &OutputMesh::identity(&a.mesh),
        WriteOptions::default(),
    )
    .unwrap();
}

#[test]
fn obj_to_obj_keeps_positions_indices_and_attributes() {
    let dir = temp_dir("obj-obj");
    for name in [
        "spot.obj",
        "suzanne.obj",
        "xatlas-edge-cases/cube.obj",
        "teapot.obj",
    ] {
        let a = load(&corpus(name));
        let out = dir.join("out.obj");
        write_identity(&out, &a);
        let b = load(&out);
        assert_same_corners(&a.mesh, &b.mesh, name);
        // The file's own position indexing is reproduced: same vertex count.
        assert_eq!(a.mesh.positions.len(), b.mesh.positions.len(), "{name}");
    }
}

#[test]
fn obj_text_round_trip_is_byte_stable() {
    // Writing what we read and reading it again gives the same file: a fixed point.
    let dir = temp_dir("obj-fixed");
    let a = load(&corpus("spot.obj"));
    let (p1, p2) = (dir.join("a.obj"), dir.join("b.obj"));
    write_identity(&p1, &a);
    let b = load(&p1);
    write_identity(&p2, &b);
    assert_eq!(std::fs::read(&p1).unwrap(), std::fs::read(&p2).unwrap());
}

#[test]
fn gltf_to_glb_keeps_geometry_attributes_and_embeds_textures() {
    let dir = temp_dir("gltf-glb");
    let a = load(&corpus("damaged-helmet/DamagedHelmet.gltf"));
    let out = dir.join("helmet.glb");
    write_identity(&out, &a);
    let b = load(&out);
    assert_same_corners(&a.mesh, &b.mesh, "helmet glb");
    assert_eq!(a.mesh.tangents.is_some(), b.mesh.tangents.is_some());
    let mesh::Origin::Gltf(src) = &b.origin else {
        panic!("glb is glTF")
    };
    // Materials untouched; every image now lives in the GLB's binary chunk.
    let mesh::Origin::Gltf(orig) = &a.origin else {
        panic!()
    };
    assert_eq!(src.json["materials"], orig.json["materials"]);
    assert_eq!(src.json["textures"], orig.json["textures"]);
    let images = src.json["images"].as_array().unwrap();
    assert_eq!(images.len(), 5);
    for img in images {
        assert!(img["uri"].is_null() && img["bufferView"].is_u64(), "{img}");
        assert_eq!(img["mimeType"], "image/jpeg");
    }
    // The embedded albedo is byte-identical to the source file.
    let view = &src.json["bufferViews"][images[0]["bufferView"].as_u64().unwrap() as usize];
    let (off, len) = (
        view["byteOffset"].as_u64().unwrap() as usize,
        view["byteLength"].as_u64().unwrap() as usize,
    );
    let albedo = std::fs::read(corpus("damaged-helmet/Default_albedo.jpg")).unwrap();
    assert_eq!(&src.buffers[0][off..off + len], &albedo[..]);
}

#[test]
fn gltf_to_gltf_in_another_folder_keeps_texture_references_valid() {
    let dir = temp_dir("gltf-gltf").join("nested/out");
    std::fs::create_dir_all(&dir).unwrap();
    let a = load(&corpus("damaged-helmet/DamagedHelmet.gltf"));
    let out = dir.join("helmet.gltf");
    write_identity(&out, &a);
    assert!(dir.join("helmet.bin").exists());
    let b = load(&out);
    assert_same_corners(&a.mesh, &b.mesh, "helmet gltf");
    let mesh::Origin::Gltf(src) = &b.origin else {
        panic!()
    };
    // The replaced vertex data is gone, not carried along: the binary stays the source's size
    // (give or take alignment), and every view is still referenced.
    let size = |p: std::path::PathBuf| std::fs::metadata(p).unwrap().len() as f64;
    let (old, new) = (
        size(corpus("damaged-helmet/DamagedHelmet.bin")),
        size(dir.join("helmet.bin")),
    );
    assert!(
        new <= old * 1.01,
        "{new} bytes of binary for a source of {old}"
    );
    assert_views_referenced(&src.json);
    for img in src.json["images"].as_array().unwrap() {
        let uri = img["uri"].as_str().unwrap();
        assert!(
            dir.join(uri).exists(),
            "{uri} does not resolve from the output folder"
        );
    }
}

/// Every buffer view of a written document is referenced by something (accessor, image).
fn assert_views_referenced(json: &serde_json::Value) {
    fn refs(v: &serde_json::Value, out: &mut Vec<u64>) {
        match v {
            serde_json::Value::Object(o) => {
                for (k, c) in o {
                    match c.as_u64() {
                        Some(i) if k == "bufferView" => out.push(i),
                        _ => refs(c, out),
                    }
                }
            }
            serde_json::Value::Array(a) => a.iter().for_each(|c| refs(c, out)),
            _ => {}
        }
    }
    let mut r = Vec::new();
    refs(json, &mut r);
    let views = json["bufferViews"].as_array().map_or(0, Vec::len) as u64;
    for i in 0..views {
        assert!(
            r.contains(&i),
            "buffer view {i} of {views} is referenced by nothing"
        );
    }
}

/// A new UV set with seams: one vertex per face corner (every edge a seam), UVs from positions.
fn split_everything(m: &Mesh) -> OutputMesh {
    let mut out = OutputMesh {
        vertex_source: Vec::new(),
        faces: Vec::new(),
        face_source: (0..m.faces.len() as u32).collect(),
        uv: Some(Vec::new()),
    };
    for f in &m.faces {
        let mut tri = [0u32; 3];
        for k in 0..3 {
            tri[k] = out.vertex_source.len() as u32;
            out.vertex_source.push(f[k]);
            let p = m.positions[f[k] as usize];
            out.uv
                .as_mut()
                .unwrap()
                .push([(p[0] as f32 + 2.0) / 4.0, (p[1] as f32 + 2.0) / 4.0]);
        }
        out.faces.push(tri);
    }
    out
}

#[test]
fn new_uvs_become_texcoord_0_and_originals_shift_with_their_materials() {
    let dir = temp_dir("gltf-newuv");
    let a = load(&corpus("damaged-helmet/DamagedHelmet.gltf"));
    let out_mesh = split_everything(&a.mesh);
    for keep in [false, true] {
        let out = dir.join(format!("helmet-{keep}.glb"));
        mesh::write(
            &out,
            &a,
            &out_mesh,
            WriteOptions {
                keep_original_uvs: keep,
            },
        )
        .unwrap();
        let b = load(&out);
        assert_eq!(
            b.mesh.positions.len(),
            a.mesh.faces.len() * 3,
            "seams duplicate vertices"
        );
        assert_eq!(b.mesh.uv_sets.len(), if keep { 2 } else { 1 });
        let uv = out_mesh.uv.as_ref().unwrap();
        for (f, tri) in b.mesh.faces.iter().enumerate() {
            for (k, &bv) in tri.iter().enumerate() {
                let (ov, bv) = (out_mesh.faces[f][k] as usize, bv as usize);
                let src = out_mesh.vertex_source[ov] as usize;
                assert_eq!(b.mesh.positions[bv], a.mesh.positions[src]);
                assert_eq!(
                    b.mesh.normals.as_ref().unwrap()[bv],
                    a.mesh.normals.as_ref().unwrap()[src]
                );
                // v is flipped on the way out and back in: allow one rounding of 1 - v.
                let got = b.mesh.uv_sets[0][bv];
                assert!((got[0] - uv[ov][0]).abs() < 1e-6 && (got[1] - uv[ov][1]).abs() < 1e-6);
                if keep {
                    assert_eq!(b.mesh.uv_sets[1][bv], a.mesh.uv_sets[0][src]);
                }
            }
        }
        let mesh::Origin::Gltf(src) = &b.origin else {
            panic!()
        };
        assert_views_referenced(&src.json);
        let mat = &src.json["materials"][0];
        let tc = mat["pbrMetallicRoughness"]["baseColorTexture"]["texCoord"]
            .as_u64()
            .unwrap_or(0);
        assert_eq!(tc, u64::from(keep), "material must follow the original UVs");
        assert_eq!(
            mat["normalTexture"]["texCoord"].as_u64().unwrap_or(0),
            u64::from(keep)
        );
    }
}

#[test]
fn obj_to_glb_and_back_keeps_corners() {
    let dir = temp_dir("obj-glb");
    let path = samples_dir().join("crate.obj");
    let a = load(&path);
    for ext in ["glb", "gltf"] {
        let out = dir.join(format!("crate.{ext}"));
        write_identity(&out, &a);
        let b = load(&out);
        assert_eq!(b.mesh.faces.len(), a.mesh.faces.len());
        for (fa, fb) in a.mesh.faces.iter().zip(&b.mesh.faces) {
            for k in 0..3 {
                let (va, vb) = (fa[k] as usize, fb[k] as usize);
                let pa = a.mesh.positions[va].map(|c| c as f32 as f64);
                assert_eq!(pa, b.mesh.positions[vb]);
                assert_eq!(
                    a.mesh.normals.as_ref().unwrap()[va],
                    b.mesh.normals.as_ref().unwrap()[vb]
                );
                let (ua, ub) = (a.mesh.uv_sets[0][va], b.mesh.uv_sets[0][vb]);
                assert!((ua[0] - ub[0]).abs() < 1e-6 && (ua[1] - ub[1]).abs() < 1e-6);
            }
        }
    }
}

#[test]
fn writes_are_atomic_and_leave_no_temporary_files() {
    let dir = temp_dir("atomic");
    let a = load(&corpus("cow.obj"));
    let out = dir.join("cow.glb");
    write_identity(&out, &a);
    write_identity(&out, &a);
    let names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, vec!["cow.glb".to_string()]);
}

#[test]
fn inconsistent_output_is_refused_without_writing() {
    let dir = temp_dir("refuse");
    let a = load(&corpus("cow.obj"));
    let mut bad = OutputMesh::identity(&a.mesh);
    bad.vertex_source[0] = u32::MAX;
    let out = dir.join("cow.obj");
    let e = mesh::write(&out, &a, &bad, WriteOptions::default()).unwrap_err();
    assert!(e.to_string().contains("cow.obj"), "{e}");
    assert!(!out.exists());
}
