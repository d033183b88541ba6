//! Command-line behaviour that scripts depend on.

use std::path::Path;

use crate::common::*;

#[test]
fn inspect_json_is_stable_and_complete() {
    let p = corpus("rocker-arm.obj");
    let out = unfold(&["inspect", p.to_str().unwrap(), "--json"]);
    assert_eq!(out.status.code(), Some(0));
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(r["schema_version"], 2);
    assert_eq!(r["format"], "obj");
    assert_eq!(r["input"]["faces"], 20088);
    assert_eq!(r["surface"]["genus"], 1);
    assert_eq!(r["components"][0]["genus"], 1);
    assert_eq!(r["components"][0]["closed"], true);
    for key in [
        "welded_vertices",
        "non_manifold_edges",
        "split_vertices",
        "set_aside",
        "welded_euler",
    ] {
        assert!(!r["cleanup"][key].is_null(), "cleanup.{key} missing");
    }
    // Same input, same bytes.
    let again = unfold(&["inspect", p.to_str().unwrap(), "--json"]);
    assert_eq!(out.stdout, again.stdout);
}

#[test]
fn inspect_text_reports_components_and_cleanup() {
    let p = corpus("xatlas-edge-cases/double_sided.obj");
    let out = unfold(&["inspect", p.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0));
    let s = String::from_utf8(out.stdout).unwrap();
    assert!(s.contains("2 double-sided"), "{s}");
    assert!(s.contains("genus = 0"), "{s}");
    // Material names, the keys [pack] material_density takes.
    let p = corpus("damaged-helmet/DamagedHelmet.gltf");
    let out = unfold(&["inspect", p.to_str().unwrap()]);
    let s = String::from_utf8(out.stdout).unwrap();
    assert!(s.contains("1 material(s) (\"Material_MR\")"), "{s}");
    let out = unfold(&["inspect", p.to_str().unwrap(), "--json"]);
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(
        r["input"]["material_names"],
        serde_json::json!(["Material_MR"])
    );
}

#[test]
fn usage_errors_exit_2() {
    let out = unfold(&["inspect"]);
    assert_eq!(out.status.code(), Some(2));
    let out = unfold(&["frobnicate"]);
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn samples_command_writes_every_sample() {
    let d = temp_dir("cli-samples");
    let out = unfold(&["samples", "--out", d.to_str().unwrap()]);
    assert_success(&out);
    for f in [
        "torus.obj",
        "genus2.obj",
        "cylinder_open.obj",
        "bumpy_sphere_low.obj",
        "crate.obj",
    ] {
        assert!(d.join(f).exists(), "{f}");
    }
    assert!(!d.join("bumpy_sphere_high.obj").exists());
}

#[test]
fn unwrap_warns_about_what_cleanup_worked_around_and_reports_it() {
    let dir = temp_dir("cli-warnings");
    let run = |input: &Path| {
        let (o, _, json) = unwrap_with_report(input, &dir);
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        (err, json["warnings"].as_array().expect("warnings").len())
    };
    let (err, n) = run(&corpus("xatlas-edge-cases/zero_area_face.obj"));
    assert_eq!(n, 1, "{err}");
    assert!(
        err.contains("warning:")
            && err.contains("zero_area_face.obj")
            && err.contains("degenerate"),
        "{err}"
    );
    let torus = samples_dir().join("torus.obj");
    let (err, n) = run(&torus);
    assert_eq!(n, 0, "{err}");
    assert!(!err.contains("warning:"), "{err}");
}
