#!/usr/bin/env bash
# Measures xatlas (PyPI, default options) on the corpus and writes the chart-count and
# seam-length baseline that tests/it/charts.rs holds unfold to.
#
#   benches/xatlas/baseline.sh [OUT.json]
#
# Creates the evaluation venv with ../shared/tools/setup_eval_env.sh (xatlas 0.0.11) if it is
# missing. Seam length is measured by seams.py on xatlas's own output, the same definition our
# report uses (edges with two faces whose UVs disagree, welded by position).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
meshes=${UNFOLD_MESHES:-$root/../shared/meshes}
tools=$root/../shared/tools
out=${1:-$here/baseline.json}
source "$root/benches/eval_env.sh"
tmp=$(mktemp -d)
version=$("$py" -c "import importlib.metadata as m; print(m.version('xatlas'))")
{
  echo "{"
  echo "  \"xatlas_version\": \"$version\","
  echo "  \"meshes\": {"
  first=1
  for m in beetle-alt cow fandisk rocker-arm spot stanford-bunny suzanne teapot; do
    "$py" "$tools/xatlas_run.py" "$meshes/$m.obj" "$tmp/$m.obj" > "$tmp/$m.json"
    seams=$("$py" "$here/seams.py" "$tmp/$m.obj")
    charts=$("$py" -c "import json; print(json.load(open('$tmp/$m.json'))['charts'])")
    [ $first = 1 ] || echo ","
    first=0
    printf '    "%s": {"charts": %s, "seams": %s}' "$m" "$charts" "$seams"
  done
  echo
  echo "  }"
  echo "}"
} > "$out"
rm -rf "$tmp"
echo "wrote $out"
