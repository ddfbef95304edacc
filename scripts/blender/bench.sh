#!/usr/bin/env bash
# Issue 16's race, as whole processes: Blender's BVH import + glTF export (bvh_to_gltf.py) against
# `vkskin export`, on the CMU walk and on fight02, in one hyperfine run so both see the same load.
#
#   scripts/blender/bench.sh [VKSKIN] [RUNS]
#
# VKSKIN: the vkskin binary (default target/release/vkskin; "none" times Blender alone).
# RUNS: at least this many runs per command (default 3: Blender gets about that many, vkskin as
# many as fit in hyperfine's 3 s; one warm-up run each first, so the page cache is warm for both:
# Blender's first run after boot reads ~600 MB of its own files and is slower than any later one).
# Also times Blender doing nothing (start-up and quit) to show how much of its time is start-up.
# Needs: apt-get install -y --no-install-recommends blender python3-numpy hyperfine
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
vk=${1:-target/release/vkskin}
runs=${2:-3}
assets=${VKSKIN_ASSETS:-/work/shared/assets}
walk=$assets/bvh/pybvh__cmu_12_01_walk.bvh
fight=$assets/bvh/makehuman-assets__fight02.bvh
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
for f in "$walk" "$fight"; do
  [ -f "$f" ] || { echo "bench.sh: $f: no such file (set VKSKIN_ASSETS)" >&2; exit 2; }
done
echo "machine: $(nproc) CPUs, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ //')," \
  "family $(grep -m1 'cpu family' /proc/cpuinfo | cut -d: -f2- | tr -d ' ')" \
  "model $(grep -m1 '^model' /proc/cpuinfo | cut -d: -f2- | tr -d ' '); load: $(cut -d' ' -f1-3 /proc/loadavg)"
bl="blender -b --factory-startup --python $here/bvh_to_gltf.py --"
cmds=(-n blender-startup-only "blender -b --factory-startup --python-expr pass"
      -n blender-walk "$bl $walk $out/walk_blender.glb"
      -n blender-fight02 "$bl $fight $out/fight02_blender.glb")
if [ "$vk" != none ]; then
  [ -x "$vk" ] || { echo "bench.sh: $vk: not an executable (give the vkskin binary, or none)" >&2; exit 2; }
  cmds+=(-n vkskin-walk "$vk export $walk -o $out/walk_vkskin.glb"
         -n vkskin-fight02 "$vk export $fight -o $out/fight02_vkskin.glb")
fi
hyperfine --warmup 1 --min-runs "$runs" --export-markdown "$out/bench.md" "${cmds[@]}" >&2
cat "$out/bench.md"
echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)"
