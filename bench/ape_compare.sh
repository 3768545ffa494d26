#!/usr/bin/env bash
# Side by side in one run: the APE pose networks' training step and inference in graspose
# (bench/ape_compare_bench.cpp) vs. the same networks in plain torch.nn
# (bench/ape_torch_compare.py) on Debian's python3-torch, which wraps the same libtorch 1.13
# shared libraries graspose links. Prints a Markdown table with the ratios python / graspose
# (> 1 means graspose is faster).
#
#   cmake -S . -B build-bench -DCMAKE_BUILD_TYPE=Release -DGRASPOSE_BUILD_BENCH=ON
#   cmake --build build-bench -j2 --target ape_compare_bench
#   bench/ape_compare.sh [--threads 2] [--rounds 2] [--build-dir build-bench] [--raw FILE]
#                        [--warmup 3] [--train-iters 20] [--infer-iters 100]
#
# Before timing it checks that both sides build the same architectures: the parameter names
# and shapes printed by --dump-params must be identical.
#
# Runs are interleaved to share out the noise of a busy machine: each round runs every network
# once per variant, one process each, network by network, and the variant order is reversed
# every other round. Each process reports the median and the fastest of its timed iterations.
# The first table shows the median over rounds of the medians, with the median over rounds of
# the per-round ratios (each ratio pairs runs made seconds apart); the second the fastest
# iteration over all rounds and their ratio. On a shared machine trust the second more: other
# load only ever adds time, and two OpenMP pools spinning on too few cores can slow a whole
# process down many times over (seen here: 5 s instead of 60 ms per step).
#
# The two Python rows: graspose's processes start with core::SetUpProcess, which turns off
# glibc's mmap for large blocks (M_MMAP_MAX = 0) and raises M_TRIM_THRESHOLD to 1 GiB
# (ProcessConfig::trim_threshold_bytes), because libtorch allocates its big tensors by mmap
# every step and freshly mapped memory is slow to touch on our VMs (ARCHITECTURE.md, "Runtime
# facts"). "python" is the script run as a user would run it (glibc defaults), so that row shows
# what a PyTorch user would see. "python+malloc" applies the same two settings through glibc's
# environment variables (MALLOC_MMAP_MAX_, MALLOC_TRIM_THRESHOLD_), so that row compares the
# front ends alone, with the allocator configured alike on both sides. (At these network sizes
# glibc's default dynamic mmap threshold already keeps the tensors on the heap after the first
# step; strace shows the defaults still grow and trim the heap ~10 times per training step, the
# settings not at all. The two Python rows came out within noise of each other.)
set -euo pipefail
cd "$(dirname "$0")/.."

threads=2
rounds=2
build_dir=build-bench
raw_file=""
warmup=3
train_iters=20
infer_iters=100
while (($# > 0)); do
  case "$1" in
    --threads) threads="$2"; shift 2 ;;
    --rounds) rounds="$2"; shift 2 ;;
    --build-dir) build_dir="$2"; shift 2 ;;
    --raw) raw_file="$2"; shift 2 ;;
    --warmup) warmup="$2"; shift 2 ;;
    --train-iters) train_iters="$2"; shift 2 ;;
    --infer-iters) infer_iters="$2"; shift 2 ;;
    *) echo "ape_compare.sh: unknown argument '$1' (see the header of $0)" >&2; exit 1 ;;
  esac
done
if ! [[ "$threads" =~ ^[1-9][0-9]*$ && "$rounds" =~ ^[1-9][0-9]*$ ]]; then
  echo "ape_compare.sh: --threads ($threads) and --rounds ($rounds) must be integers >= 1" >&2
  exit 1
fi

bench_bin="$build_dir/bench/ape_compare_bench"
# Debian's interpreter: python3-torch installs there (a pyenv python3 on PATH has no torch).
python=/usr/bin/python3
script=bench/ape_torch_compare.py
# glibc M_TRIM_THRESHOLD that core::SetUpProcess sets (ProcessConfig default, 1 << 30 bytes).
trim_threshold_bytes=$((1 << 30))
networks=(detector position depth rotation)
iteration_flags=(--warmup "$warmup" --train-iters "$train_iters" --infer-iters "$infer_iters")

if [[ ! -x "$bench_bin" ]]; then
  echo "ape_compare.sh: $bench_bin not found; build it with" >&2
  echo "  cmake --build $build_dir -j2 --target ape_compare_bench" >&2
  exit 1
