#!/usr/bin/env bash
# run.sh VENV OUTDIR: the README's main commands run with VENV's mmgen, every output kept in OUTDIR
# (a fresh solver cache inside it), for diff.py to compare two versions side by side:
#   git worktree add /tmp/old <rev> && python3 -m venv /tmp/venv-old && /tmp/venv-old/bin/pip install -e /tmp/old
#   benchmarks/compare_outputs/run.sh /tmp/venv-old /tmp/out-old
#   benchmarks/compare_outputs/run.sh .venv /tmp/out-new
#   .venv/bin/python benchmarks/compare_outputs/diff.py /tmp/out-old /tmp/out-new
set -u
venv=$1; out=$2; rm -rf "$out"; mkdir -p "$out"; cd "$out"
export MMGEN_CACHE_DIR="$out/cache" PATH="$venv/bin:$PATH"
step() { name=$1; shift; "$@" > "$name.out" 2> "$name.err"; echo "exit $?" >> "$name.out"; }
step simulate mmgen simulate -o paper.npz --csv paper_csv --plots plots
step example mmgen scenario --example -o my.toml
step simulate_my mmgen simulate my.toml --method scipy --scipy-method DOP853 --csv out/
step stalls mmgen scenario --random -N 1 -n 1 -q 1 -z 2 --seed 2 -o stalls.toml
step detours mmgen simulate stalls.toml --detours 1 --quiet -o stalls.npz
step detours_loud mmgen simulate stalls.toml --detours 1 -o stalls2.npz
step export mmgen export-params -o paper.txt
step export_my mmgen export-params my.toml -o my.txt
step verify mmgen verify -N 2 -n 2 -q 1 -z 1
step verify_json mmgen verify -N 1 -n 2 -q 1 -z 1 --json
step campaign_example mmgen campaign --example -o mine.toml
step random98 mmgen scenario --random -N 4 -n 3 -q 7 -z 7 --seed 98 -o mine98.toml
step tune mmgen tune stalls.toml -o tuned.toml --budget 6
step bad1 mmgen simulate nothere.toml
step bad2 mmgen -N 0
step bad3 mmgen verify --seed -1
step bad4 mmgen simulate --end-time -1
step help mmgen --help
step help_sim mmgen simulate --help
step help_campaign mmgen campaign --help
step help_tune mmgen tune --help
step help_export mmgen export-params --help
step help_scenario mmgen scenario --help
step help_verify mmgen verify --help
step gen mmgen -N 1 -n 1 -q 0 -z 0 -o gen
