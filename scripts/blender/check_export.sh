#!/usr/bin/env bash
# Blender as a second real client of `vkskin export`: export a clip, import the GLB with Blender's
# glTF importer (gltf_joints.py), and compare what Blender poses with vkskin's own answers:
#   joints   at frames 0, 100, 300 (those the clip has) against `vkskin pose --json`, turned into
#            the export's Y-up frame by the BVH's up axis as `vkskin info` guessed it;
#   vertices of the evaluated (Armature-modified) mesh against `vkskin skin --frame N --blend linear`
#            (the export's default blend for the mannequin).
# Also prints every line of Blender's import output that looks like a warning or an error.
#
#   scripts/blender/check_export.sh [VKSKIN] [CLIP.bvh ...]
#
# VKSKIN defaults to target/release/vkskin; the clips to the CMU walk and fight02.
# Needs: apt-get install -y --no-install-recommends blender python3-numpy
# Exit code: 0 when every difference is under 1e-4 of the figure's size, 1 otherwise, 2 for bad use.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
vk=${1:-target/release/vkskin}
shift || true
assets=${VKSKIN_ASSETS:-/work/shared/assets}
clips=("$@")
[ ${#clips[@]} -gt 0 ] || clips=("$assets/bvh/pybvh__cmu_12_01_walk.bvh" "$assets/bvh/makehuman-assets__fight02.bvh")
[ -x "$vk" ] || { echo "check_export.sh: $vk: not an executable (give the vkskin binary)" >&2; exit 2; }
py=/usr/bin/python3  # Debian's, which has python3-numpy (a pyenv python3 may not)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
status=0
for clip in "${clips[@]}"; do
  [ -f "$clip" ] || { echo "check_export.sh: $clip: no such file" >&2; exit 2; }
  name=$(basename "$clip" .bvh)
  glb=$work/$name.glb
  "$vk" export "$clip" -o "$glb"
  count=$("$vk" pose "$clip" --frame 0 --json | "$py" -c 'import json,sys; print(json.load(sys.stdin)["frame_count"])')
  up=$("$vk" info "$clip" | sed -n 's/^up axis: *\([+-]\?[XYZ]\).*/\1/p' | tr 'XYZ' 'xyz' | tr -d '+')
  frames=()
  listed=""
  for n in 0 100 300; do
    if [ "$n" -lt "$count" ]; then frames+=(--frame "$n"); listed+=" $n"; fi
  done
  echo "== $name: $count frames, up axis ${up:-?}; checking frames$listed"
  blender -b --factory-startup --python "$here/gltf_joints.py" -- "$glb" "${frames[@]}" --vertices \
    -o "$work/$name.blender.json" >"$work/$name.import.log" 2>&1 \
    || { cat "$work/$name.import.log" >&2; echo "check_export.sh: Blender could not import $glb" >&2; exit 1; }
  if grep -iE 'warn|error|traceback' "$work/$name.import.log"; then
    echo "   (Blender printed the lines above on import)"
  else
    echo "   Blender printed no warning or error on import"
  fi
  "$vk" pose "$clip" "${frames[@]}" --json >"$work/$name.pose.json"
  "$py" "$here/compare.py" joints "$work/$name.pose.json" "$work/$name.blender.json" --turn "${up:-y}" \
    | tee "$work/$name.joints.txt"
  for ((i = 1; i < ${#frames[@]}; i += 2)); do
    n=${frames[i]}
    "$vk" skin "$clip" --frame "$n" --blend linear -o "$work/$name.$n.obj" >/dev/null
    "$py" "$here/compare.py" vertices "$work/$name.$n.obj" "$work/$name.blender.json" --frame "$n" \
      | tee "$work/$name.$n.vertices.txt"
  done
  # The verdict: every "max ...% of the size" under 0.01% (1e-4 of the figure), joints and vertices.
  if ! cat "$work/$name".*.txt | "$py" -c '
import re, sys
worst = max(float(x) for x in re.findall(r"max ([0-9.e+-]+)% of the size", sys.stdin.read()))
print(f"   worst: {worst:.3g}% of the size")
sys.exit(0 if worst < 0.01 else 1)'; then
    status=1
  fi
done
exit $status
