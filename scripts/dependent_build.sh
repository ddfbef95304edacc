#!/usr/bin/env bash
# What a crate that depends on vkskin sees of vkskin's build: a temporary crate depending on
# this checkout by path (`default-features = false, features = ["gpu"]`, as an engine would),
# built, then built again with no change. Reports the time of each build, whether the second
# rebuilt vkskin (`cargo build -v` prints `Fresh vkskin` when it did not), and every `warning:`
# line that comes from vkskin (the goal: none; a warning of a dependency shows in every build of
# every crate above it).
#
#   scripts/dependent_build.sh            # reuses target/dep-check (compiled dependencies kept)
#   scripts/dependent_build.sh --empty    # from an empty target folder: the whole cold build
#
# CARGO_TARGET_DIR overrides the target folder. Exit 0 when the rebuild was fresh and vkskin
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

status=0
if grep -q 'Fresh vkskin' "$second_log"; then
    echo "vkskin on the rebuild: Fresh (not rebuilt, build script not rerun)"
else
    echo "vkskin on the rebuild: REBUILT"
    grep -E 'Compiling vkskin|Running .*build-script|Dirty vkskin' "$second_log" || true
    status=1
fi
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