fi
if ! "$python" -c "import torch" 2>/dev/null; then
  echo "ape_compare.sh: $python cannot import torch; install python3-torch (scripts/setup.sh)" >&2
  exit 1
fi

work_dir=$(mktemp -d)
trap 'rm -rf "$work_dir"' EXIT

# Same architectures on both sides, parameter by parameter.
"$bench_bin" --dump-params 2>/dev/null >"$work_dir/params_cpp.txt"
"$python" "$script" --dump-params >"$work_dir/params_python.txt"
if ! diff -u "$work_dir/params_cpp.txt" "$work_dir/params_python.txt" >"$work_dir/params.diff"; then
  echo "ape_compare.sh: the networks differ (parameter names or shapes):" >&2
  cat "$work_dir/params.diff" >&2
  exit 1
fi

# run_variant VARIANT ROUND NETWORK: one process; its JSON line, tagged, goes to results.txt.
run_variant() {
  local variant="$1" round="$2" network="$3" line
  local flags=(--threads "$threads" --network "$network" "${iteration_flags[@]}")
  case "$variant" in
    graspose) line=$("$bench_bin" "${flags[@]}" 2>/dev/null) ;;
    python) line=$("$python" "$script" "${flags[@]}") ;;
    python+malloc)
      line=$(MALLOC_MMAP_MAX_=0 MALLOC_TRIM_THRESHOLD_="$trim_threshold_bytes" \
        "$python" "$script" "${flags[@]}") ;;
  esac
  echo "$variant $round $line" >>"$work_dir/results.txt"
}

echo "ape_compare.sh: $threads threads, $rounds rounds, ${iteration_flags[*]}; load: $(uptime)" >&2
for ((round = 1; round <= rounds; ++round)); do
  variants=(graspose python python+malloc)
  if ((round % 2 == 0)); then variants=(python+malloc python graspose); fi
  for network in "${networks[@]}"; do
    for variant in "${variants[@]}"; do
      echo "  round $round/$rounds: $network, $variant" >&2
      run_variant "$variant" "$round" "$network"
    done
  done
done
if [[ -n "$raw_file" ]]; then cp "$work_dir/results.txt" "$raw_file"; fi

"$python" - "$work_dir/results.txt" "$threads" "$rounds" <<'EOF'
import json
import statistics
import sys

path, threads, rounds = sys.argv[1], sys.argv[2], sys.argv[3]
results = {}  # (variant, network) -> {round: record}
for line in open(path):
    variant, round_, record = line.split(" ", 2)
    record = json.loads(record)
    results.setdefault((variant, record["name"]), {})[int(round_)] = record
networks = ["detector", "position", "depth", "rotation"]


def over_rounds(variant, network, key):
    return statistics.median(r[key] for r in results[(variant, network)].values())


def ratio(variant, network, key):
    base = results[("graspose", network)]
    other = results[(variant, network)]
    return statistics.median(other[k][key] / base[k][key] for k in base if k in other)


def fastest(variant, network, key):
    return min(r[key] for r in results[(variant, network)].values())


def fastest_ratio(variant, network, key):
    return fastest(variant, network, key) / fastest("graspose", network, key)


def table(suffix, title, value, ratio):
    train, infer = "train_step_ms" + suffix, "infer_ms" + suffix
    print(f"\n{title}\n")
    print("| network | params (graspose / python) | python run | train step ms graspose | "
          "python | ratio | inference ms graspose | python | ratio |")
    print("|---|---|---|---|---|---|---|---|---|")
    for network in networks:
        cpp_params = next(iter(results[("graspose", network)].values()))["params"]
        for variant in ["python", "python+malloc"]:
            py_params = next(iter(results[(variant, network)].values()))["params"]
            print(f"| {network} | {cpp_params} / {py_params} | {variant} | "
                  f"{value('graspose', network, train):.1f} | "
                  f"{value(variant, network, train):.1f} | "
                  f"{ratio(variant, network, train):.2f} | "
                  f"{value('graspose', network, infer):.2f} | "
                  f"{value(variant, network, infer):.2f} | "
                  f"{ratio(variant, network, infer):.2f} |")


print(f"{threads} threads, batch 32 training / batch 1 inference, {rounds} interleaved rounds; "
      "ratio = python / graspose (> 1: graspose faster), the median of the per-round ratios.")
table("", "Median iteration per process, median over rounds:", over_rounds, ratio)
table("_min", "Fastest iteration over all rounds (less sensitive to other load):", fastest,
      fastest_ratio)
EOF
