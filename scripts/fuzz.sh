#!/usr/bin/env bash
# Kept fuzzing of vkskin's readers with libFuzzer, on the stable toolchain (fuzz/README.md says
# why not `cargo fuzz`). Runs each target for SECONDS (default 300) in turn, seeded from the
# shared real data, and keeps the corpus it grows in fuzz/corpus/TARGET for the next run.
#
#   scripts/fuzz.sh [SECONDS] [TARGET...]      TARGET: bvh, obj, mhw (default: all three)
#
# A crash is saved as fuzz/artifacts/TARGET/crash-*; rerun it with
#   fuzz/target/x86_64-unknown-linux-gnu/release/TARGET fuzz/artifacts/TARGET/crash-...
# and make it a regression test (tests/bvh_fuzz.rs, tests/mesh_fuzz.rs) before fixing it.
set -euo pipefail
cd "$(dirname "$0")/../fuzz"

seconds="${1:-300}"
shift || true
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(bvh obj mhw)
assets="${VKSKIN_ASSETS:-$PWD/../../shared/assets}"

# The flags cargo-fuzz passes, without the -Z ones that need nightly: SanitizerCoverage's
# counters and comparison tracing, which libFuzzer (built by libfuzzer-sys) reads. `--target`
# keeps them off build scripts and proc macros, which are not linked with libFuzzer.
# debug-assertions and overflow-checks turn silent wrap-arounds into findings.
host="$(rustc -vV | sed -n 's/^host: //p')"
export RUSTFLAGS="-Cpasses=sancov-module -Cllvm-args=-sanitizer-coverage-level=4 \
-Cllvm-args=-sanitizer-coverage-inline-8bit-counters -Cllvm-args=-sanitizer-coverage-pc-table \
-Cllvm-args=-sanitizer-coverage-trace-compares --cfg fuzzing -Cdebug-assertions -Coverflow-checks"
cargo build --release --bins --target "$host"

