"""Compare what Blender saw (gltf_joints.py's JSON) with vkskin's own answer.

    python3 scripts/blender/compare.py joints REF.json BLENDER.json [--scale S] [--unit NAME]
    python3 scripts/blender/compare.py vertices REF.obj BLENDER.json --frame N [--mesh I]

joints: REF.json is `vkskin pose CLIP.bvh --json --frame N ...`; joints are matched by name, frames
and times by their keys (only the keys both files have). Prints, per key and over all, the max and
median distance between the two positions of a joint, in the files' units and as a percentage of
the figure's size (the largest extent of REF's joints' bounding box at one key, the most over the
compared keys: for a standing figure, its height from the feet's joints to the head joint). --scale S multiplies the
file units into --unit (e.g. --scale 5.644 --unit cm for CMU's 1/0.45-inch units).

`vkskin pose` answers in the BVH's own frame; `vkskin export` writes the character's frame: the BVH
turned so that its up axis is +Y, scaled by --scale, moved by --offset (see `vkskin skin --help`).
--turn UP (x, -x, y, -y, z, -z: the BVH's up axis, as `vkskin info` guessed it), --ref-scale S and
--ref-offset X,Y,Z put REF into that frame first, with the same turns as vkskin's y_up_from
(+Z up: (x, y, z) -> (x, z, -y)). The mean difference vector is printed too: a constant offset
between the two shows there, not hidden in the max.

vertices: REF.obj is `vkskin skin CLIP.bvh --frame N -o REF.obj` (same mesh as the GLB's);
compares REF's vertices with the evaluated vertices of BLENDER.json's mesh I (default 0) at frame
key N, index by index when the counts agree (the importer keeps glTF's order), and also as sets:
each vertex to the nearest one of the other side (which does not care about order).

Plain Python 3 + numpy, outside Blender. Exit code 2 with one line for bad input.
"""

import argparse
import json
import sys

import numpy as np


def fail(msg):
    print(f"compare: {msg}", file=sys.stderr)
    sys.exit(2)


def load_json(path):
    try:
        with open(path) as f:
            return json.load(f)
    except OSError as e:
        fail(f"{path}: {e.strerror}")
    except ValueError as e:
        fail(f"{path}: not JSON ({e})")


def load_obj(path):
    vs = []
    try:
        with open(path) as f:
            for n, line in enumerate(f, 1):
                if line.startswith("v "):
                    try:
                        vs.append([float(x) for x in line.split()[1:4]])
                    except ValueError:
                        fail(f"{path}:{n}: a 'v' line without three numbers")
    except OSError as e:
        fail(f"{path}: {e.strerror}")
    return np.array(vs, dtype=np.float64).reshape(-1, 3)


def stats(d):
    return float(np.max(d)), float(np.median(d))


# vkskin's y_up_from (src/mesh/bind.rs): the rotation that turns the BVH's up axis into +Y.
TURNS = {
    "x": [[0, -1, 0], [1, 0, 0], [0, 0, 1]],  # 90 deg about Z: +X -> +Y
    "-x": [[0, 1, 0], [-1, 0, 0], [0, 0, 1]],
    "y": [[1, 0, 0], [0, 1, 0], [0, 0, 1]],
    "-y": [[1, 0, 0], [0, -1, 0], [0, 0, -1]],  # 180 deg about X
    "z": [[1, 0, 0], [0, 0, 1], [0, -1, 0]],  # -90 deg about X: (x, y, z) -> (x, z, -y)
    "-z": [[1, 0, 0], [0, 0, -1], [0, 1, 0]],
}


def to_character(a, r):
    m = np.array(TURNS[a.turn.lower().lstrip("+")], dtype=np.float64)
    return (r @ m.T) * a.ref_scale + np.array(a.ref_offset, dtype=np.float64)


def offset3(text):
    try:
        v = [float(x) for x in text.split(",")]
    except ValueError:
        v = []
    if len(v) != 3:
        raise argparse.ArgumentTypeError(f"{text!r}: not X,Y,Z")
    return v


