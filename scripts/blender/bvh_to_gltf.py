"""Blender's own BVH -> glTF conversion, headless: the baseline `vkskin export` is timed against.

    blender -b --factory-startup --python scripts/blender/bvh_to_gltf.py -- IN.bvh OUT.glb

What it does, in Blender's own words: File > Import > Motion Capture (.bvh) with the defaults a
person would keep, except the two that make the clip whole (the scene takes the BVH's frame rate
and its length), then File > Export > glTF 2.0 (.glb) with animation, +Y up. Nothing else: this is
the work a user does by hand, so its time is a fair baseline for "BVH in, GLB out".

Two things are needed for it to run at all on Debian's blender 3.4 (python 3.11):
- the BVH importer opens the file with mode 'rU', which Python 3.11 removed (ValueError). We wrap
  builtins.open for the length of the import and map 'rU' to 'r' (universal newlines are the
  default in Python 3 anyway), so Blender's own files stay untouched;
- the glTF add-on imports numpy: Debian's python3-numpy must be installed.

Frames and times: the BVH importer puts BVH frame i at Blender frame 1 + i (its start frame cannot
go below 1), and the glTF exporter writes frame f at time f / fps. So in Blender's GLB, BVH frame i
is at time (i + 1) / fps, one frame later than the BVH's own i * frame_time. gltf_joints.py counts
frames from the animation's first key, which undoes that shift.

Bad input gets one line on stderr naming the file, and exit code 2 (Blender itself would print a
traceback and exit 0, so the script catches everything). The GLB is written to a temporary name
beside OUT and renamed, so OUT is never half written.
"""

import builtins
import os
import re
import sys
import time

import bpy


def short(e):
    """One line for an exception: an operator's RuntimeError carries Blender's whole traceback,
    whose last 'SomethingError: ...' line is the cause."""
    lines = [ln.strip() for ln in str(e).splitlines() if ln.strip()]
    causes = [ln for ln in lines if re.match(r"^[A-Za-z_.]*(Error|Exception): ", ln)]
    return (causes[-1] if causes else (lines[0] if lines else type(e).__name__))[:300]


def fail(msg):
    print(f"bvh_to_gltf: {msg}", file=sys.stderr)
    sys.stderr.flush()
    sys.stdout.flush()
    # os._exit: SystemExit inside Blender's --python is caught by Blender, which goes on (and
    # would exit 0 in background mode). The exit code is the only thing a caller can test.
    os._exit(2)


def script_args():
    argv = sys.argv
    if "--" not in argv:
        return []
    return argv[argv.index("--") + 1:]


def main():
    args = script_args()
    if len(args) != 2:
        fail("usage: blender -b --factory-startup --python bvh_to_gltf.py -- IN.bvh OUT.glb")
    src, out = (os.path.abspath(a) for a in args)
    if not os.path.isfile(src):
        fail(f"{src}: no such file")
    if not out.lower().endswith(".glb"):
        fail(f"{out}: the output must end in .glb (Blender's exporter would add .glb itself)")

    t0 = time.perf_counter()
    # An empty scene: factory startup has a cube, a camera and a light, which the exporter would
    # write as well.
    for obj in list(bpy.data.objects):
        bpy.data.objects.remove(obj, do_unlink=True)

    real_open = builtins.open

    def open_without_rU(file, mode="r", *a, **k):
        # 'rU' was Python 2's universal newlines; Python 3 reads text that way by default.
        if mode == "rU":
            mode = "r"
        return real_open(file, mode, *a, **k)

    builtins.open = open_without_rU
    try:
        result = bpy.ops.import_anim.bvh(
            filepath=src,
            update_scene_fps=True,  # the scene's fps becomes the BVH's (120 for the CMU walk)
            update_scene_duration=True,  # else the exporter clips to the factory 1..250 frames
        )
    except Exception as e:  # the importer raises on malformed files (IndexError, ValueError, ...)
        fail(f"{src}: Blender's BVH importer failed: {short(e)}")
    finally:
        builtins.open = real_open
    if result != {"FINISHED"}:
        fail(f"{src}: Blender's BVH importer returned {sorted(result)}")
    arms = [o for o in bpy.data.objects if o.type == "ARMATURE"]
    if len(arms) != 1:
        fail(f"{src}: the import made {len(arms)} armatures, expected 1")
    action = arms[0].animation_data.action if arms[0].animation_data else None
    if action is None:
        fail(f"{src}: the import made no animation")
    # Export exactly the keyed frames: the importer sets frame_end one past the last key, and
    # action.frame_range stretches a one-key action to two frames; the curves' own ranges do not.
    scene = bpy.context.scene
    ranges = [fc.range() for fc in action.fcurves]
    first = int(round(min(r[0] for r in ranges)))
    last = int(round(max(r[1] for r in ranges)))
    scene.frame_start, scene.frame_end = first, last
    t1 = time.perf_counter()

    tmp = os.path.join(os.path.dirname(out), f".{os.path.basename(out)}.tmp{os.getpid()}.glb")
    try:
        result = bpy.ops.export_scene.gltf(
            filepath=tmp,
            export_format="GLB",
            export_animations=True,
            export_yup=True,  # glTF's +Y up (the default; the importer turned the BVH to +Z up)
        )
        if result != {"FINISHED"}:
            raise RuntimeError(f"the exporter returned {sorted(result)}")
        os.replace(tmp, out)
    except Exception as e:
        if os.path.exists(tmp):
            os.remove(tmp)
        fail(f"{out}: Blender's glTF exporter failed: {short(e)}")
    t2 = time.perf_counter()
    print(
        f"bvh_to_gltf: {src} -> {out}: {len(arms[0].data.bones)} bones, frames {first}..{last} "
        f"at {scene.render.fps / scene.render.fps_base:.3f} fps; "
        f"import {t1 - t0:.2f} s, export {t2 - t1:.2f} s (inside Blender, start-up not counted)"
    )
    sys.stdout.flush()


try:
    main()
except Exception as e:  # anything unforeseen still gets one line and exit 2, not a traceback
    fail(f"{type(e).__name__}: {e}")
