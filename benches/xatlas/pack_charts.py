"""Packs the charts of an unwrapped OBJ with xatlas's packer alone, for a comparison of packers
on the same charts (benches/xatlas/same_charts.sh).

    pack_charts.py IN.obj OUT.obj [--resolution 1024] [--padding 2] [--bruteforce]

IN.obj's UV islands (faces joined by shared `vt` indices) go to xatlas as a UV mesh
(`Atlas.add_uv_mesh`), so xatlas keeps their shapes and relative sizes and only places them.
OUT.obj has IN's faces with xatlas's UVs (normalised by its atlas width and height, which it
does not make square). Prints JSON: charts, atlas_count, width, height, seconds (generate only).
"""
import argparse
import json
import sys
import time

import numpy as np
import xatlas


def load(path):
    """Positions, UVs, and per face its (position, uv) corner indices (triangles only)."""
    pos, uv, faces = [], [], []
    for line in open(path):
        t = line.split()
        if not t:
            continue
        if t[0] == "v":
            pos.append([float(x) for x in t[1:4]])
        elif t[0] == "vt":
            uv.append([float(x) for x in t[1:3]])
        elif t[0] == "f":
            corners = [c.split("/") for c in t[1:]]
            if len(corners) != 3 or any(len(c) < 2 or not c[1] for c in corners):
                sys.exit(f"{path}: every face must be a triangle with UVs")
            faces.append([(int(c[0]) - 1, int(c[1]) - 1) for c in corners])
    return np.array(pos), np.array(uv, dtype=np.float32), np.array(faces)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("inp")
    ap.add_argument("out")
    ap.add_argument("--resolution", type=int, default=1024)
    ap.add_argument("--padding", type=int, default=2)
    ap.add_argument("--bruteforce", action="store_true")
    a = ap.parse_args()
    pos, uv, faces = load(a.inp)
    atlas = xatlas.Atlas()
    atlas.add_uv_mesh(np.ascontiguousarray(uv), np.ascontiguousarray(faces[:, :, 1].astype(np.uint32)))
    po = xatlas.PackOptions()
    po.resolution, po.padding, po.bruteForce = a.resolution, a.padding, a.bruteforce
    t0 = time.perf_counter()
    atlas.generate(xatlas.ChartOptions(), po)
    seconds = time.perf_counter() - t0
    vmapping, indices, out_uv = atlas.get_mesh(0)
    # xatlas's output vertex k is input UV vmapping[k]; each input UV has one position.
    pos_of_uv = np.zeros(len(uv), dtype=np.int64)
    pos_of_uv[faces[:, :, 1].ravel()] = faces[:, :, 0].ravel()
    out_pos = pos[pos_of_uv[np.asarray(vmapping)]]
    with open(a.out, "w") as fh:
        fh.write("".join("v %.9g %.9g %.9g\n" % tuple(p) for p in out_pos))
        fh.write("".join("vt %.9g %.9g\n" % tuple(t) for t in out_uv))
        fh.write("".join("f %d/%d %d/%d %d/%d\n" % (i + 1, i + 1, j + 1, j + 1, k + 1, k + 1)
                         for i, j, k in np.asarray(indices, dtype=np.int64).reshape(-1, 3)))
    print(json.dumps({"charts": int(atlas.chart_count), "atlas_count": int(atlas.atlas_count),
                      "width": int(atlas.width), "height": int(atlas.height), "seconds": seconds}))


if __name__ == "__main__":
    main()