seed() { # TARGET: copies the real files of its kind into the corpus, once
    local dir="corpus/$1"
    mkdir -p "$dir"
    [ -d "$assets" ] || { echo "fuzz.sh: no shared assets at $assets; seeding from the repository only" >&2; }
    case "$1" in
        bvh) cp -n ../examples/*.bvh "$dir/" 2>/dev/null || true
             [ -d "$assets" ] && find "$assets/bvh" -name '*.bvh' -size -2M -exec cp -n {} "$dir/" \; ;;
        obj) [ -d "$assets" ] && find "$assets/mesh" -name '*.obj' -size -4M -exec cp -n {} "$dir/" \;
             printf 'v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\ng a b\nf 1 2 3\no c\nf -1 -2/1 -3//2 4/1/1\n' > "$dir/tiny.obj" ;;
        mhw) [ -d "$assets" ] && find "$assets/mesh" -name '*.mhw' -size -4M -exec cp -n {} "$dir/" \;
             printf '{"weights": {"root": [[0, 1.0], [1, 0.5]], "spine": [[1, 0.5], [2, 1]], "head": [[3, 1e-3]]}}' > "$dir/tiny.mhw" ;;
    esac
}

# Issue 19's extreme numbers, as seeds the fuzzer starts from (it mutates around them): a
# skeleton of 1e-20 and one of 1e-9 (the mannequin's grid), an OFFSET of 3e19 and of 3e38, a
# rotation of 3e38 degrees, frame times of 1e-320 and 1e300, `Frames: 0`; a triangle with legs
# of 1e20 and one of 1e-20 (the flat normal).
extreme() { # TARGET: writes the extreme-number seeds into its corpus (always, they are tiny)
    local dir="corpus/$1"
    case "$1" in
        bvh)
            # figure UNIT FOREARM_OFFSET LAST_ROTATION FRAMES FRAME_TIME
            figure() {
                local u="$1"
                printf 'HIERARCHY\nROOT Hips\n{\nOFFSET 0 %s 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n' "$u"
                printf 'JOINT Spine\n{\nOFFSET 0 %s 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n' "$u"
                printf 'JOINT Head\n{\nOFFSET 0 %s 0\nCHANNELS 3 Zrotation Xrotation Yrotation\nEnd Site\n{\nOFFSET 0 %s 0\n}\n}\n' "$u" "$u"
                printf 'JOINT Arm\n{\nOFFSET %s 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\nEnd Site\n{\nOFFSET %s 0 0\n}\n}\n}\n' "$2" "$u"
                printf 'JOINT Leg\n{\nOFFSET 0 -%s 0\nCHANNELS 3 Zrotation Xrotation Yrotation\nEnd Site\n{\nOFFSET 0 -%s 0\n}\n}\n}\n' "$u" "$u"
                printf 'MOTION\nFrames: %s\nFrame Time: %s\n' "$4" "$5"
                printf '0 %s 0 0 0 0 0 0 0 0 0 0 %s 0 0 0 0 0\n' "$u" "$3"
            }
            figure 1 1 0 1 0.0333333 > "$dir/extreme-normal.bvh"
            figure 1e-20 1e-20 0 1 0.0333333 > "$dir/extreme-size-1e-20.bvh"
            figure 1e-9 1e-9 0 1 0.0333333 > "$dir/extreme-size-1e-9.bvh"
            figure 1 3e19 0 1 0.0333333 > "$dir/extreme-offset-3e19.bvh"
            figure 1 3e38 0 1 0.0333333 > "$dir/extreme-offset-3e38.bvh"
            figure 1 1 3e38 1 0.0333333 > "$dir/extreme-rotation-3e38.bvh"
            figure 1 1 0 1 1e-320 > "$dir/extreme-frame-time-1e-320.bvh"
            figure 1 1 0 1 1e300 > "$dir/extreme-frame-time-1e300.bvh"
            figure 1 1 0 0 0.0333333 > "$dir/extreme-frames-0.bvh" ;;
        obj)
            printf 'v 0 0 0\nv 1e20 0 0\nv 0 1e20 0\nf 1 2 3\n' > "$dir/extreme-legs-1e20.obj"
            printf 'v 0 0 0\nv 1e-20 0 0\nv 0 1e-20 0\nf 1 2 3\n' > "$dir/extreme-legs-1e-20.obj"
            printf 'v -3e38 0 0\nv 3e38 0 0\nv 0 3e38 0\nf 1 2 3\n' > "$dir/extreme-legs-3e38.obj" ;;
        mhw)
            printf '{"weights": {"root": [[0, 1e38], [1, 1e-38]], "spine": [[1, 3e38], [2, 1e-320]]}}' > "$dir/extreme-weights.mhw" ;;
    esac
}

failed=()
for t in "${targets[@]}"; do
    seed "$t"
    extreme "$t"
    mkdir -p "artifacts/$t"
    echo "== $t: ${seconds} s (full log: fuzz/artifacts/$t/fuzz.log)"
    # -max_len: the real seeds are up to a few MB; libFuzzer mutates the first max_len bytes.
    # -rss_limit_mb / -timeout: an input that allocates gigabytes or hangs is a finding too.
    if ! "target/$host/release/$t" "corpus/$t" \
        -artifact_prefix="artifacts/$t/" -max_total_time="$seconds" \
        -max_len=65536 -rss_limit_mb=2048 -timeout=10 -print_final_stats=1 \
        > "artifacts/$t/fuzz.log" 2>&1; then
        failed+=("$t")
    fi
    grep -E '^(#[0-9]+.*DONE|stat::number_of_executed_units|stat::new_units_added|SUMMARY|Test unit written|==[0-9]+== ERROR)' \
        "artifacts/$t/fuzz.log" || true
    echo "corpus: $(ls "corpus/$t" | wc -l) inputs"
done
if [ ${#failed[@]} -gt 0 ]; then
    echo "fuzz.sh: findings in: ${failed[*]} (see fuzz/artifacts/)" >&2
    exit 1
fi
