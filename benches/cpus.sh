#!/usr/bin/env bash
# Outputs against the CPU: every corpus mesh (or the meshes given) unwrapped natively and
# under qemu-user emulating older x86-64 CPUs, the outputs compared byte for byte; then the
# README's main job (configs/samples.toml: GLBs and PNG previews) the same way. faer and
# glibc pick code paths by the CPU's instructions when the program starts (see
# src/param/sparse.rs); a difference here is an output that a build farm of mixed machines
# would not reproduce.
#
#   benches/cpus.sh [MESH...]
#
# CPU models: Nehalem (SSE4.2, no AVX or FMA: faer's and glibc's scalar paths) and Haswell
# (AVX2 and FMA); qemu's TCG has no AVX-512, so that path is not covered. Needs qemu-user
# (Debian: apt-get install qemu-user) and a release build. Exits non-zero on any difference.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/.." && pwd)
meshes=${UNFOLD_MESHES:-$root/../shared/meshes}
command -v qemu-x86_64 > /dev/null || { echo "qemu-x86_64 not found (apt-get install qemu-user)" >&2; exit 2; }
(cd "$root" && cargo build --release --quiet)
bin=$root/target/release/unfold
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
if [ $# -eq 0 ]; then
    set -- "$meshes"/*.obj
fi
bad=0
# Adds "CPU same" or "CPU DIFFERENT" to $line: folders $2 and $3 compared, with diff's
# options after them.
compare() {
    local cpu=$1 a=$2 b=$3
    shift 3
    if diff -r -q "$@" "$a" "$b" > /dev/null; then
        line="$line $cpu same"
    else
        line="$line $cpu DIFFERENT"
        bad=1
    fi
}
for m in "$@"; do
    n=$(basename "$m")
    # Each run in a folder of its own under the same file name: a .gltf names its .bin.
    mkdir -p "$out/native/$n"
    "$bin" unwrap "$m" -o "$out/native/$n/$n" > /dev/null 2>&1 || { echo "$n: native unwrap failed"; bad=1; continue; }
    line="$n:"
    for cpu in Nehalem Haswell; do
        mkdir -p "$out/$cpu/$n"
        if qemu-x86_64 -cpu "$cpu" "$bin" unwrap "$m" -o "$out/$cpu/$n/$n" > /dev/null 2>&1; then
            compare "$cpu" "$out/native/$n" "$out/$cpu/$n"
        else
            line="$line $cpu failed"
            bad=1
        fi
    done
    echo "$line"
done
# The batch: meshes and previews (report.json, report.html and the .unfold records of what
# was built hold timings and paths).
for cpu in native Nehalem Haswell; do
    sed "s|^output = .*|output = \"$out/samples-$cpu\"|" "$root/configs/samples.toml" > "$out/samples-$cpu.toml"
    run=("$bin" run "$out/samples-$cpu.toml")
    [ "$cpu" = native ] || run=(qemu-x86_64 -cpu "$cpu" "${run[@]}")
    (cd "$root" && "${run[@]}" > /dev/null 2>&1) || { echo "samples: $cpu run failed"; bad=1; }
done
line="configs/samples.toml:"
for cpu in Nehalem Haswell; do
    compare "$cpu" "$out/samples-native" "$out/samples-$cpu" -x 'report.*' -x .unfold
done
echo "$line"
exit $bad
