#!/usr/bin/env bash
# Packing quality over many packings: utilization (our report) of every corpus OBJ at 512²,
# 1024² and 2048², so a packing change is judged on 24 packings rather than on one, where a
# single packing's utilization moves a point or two with any change to its charts.
#
#   benches/utilization.sh OUT.json [BASELINE.json] [-- unwrap options...]
#
# Writes {"<mesh>@<resolution>": {"utilization": u, "pack_ms": t}, ...} to OUT.json; with a
# BASELINE (an earlier OUT.json), prints the mean utilization, the mean change and how many
# packings rose or fell by more than 0.05 points, and the pack stage's total time against the
# baseline's. Options after `--` go to every `unfold unwrap` (e.g. `--config my.toml`).
# Builds the release binary first. Runs two unwraps at a time.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/.." && pwd)
meshes=${UNFOLD_MESHES:-$root/../shared/meshes}
out=${1:?usage: benches/utilization.sh OUT.json [BASELINE.json] [-- unwrap options...]}
shift
base=""
if [ $# -gt 0 ] && [ "$1" != "--" ]; then
    base=$1
    shift
fi
[ $# -gt 0 ] && [ "$1" = "--" ] && shift
(cd "$root" && cargo build --release --quiet)
bin=$root/target/release/unfold
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for mesh in "$meshes"/*.obj; do
    name=$(basename "$mesh" .obj)
    for res in 512 1024 2048; do
        "$bin" unwrap "$mesh" -o "$tmp/$name@$res.obj" --resolution "$res" \
            --report "$tmp/$name@$res.json" "$@" > /dev/null &
        while [ "$(jobs -r | wc -l)" -ge 2 ]; do sleep 0.1; done
    done
done
wait
python3 - "$tmp" "$out" "$base" <<'EOF'
import glob, json, os, statistics, sys
tmp, out, base = sys.argv[1:4]
rows = {}
for f in sorted(glob.glob(os.path.join(tmp, "*.json"))):
    r = json.load(open(f))
    rows[os.path.basename(f)[:-5]] = {"utilization": r["utilization"], "pack_ms": r["milliseconds"][3]}
json.dump(rows, open(out, "w"), indent=1, sort_keys=True)
u = [v["utilization"] for v in rows.values()]
print(f"{len(u)} packings: mean utilization {statistics.mean(u):.4f}, median {statistics.median(u):.4f}")
if base:
    b = json.load(open(base))
    keys = sorted(set(rows) & set(b))
    d = [rows[k]["utilization"] - b[k]["utilization"] for k in keys]
    t = sum(rows[k]["pack_ms"] for k in keys) / max(sum(b[k]["pack_ms"] for k in keys), 1e-9)
    print(f"against {base} ({len(keys)} packings): mean change {100 * statistics.mean(d):+.2f} points, "
          f"{sum(x > 5e-4 for x in d)} higher, {sum(x < -5e-4 for x in d)} lower; pack time x{t:.2f}")
EOF
