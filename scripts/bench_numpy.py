#!/usr/bin/env python3
"""The detector's mathematics (SPEC 1, scan neighbourhood) in vectorised numpy/scipy, to time
`ergoscan detect` against (issue 12), and the inputs of that comparison.

    bench_numpy.py inputs DIR [--scan N] [--las N]   the tank mesh and a scan of it
    bench_numpy.py detect --reference tank.ply --points N --scan scan.ply --sigma V
                          --epsilon E [--k K] [--smoothing C] [--prior B] [--seed S] --out out.ply

`detect` does what `ergoscan detect` does, stage by stage, and prints each stage's seconds:
read the reference mesh (binary PLY), sample it uniformly by area, build the reference k-d tree
(scipy's cKDTree), read the scan (binary PLY), find each scan point's nearest reference point and
its halfspace distances D0 = max(d, 0)^2 / s and D1 = max(eps - d, 0)^2 / s (d = n.(p - mu),
s = n' Sigma n), build the scan's tree and sum D0, D1 over each point's k nearest scan points
(itself included), take the chi-square tails P(chi2_{3k} > sum) (scipy.special.gammaincc), and
apply the smoothed Bayes updates b <- (L1 + c) b / ((L1 + c) b + (L0 + c)(1 - b)) in scan order.
Updates of one reference point multiply its odds, so they are applied at once as a sum of log
odds ratios (np.bincount), the same arithmetic in exact terms. Then write the beliefs (binary
PLY, float x y z nx ny nz belief entropy) as ergoscan does: to a temporary file, fsync, rename. Random numbers differ from ergoscan's (numpy's
generator), so the beliefs agree in distribution, not bit for bit; `--check FILE` compares the
flagged points with ergoscan's belief PLY on the same inputs.
"""

import argparse
import os
import sys
import time

import numpy as np
from scipy.spatial import cKDTree
from scipy.special import gammaincc

SIZE = (10.0, 5.0, 3.0)  # the tank of core/benches/detector.rs: 10 m x 5 m x 3 m, metres
SIGMA = 0.003


# ---------------------------------------------------------------------------------------------
# PLY in and out (binary little endian only: what the comparison uses)

def read_ply(path):
    """The vertex (and face) elements of a binary little-endian PLY: (vertices dict, faces)."""
    with open(path, "rb") as f:
        data = f.read()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode("ascii").splitlines()
    if "format binary_little_endian 1.0" not in header:
        sys.exit(f"{path}: only binary_little_endian PLY")
    types = {"float": "<f4", "double": "<f8", "uchar": "u1", "int": "<i4", "uint": "<u4",
             "float32": "<f4", "float64": "<f8", "uint8": "u1", "int32": "<i4"}
    elements, cur = [], None
    for line in header:
        w = line.split()
        if w[0] == "element":
            cur = [w[1], int(w[2]), []]
            elements.append(cur)
        elif w[0] == "property":
            cur[2].append(("list", w[2], w[3], w[4]) if w[1] == "list" else (w[2], types[w[1]]))
    off = end
    vertices, faces = None, None
    for name, count, props in elements:
        if props and props[0][0] == "list":
            _, ct, it, _ = props[0]
            # every face a triangle: count byte 3 then three indices
            rec = np.dtype([("n", types[ct]), ("v", types[it], 3)])
            arr = np.frombuffer(data, rec, count, off)
            off += rec.itemsize * count
            faces = arr["v"].astype(np.int64)
        else:
            rec = np.dtype(props)
            arr = np.frombuffer(data, rec, count, off)
            off += rec.itemsize * count
            vertices = arr
    return vertices, faces


def write_ply(path, columns, names, dtype):
    rec = np.dtype([(n, dtype) for n in names])
    out = np.empty(len(columns[0]), rec)
    for n, c in zip(names, columns):
        out[n] = c
    t = "float" if dtype == "<f4" else "double"
    head = "ply\nformat binary_little_endian 1.0\n" + f"element vertex {len(out)}\n" + \
        "".join(f"property {t} {n}\n" for n in names) + "end_header\n"
    # as ergoscan writes its outputs: a temporary file beside the destination, flushed to disk,
    # renamed over it (so both tools' times include getting the file onto the disk)
    tmp = f"{path}.tmp-{os.getpid()}"
    with open(tmp, "wb") as f:
        f.write(head.encode("ascii"))
        f.write(out.tobytes())
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def write_mesh_ply(path, vertices, faces):
    head = ("ply\nformat binary_little_endian 1.0\n"
            f"element vertex {len(vertices)}\nproperty double x\nproperty double y\nproperty double z\n"
            f"element face {len(faces)}\nproperty list uchar int vertex_indices\nend_header\n")
    rec = np.dtype([("n", "u1"), ("v", "<i4", 3)])
    f_arr = np.empty(len(faces), rec)
    f_arr["n"] = 3
    f_arr["v"] = faces
    with open(path, "wb") as f:
        f.write(head.encode("ascii"))
        f.write(np.ascontiguousarray(vertices, "<f8").tobytes())
        f.write(f_arr.tobytes())


