"""Blender as a glTF client: import a .glb/.gltf headless and print where its joints (and skinned
vertices) end up at chosen frames or times, as JSON shaped like `vkskin pose --json`.

    blender -b --factory-startup --python scripts/blender/gltf_joints.py -- FILE.glb \
        [--frame N]... [--time T]... [--fps F] [--start S] [--vertices] [--blender-axes] \
        [--bone-heuristic BLENDER|TEMPERANCE|FORTUNE] [-o OUT.json]

Output (to OUT.json, written atomically; without -o, one line on stdout that starts with '{'):
    {"file": ..., "fps": F, "start": S, "axes": "gltf" | "blender",
     "joints": [bone names, in the armatures' order],
     "frames": {"N": [[x, y, z] per joint]}, "times": {"T": [[x, y, z] per joint]},
     "meshes": [mesh object names]            (with --vertices)
     "vertices": {"frames": {"N": [[[x, y, z] per vertex] per mesh]}, "times": {...}}}
The keys of "frames" and "times" are the arguments as given, as in `vkskin pose --json`, so the two
can be compared joint by joint by name. With neither --frame nor --time: frame 0.

Frames and times. glTF has only times. Blender's importer turns a key at time t into Blender frame
t * scene.render.fps (it ignores fps_base), so we set the scene's fps before the import and ask
for Blender frame t * fps (with a subframe when that is not whole). --frame N means the time
S + N / F, where F (--fps) defaults to the first animation's key rate, (keys - 1) / (last - first)
of its longest sampler input, and S (--start) to the time of its first key: so frame 0 is the
first key whatever time it sits at. (Blender's own BVH export puts BVH frame i at (i + 1) / fps,
vkskin's at i * frame_time: counting from the first key makes both mean the BVH's frame i.)

What corresponds exactly. A glTF joint is a node; Blender's importer makes each joint node a bone
whose HEAD is the node's origin (its world translation), in rest and in every pose. The bone's
tail and roll are the importer's invention (--bone-heuristic: TEMPERANCE, its default, points a
bone at a child; BLENDER keeps the node's +Y), and with them the bone's axes: so only heads are
compared, and they do not depend on the heuristic. A joint's world position is therefore
    armature_object.matrix_world @ pose_bone.matrix @ (0, 0, 0)
(pose_bone.matrix is armature space, evaluated). Leaf joints are bones too; BVH End Sites are not
joints at all unless the file made them nodes.

Axes. The importer turns glTF's +Y up into Blender's +Z up by mapping every position
(x, y, z)_glTF to (x, -z, y)_Blender (and rotations alike); it does not scale. We map back,
(x, y, z)_Blender -> (x, z, -y)_glTF, so the numbers are in the file's own frame and units, like
`vkskin pose`. --blender-axes keeps Blender's frame instead.

--vertices: every mesh object, evaluated by the depsgraph (so after its Armature modifier: the
skinned positions), in world space, axes as above. The importer keeps a primitive's vertices in
the order of their glTF indices (only those an index refers to; merge_vertices is off by
default), primitive after primitive, so for one indexed primitive whose every vertex is used the
order is the file's.

Debian's blender 3.4 with Debian's numpy 1.24: the importer's mesh code uses `np.bool`, an alias
of Python's bool that numpy 1.24 removed (AttributeError on any mesh with normals). We put the
alias back, `numpy.bool = bool`, in this process only: exactly what numpy <= 1.23 had, and Blender's
files stay untouched. (Blender's BVH path has the same kind of patch for open()'s 'rU'.)

Bad input: one line on stderr naming the file or the flag, exit code 2.
"""

import argparse
import json
import math
import os
import re
import struct
import sys

import bpy


def short(e):
    """One line for an exception: an operator's RuntimeError carries Blender's whole traceback,
    whose last 'SomethingError: ...' line is the cause."""
    lines = [ln.strip() for ln in str(e).splitlines() if ln.strip()]
    causes = [ln for ln in lines if re.match(r"^[A-Za-z_.]*(Error|Exception): ", ln)]
    return (causes[-1] if causes else (lines[0] if lines else type(e).__name__))[:300]


def fail(msg):
    print(f"gltf_joints: {msg}", file=sys.stderr)
    sys.stderr.flush()
    sys.stdout.flush()
    os._exit(2)  # SystemExit would be caught by Blender, which then exits 0


class Parser(argparse.ArgumentParser):
    def error(self, message):
        fail(message)


def parse_args():
    argv = sys.argv
    args = argv[argv.index("--") + 1:] if "--" in argv else []
    p = Parser(prog="gltf_joints.py")
    p.add_argument("file")
    p.add_argument("--frame", action="append", default=[], help="a frame index (repeatable)")
    p.add_argument("--time", action="append", default=[], help="a time in seconds (repeatable)")
    p.add_argument("--fps", type=float, help="frames per second for --frame (default: the keys')")
    p.add_argument("--start", type=float, help="the time of frame 0 (default: the first key's)")
    p.add_argument("--vertices", action="store_true", help="also every mesh's evaluated vertices")
    p.add_argument("--blender-axes", action="store_true", help="Blender's +Z up, not glTF's +Y up")
    p.add_argument("--bone-heuristic", default="TEMPERANCE",
                   choices=["BLENDER", "TEMPERANCE", "FORTUNE"])
    p.add_argument("-o", "--output")
    return p.parse_args(args)


