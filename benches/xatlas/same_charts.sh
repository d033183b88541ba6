#!/usr/bin/env bash
# Packers compared on the same charts: each corpus mesh unwrapped by unfold, then its charts
# packed again by xatlas's packer (PyPI, brute force) and by the uvunwrap crate's (0.3,
# `--keep-uvs`), all judged by ../shared/tools/atlas_eval.py at the same resolution and
# padding. Whole-pipeline comparisons mix segmentation into packing; this one holds the
# charts fixed, so the figures differ by the packer alone.
#
#   benches/xatlas/same_charts.sh [RESOLUTION] [PADDING]
#
# Neither packer makes a square page, so their utilization is taken over the square of their
# page's longer side (covered texels / max(W, H)²), the page a square atlas would need.
# uvunwrap's example is built once into ~/.cache/unfold-uvunwrap from crates.io; when that
# fails (no network), its column is left out. Creates the evaluation venv if it is missing.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
meshes=${UNFOLD_MESHES:-$root/../shared/meshes}
tools=$root/../shared/tools
res=${1:-1024}
pad=${2:-2}
source "$root/benches/eval_env.sh"
(cd "$root" && cargo build --release --quiet)
bin=$root/target/release/unfold
uv_cache=$HOME/.cache/unfold-uvunwrap
uv_bin=$uv_cache/unwrap
if [ ! -x "$uv_bin" ]; then
    (
        set -e
        rm -rf "$uv_cache/fetch" && mkdir -p "$uv_cache/fetch" && cd "$uv_cache/fetch"
        cargo init --quiet --name fetch_uvunwrap
        cargo add --quiet uvunwrap@0.3
        cargo fetch --quiet
        src=$(cargo metadata --format-version 1 |
            python3 -c "import json,sys; print(next(p['manifest_path'] for p in json.load(sys.stdin)['packages'] if p['name']=='uvunwrap'))")
        rm -rf "$uv_cache/crate" && cp -r "$(dirname "$src")" "$uv_cache/crate"
        cd "$uv_cache/crate" && cargo build --quiet --release --example unwrap
        cp target/release/examples/unwrap "$uv_bin"
    ) > /dev/null 2>&1 || echo "uvunwrap could not be built; its column is left out" >&2
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
names=()
pids=()
for mesh in "$meshes"/*.obj; do
    name=$(basename "$mesh" .obj)
    names+=("$name")
    (
        "$bin" unwrap "$mesh" -o "$tmp/$name.ours.obj" --resolution "$res" --padding "$pad" > /dev/null
        "$py" "$tools/atlas_eval.py" "$mesh" "$tmp/$name.ours.obj" --resolution "$res" \
            --padding "$pad" --json "$tmp/$name.ours.eval" > /dev/null
        "$py" "$here/pack_charts.py" "$tmp/$name.ours.obj" "$tmp/$name.xa.obj" --resolution "$res" \
            --padding "$pad" --bruteforce > "$tmp/$name.xa.json"
        read -r w h < <("$py" -c "import json; r = json.load(open('$tmp/$name.xa.json')); print(r['width'], r['height'])")
        echo "$w $h" > "$tmp/$name.xa.size"
        "$py" "$tools/atlas_eval.py" "$mesh" "$tmp/$name.xa.obj" --resolution "$res" \
            --padding "$pad" --atlas-size "$w" "$h" --json "$tmp/$name.xa.eval" > /dev/null
        if [ -x "$uv_bin" ]; then
            "$uv_bin" --keep-uvs --padding "$pad" --page-size "$res" "$tmp/$name.ours.obj" \
                "$tmp/$name.uv" > "$tmp/$name.uv.log" 2>&1
            # "... -> 29 charts, ..., 1024x1009 x1 page(s), ..."
            sed -n 's/.* \([0-9]*\)x\([0-9]*\) x1 page.*/\1 \2/p' "$tmp/$name.uv.log" | head -n 1 > "$tmp/$name.uv.size"
            read -r w h < "$tmp/$name.uv.size"
            "$py" "$tools/atlas_eval.py" "$mesh" "$tmp/$name.uv.obj" --resolution "$res" \
                --padding "$pad" --atlas-size "$w" "$h" --json "$tmp/$name.uv.eval" > /dev/null
        fi
    ) &
    pids+=("$!")
    while [ "$(jobs -r | wc -l)" -ge 2 ]; do sleep 0.1; done
done
failed=0
for pid in "${pids[@]}"; do
    wait "$pid" || failed=1
done
[ "$failed" = 0 ] || { echo "a mesh failed: see the messages above" >&2; exit 1; }
python3 - "$tmp" "${names[@]}" <<'EOF'
import json, os, statistics, sys
tmp, names = sys.argv[1], sys.argv[2:]
def square(tag, name):
    p = os.path.join(tmp, f"{name}.{tag}.eval")
    if not os.path.exists(p):
        return None
    e = json.load(open(p))
    w, h = map(int, open(os.path.join(tmp, f"{name}.{tag}.size")).read().split())
    return e["utilization"] * w * h / max(w, h) ** 2, e["padding_violations"]
print(f"{'mesh':16} {'charts':>6} {'unfold':>7} {'xatlas-bf':>9} {'uvunwrap':>8} {'lead':>6}")
cols = {"ours": [], "xa": [], "uv": []}
for name in names:
    o = json.load(open(os.path.join(tmp, f"{name}.ours.eval")))
    xa, uv = square("xa", name), square("uv", name)
    others = [r[0] for r in (xa, uv) if r]
    lead = o["utilization"] - max(others)
    bad = [t for t, r in (("unfold", (0, o["padding_violations"])), ("xatlas", xa), ("uvunwrap", uv)) if r and r[1]]
    cols["ours"].append(o["utilization"])
    cols["xa"].append(xa[0])
    if uv:
        cols["uv"].append(uv[0])
    print(f"{name:16} {o['charts']:6d} {o['utilization']:7.3f} {xa[0]:9.3f} "
          f"{(f'{uv[0]:8.3f}' if uv else '       -')} {100 * lead:+5.1f}"
          + (f"  padding violations: {', '.join(bad)}" if bad else ""))
print("median".ljust(23) + "".join(f" {statistics.median(v):{w}.3f}" if v else " " * (w + 1)
                                  for v, w in ((cols["ours"], 7), (cols["xa"], 9), (cols["uv"], 8))))
EOF
