#!/usr/bin/env bash
# What a crate that depends on vkskin sees of vkskin's build: a temporary crate depending on
# this checkout by path (`default-features = false, features = ["gpu"]`, as an engine would),
# built, then built again with no change, then again after touching a file of vkskin that the
# library does not read (README.md: the issue's build.rs watched the checkout's parent folder, so
# any such change, and every build's own output, made vkskin rebuild). Reports the time of each
# build, whether the rebuilds rebuilt vkskin (`cargo build -v` prints `Fresh vkskin` when they
# did not, and reruns no build script), and every `warning:` line that comes from vkskin (the goal: none; a warning of a dependency shows in every build of
# every crate above it).
#
#   scripts/dependent_build.sh            # reuses target/dep-check (compiled dependencies kept)
#   scripts/dependent_build.sh --empty    # from an empty target folder: the whole cold build
#
# The first run in a new target folder compiles every dependency (ash, gpu-allocator, glam,
# image, gltf, faer...): that is the cold build. CARGO_TARGET_DIR overrides the target folder.
# Exit 0 when the rebuilds were fresh and vkskin
# printed no warning, 1 otherwise, 2 when a build failed.
set -euo pipefail

here="$(cd "$(dirname "$0")/.." && pwd)"
target="${CARGO_TARGET_DIR:-$here/target/dep-check}"
if [[ "${1:-}" == "--empty" ]]; then
    target="$(mktemp -d -t vkskin-dep-target.XXXXXX)"
fi
crate="$(mktemp -d -t vkskin-dependent.XXXXXX)"
trap 'rm -rf "$crate"; [[ "${1:-}" == "--empty" ]] && rm -rf "$target"' EXIT

mkdir -p "$crate/src"
cat >"$crate/Cargo.toml" <<EOF
[package]
name = "vkskin-dependent"
version = "0.0.0"
edition = "2021"
publish = false

[dependencies]
vkskin = { path = "$here", default-features = false, features = ["gpu"] }

[workspace]
EOF
# Something that uses both halves, so that nothing is optimised out of the check.
cat >"$crate/src/main.rs" <<'EOF'
fn main() {
    let rig = vkskin::rig::Rig::load("walk.bvh".as_ref(), &Default::default());
    println!("{} bytes of skinning.glsl; {}", vkskin::skin::SKINNING_GLSL.len(), rig.is_ok());
    let _ = vkskin::gpu::list_devices();
}
EOF
# The checkout's lock file, so the dependent resolves the versions vkskin is tested with.
cp "$here/Cargo.lock" "$crate/Cargo.lock"

build() {
    local log="$1"
    local start end
    start=$(date +%s%N)
    if ! (cd "$crate" && CARGO_TARGET_DIR="$target" cargo build --release -v >"$log" 2>&1); then
        echo "the dependent's build failed:" >&2
        tail -30 "$log" >&2
        exit 2
    fi
    end=$(date +%s%N)
    local ms=$(((end - start) / 1000000))
    printf '%d.%03d\n' $((ms / 1000)) $((ms % 1000))
}

first_log="$crate/first.log"
second_log="$crate/second.log"
echo "dependent crate: $crate; target folder: $target"
t1=$(build "$first_log")
echo "first build:  ${t1} s ($(grep -c '^ *Compiling' "$first_log" || true) crates compiled)"
t2=$(build "$second_log")
echo "second build (no change): ${t2} s ($(grep -c '^ *Compiling' "$second_log" || true) crates compiled)"

touch "$here/README.md"
third_log="$crate/third.log"
t3=$(build "$third_log")
echo "third build (vkskin's README.md touched): ${t3} s"

status=0
for log in "$second_log" "$third_log"; do
    name=$([[ "$log" == "$second_log" ]] && echo "no change" || echo "README touched")
    if grep -q 'Fresh vkskin' "$log" && ! grep -qE 'Compiling vkskin v|Running .*vkskin.*build-script' "$log"; then
        echo "vkskin on the rebuild ($name): Fresh (not rebuilt, build script not rerun)"
    else
        echo "vkskin on the rebuild ($name): REBUILT"
        grep -E 'Compiling vkskin v|Running .*build-script|Dirty vkskin' "$log" || true
        status=1
    fi
done
# Warnings from vkskin: its build script's `cargo:warning` lines show as `warning: vkskin@...`;
# rustc warnings of a path dependency show with its file names.
warnings=$(grep -E '^warning' "$first_log" | grep -Ei 'vkskin' | grep -v 'vkskin-dependent' || true)
if [[ -n "$warnings" ]]; then
    echo "warnings from vkskin:"
    echo "$warnings"
    status=1
else
    echo "warnings from vkskin: none"
fi
exit "$status"