def write_las(path, n, chunks, scale=1e-4):
    """LAS 1.2, point format 0 (20-byte records), `n` points from the iterable `chunks` of arrays,
    the given scale, offset 0, the header's bounds those of the tank with a margin."""
    lo, hi = np.full(3, -0.5), np.array(SIZE) + 0.5
    header = bytearray(227)
    header[0:4] = b"LASF"
    header[24:26] = bytes([1, 2])
    header[26:58] = b"ergoscan bench".ljust(32, b"\0")
    header[58:90] = b"scripts/bench_numpy.py".ljust(32, b"\0")
    np.frombuffer(header, "<u2", 1, 94)[:] = 227           # header size
    np.frombuffer(header, "<u4", 1, 96)[:] = 227           # offset to point data
    header[104] = 0                                        # point format 0
    np.frombuffer(header, "<u2", 1, 105)[:] = 20
    np.frombuffer(header, "<u4", 1, 107)[:] = n
    np.frombuffer(header, "<u4", 1, 111)[:] = n            # all first returns
    np.frombuffer(header, "<f8", 3, 131)[:] = scale
    np.frombuffer(header, "<f8", 3, 155)[:] = 0.0
    mm = np.frombuffer(header, "<f8", 6, 179)
    mm[0], mm[1], mm[2], mm[3], mm[4], mm[5] = hi[0], lo[0], hi[1], lo[1], hi[2], lo[2]
    with open(path, "wb") as f:
        f.write(bytes(header))
        for points in chunks:
            rec = np.zeros(len(points), np.dtype([("xyz", "<i4", 3), ("rest", "u1", 8)]))
            rec["xyz"] = np.round(points / scale).astype("<i4")
            rec["rest"][:, 2] = 0b00001001                 # return 1 of 1
            f.write(rec.tobytes())


# ---------------------------------------------------------------------------------------------
# The inputs: the inside of the tank (12 triangles, normals pointing in) and a scan of its walls

def tank_mesh():
    a, b, c = SIZE
    v = np.array([[x, y, z] for x in (0, a) for y in (0, b) for z in (0, c)], float)
    idx = lambda x, y, z: 4 * x + 2 * y + z
    quads = [
        [idx(0, 0, 0), idx(0, 0, 1), idx(0, 1, 1), idx(0, 1, 0)],  # x = 0
        [idx(1, 0, 0), idx(1, 1, 0), idx(1, 1, 1), idx(1, 0, 1)],  # x = a
        [idx(0, 0, 0), idx(1, 0, 0), idx(1, 0, 1), idx(0, 0, 1)],  # y = 0
        [idx(0, 1, 0), idx(0, 1, 1), idx(1, 1, 1), idx(1, 1, 0)],  # y = b
        [idx(0, 0, 0), idx(0, 1, 0), idx(1, 1, 0), idx(1, 0, 0)],  # z = 0
        [idx(0, 0, 1), idx(1, 0, 1), idx(1, 1, 1), idx(0, 1, 1)],  # z = c
    ]
    faces = []
    centre = np.array(SIZE) / 2
    for q in quads:
        for t in ([q[0], q[1], q[2]], [q[0], q[2], q[3]]):
            # wound so that (b - a) x (c - a) points into the tank, where an anomaly would stand
            nrm = np.cross(v[t[1]] - v[t[0]], v[t[2]] - v[t[0]])
            faces.append(t if nrm @ (centre - v[t[0]]) > 0 else [t[0], t[2], t[1]])
    return v, np.array(faces)


def sample_triangles(v, f, n, rng):
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    cr = np.cross(b - a, c - a)
    area = 0.5 * np.linalg.norm(cr, axis=1)
    tri = rng.choice(len(f), n, p=area / area.sum())
    r1, r2 = np.sqrt(rng.random(n)), rng.random(n)
    p = (1 - r1)[:, None] * a[tri] + (r1 * (1 - r2))[:, None] * b[tri] + (r1 * r2)[:, None] * c[tri]
    normals = cr[tri] / np.linalg.norm(cr[tri], axis=1)[:, None]
    return p, normals, area.sum()


def scan_points(v, f, n, rng):
    p, normals, _ = sample_triangles(v, f, n, rng)
    # a 10 cm box on the floor at (5, 2.5): those floor points stand 0.1 m proud
    on_box = (normals[:, 2] == 1.0) & (np.abs(p[:, 0] - 5) < 0.05) & (np.abs(p[:, 1] - 2.5) < 0.05)
    h = np.where(on_box, 0.1, 0.0) + rng.normal(0, SIGMA, n)
    return p + h[:, None] * normals