def gltf_json(path):
    """The glTF JSON of a .glb (chunk 0) or a .gltf: only to read the animation's key times."""
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError as e:
        fail(f"{path}: {e.strerror}")
    try:
        if data[:4] == b"glTF":
            length, kind = struct.unpack_from("<II", data, 12)
            if kind != 0x4E4F534A:  # 'JSON'
                fail(f"{path}: the first GLB chunk is not JSON")
            return json.loads(data[20:20 + length])
        return json.loads(data)
    except (struct.error, ValueError, UnicodeDecodeError) as e:
        fail(f"{path}: not a glTF file ({e})")


def key_rate(doc, path):
    """(fps, first key time) of the first animation, from its sampler inputs' min/max (the spec
    makes min and max required on animation inputs). None when there is no animation."""
    anims = doc.get("animations") or []
    if not anims:
        return None
    try:
        accessors = doc["accessors"]
        inputs = [accessors[s["input"]] for s in anims[0]["samplers"]]
        start = min(a["min"][0] for a in inputs)
        longest = max(inputs, key=lambda a: a["count"])
        span = longest["max"][0] - longest["min"][0]
    except (KeyError, IndexError, TypeError) as e:
        fail(f"{path}: animation 0 has a sampler input without count/min/max ({e!r})")
    fps = (longest["count"] - 1) / span if span > 0 and longest["count"] > 1 else None
    return fps, start


def number(text, flag):
    try:
        v = float(text)
    except ValueError:
        fail(f"{flag} {text!r}: not a number")
    if not math.isfinite(v):
        fail(f"{flag} {text!r}: not a finite number")
    return v


def main():
    a = parse_args()
    try:
        import numpy
    except ImportError:
        fail("Blender's glTF add-on needs numpy: apt-get install python3-numpy")
    if "bool" not in vars(numpy):
        numpy.bool = bool  # removed in numpy 1.24 (back in 2.0); Blender 3.4's importer uses it
    path = os.path.abspath(a.file)
    if not os.path.isfile(path):
        fail(f"{path}: no such file")
    frames = []
    for f in a.frame:
        n = number(f, "--frame")
        if n < 0 or n != int(n):
            fail(f"--frame {f!r}: not a frame index (0, 1, 2, ...)")
        frames.append((f, int(n)))
    times = [(t, number(t, "--time")) for t in a.time]
    if not frames and not times:
        frames = [("0", 0)]

    rate = key_rate(gltf_json(path), path)
    fps = a.fps if a.fps is not None else (rate[0] if rate and rate[0] else None)
    start = a.start if a.start is not None else (rate[1] if rate else 0.0)
    if fps is None:
        if any(n != 0 for _, n in frames):
            fail(f"{path}: no animation with two keys or more, so --frame needs --fps")
        fps = 24.0
    if not (fps > 0 and math.isfinite(fps)):
        fail(f"--fps {fps}: must be a positive number")

    # The importer reads scene.render.fps (an integer) when it turns times into frames: a whole
    # rate puts every key on a whole Blender frame, so nothing is interpolated between keys.
    scene = bpy.context.scene
    scene.render.fps = max(1, min(1000, int(round(fps))))
    scene.render.fps_base = 1.0
    blender_fps = scene.render.fps

    for obj in list(bpy.data.objects):  # factory startup's cube, camera and light
        bpy.data.objects.remove(obj, do_unlink=True)
    try:
        result = bpy.ops.import_scene.gltf(filepath=path, bone_heuristic=a.bone_heuristic)
    except Exception as e:
        fail(f"{path}: Blender's glTF importer failed: {short(e)}")
    if result != {"FINISHED"}:
        fail(f"{path}: Blender's glTF importer returned {sorted(result)}")

    arms = [o for o in scene.objects if o.type == "ARMATURE"]
    meshes = [o for o in scene.objects if o.type == "MESH"] if a.vertices else []
    names = [b.name for arm in arms for b in arm.pose.bones]

    def to_out(v):
        x, y, z = v
        return [x, y, z] if a.blender_axes else [x, z, -y]

    def sample(t):
        f = t * blender_fps
        whole = math.floor(f)
        scene.frame_set(whole, subframe=f - whole)
        joints = []
        for arm in arms:
            m = arm.matrix_world
            joints += [to_out(m @ pb.matrix.translation) for pb in arm.pose.bones]
        verts = []
        if meshes:
            dg = bpy.context.evaluated_depsgraph_get()
            for obj in meshes:
                ev = obj.evaluated_get(dg)
                me = ev.to_mesh()
                m = ev.matrix_world
                verts.append([to_out(m @ v.co) for v in me.vertices])
                ev.to_mesh_clear()
        return joints, verts

    out = {
        "file": path,
        "fps": fps,
        "start": start,
        "blender_fps": blender_fps,
        "axes": "blender" if a.blender_axes else "gltf",
        "joints": names,
        "frames": {},
        "times": {},
    }
    vout = {"frames": {}, "times": {}}
    for key, n in frames:
        out["frames"][key], vout["frames"][key] = sample(start + n / fps)
    for key, t in times:
        out["times"][key], vout["times"][key] = sample(t)
    if a.vertices:
        out["meshes"] = [o.name for o in meshes]
        out["vertices"] = vout

    text = json.dumps(out, separators=(",", ":"))
    if a.output:
        dest = os.path.abspath(a.output)
        tmp = os.path.join(os.path.dirname(dest), f".{os.path.basename(dest)}.tmp{os.getpid()}")
        try:
            with open(tmp, "w") as f:
                f.write(text + "\n")
            os.replace(tmp, dest)
        except OSError as e:
            fail(f"{dest}: {e.strerror}")
    else:
        print(text)
    sys.stdout.flush()


try:
    main()
except Exception as e:
    fail(f"{type(e).__name__}: {e}")