def joints(a):
    ref, bl = load_json(a.ref), load_json(a.blender)
    names = ref.get("joints") or fail(f"{a.ref}: no 'joints'")
    bnames = bl.get("joints") or fail(f"{a.blender}: no 'joints'")
    bidx = {n: i for i, n in enumerate(bnames)}
    common = [(i, bidx[n]) for i, n in enumerate(names) if n in bidx]
    missing = [n for n in names if n not in bidx]
    extra = [n for n in bnames if n not in set(names)]
    if not common:
        fail(f"{a.ref} and {a.blender} share no joint name")
    pairs = []
    for kind in ("frames", "times"):
        for key, pos in (ref.get(kind) or {}).items():
            if key in (bl.get(kind) or {}):
                r = to_character(a, np.array(pos, dtype=np.float64)[[i for i, _ in common]])
                b = np.array(bl[kind][key], dtype=np.float64)[[j for _, j in common]]
                pairs.append((f"{kind[:-1]} {key}", r, b))
    if not pairs:
        fail(f"{a.ref} and {a.blender} share no frame or time key")
    # Per key, not over all keys: a walk's path is longer than the walker.
    size = max(float(np.max(r.max(axis=0) - r.min(axis=0))) for _, r, _ in pairs)
    s, unit = a.scale, a.unit
    print(f"{len(common)} joints matched by name", end="")
    if missing:
        print(f"; not in Blender's: {', '.join(missing)}", end="")
    if extra:
        print(f"; only in Blender's: {', '.join(extra)}", end="")
    print(f"\nfigure size (largest extent of the joints): {size:.4g} units = {size * s:.4g} {unit}")
    alld = []
    for label, r, b in pairs:
        d = np.linalg.norm(r - b, axis=1)
        alld.append(d)
        mx, md = stats(d)
        worst = names[common[int(np.argmax(d))][0]]
        print(f"  {label:>12}: max {mx * s:.4g} {unit} ({worst}), median {md * s:.4g} {unit}; "
              f"max {100 * mx / size:.3g}% of the size")
    mean = np.mean(np.concatenate([b - r for _, r, b in pairs]), axis=0) * s
    print(f"  mean difference (Blender - ref): [{mean[0]:.4g}, {mean[1]:.4g}, {mean[2]:.4g}] {unit}")
    mx, md = stats(np.concatenate(alld))
    print(f"  {'all':>12}: max {mx * s:.4g} {unit}, median {md * s:.4g} {unit}; "
          f"max {100 * mx / size:.3g}% of the size, median {100 * md / size:.3g}%")


def nearest(p, q):
    """For each row of p, the distance to the nearest row of q (brute force, in chunks)."""
    out = np.empty(len(p))
    q2 = (q * q).sum(axis=1)
    for i in range(0, len(p), 512):
        c = p[i:i + 512]
        d2 = (c * c).sum(axis=1)[:, None] - 2 * c @ q.T + q2[None, :]
        out[i:i + 512] = np.sqrt(np.maximum(d2.min(axis=1), 0))
    return out


def vertices(a):
    ref = load_obj(a.ref)
    bl = load_json(a.blender)
    try:
        b = np.array(bl["vertices"]["frames"][a.frame][a.mesh], dtype=np.float64).reshape(-1, 3)
    except (KeyError, IndexError, TypeError):
        fail(f"{a.blender}: no vertices of mesh {a.mesh} at frame {a.frame} (run with --vertices)")
    if len(ref) == 0 or len(b) == 0:
        fail(f"{a.ref if len(ref) == 0 else a.blender}: no vertices")
    size = float(np.max(ref.max(axis=0) - ref.min(axis=0)))
    s, unit = a.scale, a.unit
    print(f"frame {a.frame}: {len(ref)} vertices in {a.ref}, {len(b)} in Blender's mesh {a.mesh}; "
          f"mesh size {size:.4g} units = {size * s:.4g} {unit}")
    if len(ref) == len(b):
        mx, md = stats(np.linalg.norm(ref - b, axis=1))
        print(f"  index by index: max {mx * s:.4g} {unit}, median {md * s:.4g} {unit}; "
              f"max {100 * mx / size:.3g}% of the size")
    fwd, back = nearest(ref, b), nearest(b, ref)
    mx = max(fwd.max(), back.max())
    print(f"  as sets (nearest vertex, both ways): max {mx * s:.4g} {unit}; "
          f"{100 * mx / size:.3g}% of the size")


def main():
    p = argparse.ArgumentParser(prog="compare.py")
    sub = p.add_subparsers(dest="what", required=True)
    j = sub.add_parser("joints")
    j.add_argument("ref")
    j.add_argument("blender")
    j.add_argument("--turn", default="y", choices=sorted(TURNS) + ["+x", "+y", "+z"])
    j.add_argument("--ref-scale", type=float, default=1.0)
    j.add_argument("--ref-offset", type=offset3, default=[0.0, 0.0, 0.0])
    v = sub.add_parser("vertices")
    v.add_argument("ref")
    v.add_argument("blender")
    v.add_argument("--frame", required=True)
    v.add_argument("--mesh", type=int, default=0)
    for q in (j, v):
        q.add_argument("--scale", type=float, default=1.0)
        q.add_argument("--unit", default="units")
    a = p.parse_args()
    joints(a) if a.what == "joints" else vertices(a)


main()
