//! Bad input through the real binary: one clear line naming the file and the problem, exit
//! code 1, no panic, nothing written.

use std::path::Path;

use crate::common::*;

/// Runs `unfold inspect` on `path` and checks the failure contract; returns stderr.
fn inspect_fails(path: &Path) -> String {
    let out = unfold(&["inspect", path.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(1), "{}: {stderr}", path.display());
    assert!(
        !stderr.contains("panicked"),
        "panic on {}: {stderr}",
        path.display()
    );
    assert_eq!(
        stderr.trim_end().lines().count(),
        1,
        "not one line: {stderr}"
    );
    let name = path.file_name().unwrap().to_string_lossy();
    assert!(
        stderr.contains(name.as_ref()),
        "error does not name {name}: {stderr}"
    );
    assert!(out.stdout.is_empty(), "partial report on stdout");
    stderr
}

fn write(dir: &Path, name: &str, bytes: impl AsRef<[u8]>) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

#[test]
fn missing_file() {
    let e = inspect_fails(Path::new("/nonexistent/nothing-here.obj"));
    assert!(e.contains("No such file"), "{e}");
    assert_eq!(e.matches("No such file").count(), 1, "reason repeated: {e}");
}

#[test]
fn unknown_extension() {
    let d = temp_dir("bad-ext");
    let e = inspect_fails(&write(&d, "mesh.stl", "solid x"));
    assert!(e.contains("unsupported mesh format"), "{e}");
}

#[test]
fn empty_files() {
    let d = temp_dir("bad-empty");
    let e = inspect_fails(&write(&d, "empty.obj", ""));
    assert!(e.contains("no triangles"), "{e}");
    let e = inspect_fails(&write(&d, "empty.gltf", ""));
    assert!(e.contains("invalid glTF"), "{e}");
    let e = inspect_fails(&write(&d, "empty.glb", ""));
    assert!(e.contains("invalid glTF"), "{e}");
}

#[test]
fn garbage_and_truncated_obj() {
    let d = temp_dir("bad-obj");
    let e = inspect_fails(&write(&d, "binary.obj", [0xffu8, 0xfe, 0x00, 0x80, 0x13]));
    assert!(e.contains("invalid UTF-8"), "{e}");
    let e = inspect_fails(&write(
        &d,
        "truncated.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1",
    ));
    assert!(
        e.contains("truncated.obj:4:") && e.contains("2 numbers"),
        "{e}"
    );
    let e = inspect_fails(&write(&d, "shortface.obj", "v 0 0 0\nv 1 0 0\nf 1 2\n"));
    assert!(
        e.contains("shortface.obj:3:") && e.contains("2 corners"),
        "{e}"
    );
    let e = inspect_fails(&write(&d, "notnum.obj", "v 0 zero 0\n"));
    assert!(e.contains("`zero` is not a number"), "{e}");
}

#[test]
fn obj_face_indices_out_of_range() {
    let d = temp_dir("bad-idx");
    let e = inspect_fails(&write(
        &d,
        "range.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n",
    ));
    assert!(
        e.contains("range.obj:4:") && e.contains("vertex 9") && e.contains("3 are defined"),
        "{e}"
    );
    let e = inspect_fails(&write(
        &d,
        "neg.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -4\n",
    ));
    assert!(e.contains("neg.obj:4:"), "{e}");
    let e = inspect_fails(&write(
        &d,
        "vt.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/2 3/1\n",
    ));
    assert!(e.contains("texture coordinate 2"), "{e}");
}

#[test]
fn nan_coordinates_error_or_drop_faces_when_configured() {
    let d = temp_dir("bad-nan");
    let text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv nan 0 1\nf 1 2 3\nf 1 3 4\n";
    let p = write(&d, "nan.obj", text);
    let e = inspect_fails(&p);
    assert!(e.contains("vertex 3") && e.contains("non-finite"), "{e}");
    let inf = write(&d, "inf.obj", text.replace("nan", "inf"));
    assert!(inspect_fails(&inf).contains("inf"));

    let cfg = write(&d, "drop.toml", "[cleanup]\nnon_finite = \"drop_faces\"\n");
    let out = unfold(&[
        "inspect",
        p.to_str().unwrap(),
        "--json",
        "--config",
        cfg.to_str().unwrap(),
    ]);
    assert_success(&out);
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(r["cleanup"]["non_finite_faces"], 1);
    assert_eq!(r["surface"]["faces"], 1);
}

#[test]
fn gltf_with_missing_bin() {
    let d = temp_dir("bad-bin");
    let doc = serde_json::json!({
        "asset": {"version": "2.0"},
        "buffers": [{"byteLength": 36, "uri": "gone.bin"}],
        "bufferViews": [{"buffer": 0, "byteLength": 36}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                       "min": [0,0,0], "max": [1,1,0]}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
        "nodes": [{"mesh": 0}], "scenes": [{"nodes": [0]}], "scene": 0
    });
    let e = inspect_fails(&write(&d, "nobin.gltf", doc.to_string()));
    assert!(e.contains("gone.bin"), "{e}");
}

#[test]
fn gltf_with_out_of_range_indices() {
    let d = temp_dir("bad-gidx");
    let doc = tiny_gltf(
        &[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        &[0, 1, 7],
    );
    let e = inspect_fails(&write(&d, "idx.gltf", doc));
    assert!(e.contains("index 7 is out of range"), "{e}");
}

#[test]
fn gltf_whose_accessor_overruns_its_buffer() {
    let d = temp_dir("bad-overrun");
    let mut doc: serde_json::Value = serde_json::from_str(&tiny_gltf(
        &[[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        &[0, 1, 2],
    ))
    .unwrap();
    doc["accessors"][0]["count"] = serde_json::json!(300);
    let e = inspect_fails(&write(&d, "overrun.gltf", doc.to_string()));
    assert!(e.contains("accessor 0"), "{e}");
}

#[test]
fn gltf_with_truncated_glb_and_bad_json() {
    let d = temp_dir("bad-glb");
    let e = inspect_fails(&write(
        &d,
        "short.glb",
        b"glTF\x02\x00\x00\x00\xff\x00\x00\x00",
    ));
    assert!(e.contains("short.glb"), "{e}");
    let e = inspect_fails(&write(
        &d,
        "broken.gltf",
        "{\"asset\": {\"version\": \"2.0\"}, \"meshes\": [",
    ));
    assert!(e.contains("invalid glTF"), "{e}");
}

#[test]
fn gltf_requiring_compression_is_refused_by_name() {
    let d = temp_dir("bad-draco");
    let mut doc: serde_json::Value = serde_json::from_str(&tiny_gltf(
        &[[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        &[0, 1, 2],
    ))
    .unwrap();
    doc["extensionsUsed"] = serde_json::json!(["KHR_draco_mesh_compression"]);
    doc["extensionsRequired"] = serde_json::json!(["KHR_draco_mesh_compression"]);
    let e = inspect_fails(&write(&d, "draco.gltf", doc.to_string()));
    assert!(e.contains("KHR_draco_mesh_compression"), "{e}");
}

#[test]
fn bad_config_names_file_line_and_key() {
    let d = temp_dir("bad-config");
    let cfg = write(
        &d,
        "typo.toml",
        "[cleanup]\nweld_tolerance = 1e-6\nweld_tolerence = 2\n",
    );
    let mesh = corpus("xatlas-edge-cases/cube.obj");
    let out = unfold(&[
        "inspect",
        mesh.to_str().unwrap(),
        "--config",
        cfg.to_str().unwrap(),
    ]);
    let e = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        e.contains("typo.toml:3:1") && e.contains("weld_tolerence"),
        "{e}"
    );
    let out = unfold(&[
        "inspect",
        mesh.to_str().unwrap(),
        "--config",
        "/nonexistent/c.toml",
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("c.toml"));
}

#[test]
fn unwritable_output_is_an_error_not_a_panic() {
    let a = load(&corpus("xatlas-edge-cases/cube.obj"));
    let id = unfold::mesh::OutputMesh::identity(&a.mesh);
    let e = unfold::mesh::write(
        Path::new("/nonexistent/dir/out.glb"),
        &a,
        &id,
        Default::default(),
    )
    .unwrap_err();
    assert!(e.to_string().contains("out.glb"), "{e}");
}
