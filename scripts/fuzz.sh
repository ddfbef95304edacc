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

failed=()
for t in "${targets[@]}"; do
    seed "$t"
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
