#!/usr/bin/env bash
# Meshes the corpus does not have: the ~140 data meshes of CGAL's demos (Debian's
# libcgal-demo package: scans, CAD parts, remeshed animals, tiny polyhedra, quad and polygon
# meshes), unwrapped with default settings and checked by ../shared/tools/atlas_eval.py.
#
#   benches/cgal.sh [OUT_DIR]
#
# Fetches the package into ~/.cache/unfold-cgal once (apt-get download, no install) and
# converts its OFF/PLY meshes to OBJ with the evaluation venv's trimesh (the venv is made by
# ../shared/tools/setup_eval_env.sh when missing). Prints every mesh whose unwrap failed, whose
# output atlas_eval finds invalid (flipped or overlapping faces, padding violations, non-disk
# charts, UVs out of bounds) or that took the mean-value fallback, then medians and the
# slowest meshes. Exits non-zero when any unwrap failed or any output is invalid.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/.." && pwd)
tools=$root/../shared/tools
cache=$HOME/.cache/unfold-cgal
out=${1:-$(mktemp -d)}
source "$root/benches/eval_env.sh"
if [ ! -d "$cache/obj" ]; then
    mkdir -p "$cache/pkg"
    (cd "$cache/pkg" && apt-get download libcgal-demo > /dev/null 2>&1) \
        || { apt-get update -qq && (cd "$cache/pkg" && apt-get download libcgal-demo > /dev/null); }
    dpkg-deb -x "$cache"/pkg/libcgal-demo_*.deb "$cache/pkg/x"
    tar xzf "$cache/pkg/x/usr/share/doc/libcgal-dev/data.tar.gz" -C "$cache/pkg" data/meshes
    mkdir -p "$cache/obj.part"
    "$py" - "$cache/pkg/data/meshes" "$cache/obj.part" <<'EOF'
import glob, os, sys
import trimesh
src, dst = sys.argv[1:3]
for f in sorted(glob.glob(os.path.join(src, "*"))):
    if not f.lower().endswith((".off", ".ply", ".obj")):
        continue
    name = os.path.splitext(os.path.basename(f))[0]
    try:
        m = trimesh.load(f, process=False, force="mesh")
    except Exception as e:  # a few files trimesh cannot read (polygon soups with colours)
        print(f"skipped {name}: {type(e).__name__}", file=sys.stderr)
        continue
    if len(m.faces) == 0 or len(m.faces) > 300_000:
        continue
    with open(os.path.join(dst, name + ".obj"), "w") as o:
        o.writelines("v %.9g %.9g %.9g\n" % tuple(v) for v in m.vertices)
        o.writelines("f %d %d %d\n" % tuple(t + 1) for t in m.faces)
EOF
    mv "$cache/obj.part" "$cache/obj"
fi
(cd "$root" && cargo build --release --quiet)
bin=$root/target/release/unfold
mkdir -p "$out"
for mesh in "$cache"/obj/*.obj; do
    name=$(basename "$mesh" .obj)
    (
        rc=0
        start=$(date +%s%N)
        "$bin" unwrap "$mesh" -o "$out/$name.obj" --report "$out/$name.json" \
            > /dev/null 2> "$out/$name.err" || rc=$?
        ms=$(( ($(date +%s%N) - start) / 1000000 ))
        if [ $rc = 0 ]; then
            "$py" "$tools/atlas_eval.py" "$mesh" "$out/$name.obj" --json "$out/$name.eval.json" \
                > /dev/null 2>> "$out/$name.err" || rc=$?
        fi
        echo "$name $rc $ms" > "$out/$name.status"
    ) &
    while [ "$(jobs -r | wc -l)" -ge 2 ]; do sleep 0.1; done
done
wait
"$py" - "$out" <<'EOF'
import glob, json, os, statistics, sys
out = sys.argv[1]
rows, bad = [], 0
for s in sorted(glob.glob(os.path.join(out, "*.status"))):
    name, rc, ms = open(s).read().split()
    if rc != "0":
        bad += 1
        err = open(os.path.join(out, name + ".err")).read().strip().splitlines()
        print(f"FAILED {name}: {err[-1] if err else 'exit ' + rc}")
        continue
    e = json.load(open(os.path.join(out, name + ".eval.json")))
    r = json.load(open(os.path.join(out, name + ".json")))
    wrong = {k: e[k] for k in ("flipped_faces", "overlapping_faces", "padding_violations",
                               "non_disk_charts", "out_of_bounds_uvs") if e.get(k)}
    if wrong:
        bad += 1
        print(f"INVALID {name}: {wrong}")
    if r["fallback_charts"]:
        print(f"fallback {name}: {r['fallback_charts']} chart(s)")
    rows.append((name, r["surface"]["faces"], e["charts"], e["utilization"],
                 e["stretch_l2_per_chart"], e["conformal_mean"], int(ms)))
print(f"{len(rows)} meshes unwrapped and valid, {bad} failed or invalid")
if rows:
    med = lambda k: statistics.median(x[k] for x in rows)
    print(f"median: per-chart L2 stretch {med(4):.4f}, conformal {med(5):.4f}, "
          f"utilization {med(3):.3f}, {med(6):.0f} ms")
    for x in sorted(rows, key=lambda x: -x[4])[:3]:
        print(f"most stretched: {x[0]} ({x[1]} faces, {x[2]} charts) L2 {x[4]:.4f}")
    for x in sorted(rows, key=lambda x: -x[6])[:3]:
        print(f"slowest: {x[0]} ({x[1]} faces) {x[6]} ms")
sys.exit(1 if bad else 0)
EOF