def make_inputs(args):
    rng = np.random.default_rng(2)
    v, f = tank_mesh()
    write_mesh_ply(f"{args.dir}/tank.ply", v, f)
    if args.scan:
        p = scan_points(v, f, args.scan, rng)
        write_ply(f"{args.dir}/scan.ply", [p[:, 0], p[:, 1], p[:, 2]], ["x", "y", "z"], "<f8")
        print(f"wrote {args.dir}/scan.ply: {args.scan} points")
    if args.las:
        step = 5_000_000
        sizes = [min(step, args.las - i) for i in range(0, args.las, step)]
        write_las(f"{args.dir}/scan.las", args.las, (scan_points(v, f, m, rng) for m in sizes))
        print(f"wrote {args.dir}/scan.las: {args.las} points")


# ---------------------------------------------------------------------------------------------
# The detector

def detect(args):
    t = {}
    clock = time.perf_counter()

    def stage(name):
        nonlocal clock
        now = time.perf_counter()
        t[name] = now - clock
        clock = now

    v, f = read_ply(args.reference)
    verts = np.stack([v["x"], v["y"], v["z"]], 1).astype(float)
    stage("read reference")
    rng = np.random.default_rng(args.seed)
    ref, normals, _ = sample_triangles(verts, f, args.points, rng)
    stage("sample")
    ref_tree = cKDTree(ref)
    stage("reference tree")
    s, _ = read_ply(args.scan)
    scan = np.stack([s["x"], s["y"], s["z"]], 1).astype(float)
    if not np.isfinite(scan).all():
        sys.exit(f"{args.scan}: a coordinate is not finite")
    stage("read scan")
    _, nearest = ref_tree.query(scan, k=1, workers=-1)
    n = normals[nearest]
    d = np.einsum("ij,ij->i", n, scan - ref[nearest])
    var = args.sigma * np.einsum("ij,ij->i", n, n)  # n' (sigma I) n
    d0 = np.maximum(d, 0.0) ** 2 / var
    d1 = np.maximum(args.epsilon - d, 0.0) ** 2 / var
    stage("nearest reference, D0 D1")
    scan_tree = cKDTree(scan)
    stage("scan tree")
    _, nb = scan_tree.query(scan, k=args.k, workers=-1)
    s0, s1 = d0[nb].sum(1), d1[nb].sum(1)
    stage("k nearest scan points")
    half = 1.5 * args.k  # (3 dof per point · k) / 2
    l0, l1 = gammaincc(half, s0 / 2), gammaincc(half, s1 / 2)
    c = args.smoothing
    step = np.log(l1 + c) - np.log(l0 + c)
    stage("chi-square tails")
    logodds = np.full(len(ref), np.log(args.prior / (1 - args.prior)))
    logodds += np.bincount(nearest, weights=step, minlength=len(ref))
    belief = 1.0 / (1.0 + np.exp(-logodds))
    with np.errstate(divide="ignore", invalid="ignore"):
        ent = -(np.where(belief > 0, belief * np.log(belief), 0) +
                np.where(belief < 1, (1 - belief) * np.log1p(-belief), 0))
    stage("Bayes updates, entropy")
    write_ply(args.out, [ref[:, 0], ref[:, 1], ref[:, 2], normals[:, 0], normals[:, 1],
                         normals[:, 2], belief, ent],
              ["x", "y", "z", "nx", "ny", "nz", "belief", "entropy"], "<f4")
    stage("write")
    total = sum(t.values())
    for k, v in t.items():
        print(f"  {k:28s} {v:7.3f} s")
    print(f"  {'total':28s} {total:7.3f} s   ({len(scan) / total / 1e6:.2f} M scan points/s; "
          f"{int((belief > 0.9).sum())} flagged)")
    if args.check:
        other, _ = read_ply(args.check)
        ob = other["belief"]
        print(f"  ergoscan flags {int((ob > 0.9).sum())}; mean belief {ob.mean():.4f} vs "
              f"{belief.mean():.4f}")


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="cmd", required=True)
    i = sub.add_parser("inputs")
    i.add_argument("dir")
    i.add_argument("--scan", type=int, default=1_000_000)
    i.add_argument("--las", type=int, default=0)
    d = sub.add_parser("detect")
    d.add_argument("--reference", required=True)
    d.add_argument("--points", type=int, required=True)
    d.add_argument("--scan", required=True)
    d.add_argument("--sigma", type=float, required=True, help="variance per axis")
    d.add_argument("--epsilon", type=float, required=True)
    d.add_argument("--k", type=int, default=5)
    d.add_argument("--smoothing", type=float, default=0.5)
    d.add_argument("--prior", type=float, default=0.5)
    d.add_argument("--seed", type=int, default=0)
    d.add_argument("--out", required=True)
    d.add_argument("--check")
    a = p.parse_args()
    make_inputs(a) if a.cmd == "inputs" else detect(a)


if __name__ == "__main__":
    main()
