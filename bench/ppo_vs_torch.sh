#!/usr/bin/env bash
# Runs the PyTorch peer benchmark and `taskphase bench ppo` back to back and prints the ratios.
#
# usage: bench/ppo_vs_torch.sh [--taskphase PATH] [--peer PATH] [--arch separate|shared]
#                              [--wait-idle S] [--no-avx512]
# Both programs measure the same workloads (learners.md §9.5). The ratio is
# taskphase samples/s / torch samples/s, one per line, from this one invocation only. When the
# build targets AVX-512 the peer also runs with --avx512 and both ratios are printed. Without
# torch (apt-get install -y python3-torch python3-numpy libopenblas0-openmp) only the taskphase
# lines are printed.
set -u -o pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/.." && pwd)"
taskphase=""
peer="$root/../shared/anchors/torch_ppo_bench.py"
arch="separate"
wait_idle=0
avx512=1
while [ $# -gt 0 ]; do
  case "$1" in
    --taskphase) taskphase="$2"; shift 2 ;;
    --peer) peer="$2"; shift 2 ;;
    --arch) arch="$2"; shift 2 ;;
    --wait-idle) wait_idle="$2"; shift 2 ;;
    --no-avx512) avx512=0; shift ;;
    -h|--help) sed -n '2,11p' "$0"; exit 0 ;;
    *) echo "ppo_vs_torch.sh: unknown option $1" >&2; exit 2 ;;
  esac
done
if [ -z "$taskphase" ]; then
  for cand in "$root/build/shell/taskphase" "$root"/build*/shell/taskphase; do
    if [ -x "$cand" ]; then taskphase="$cand"; break; fi
  done
fi
if [ -z "$taskphase" ] || [ ! -x "$taskphase" ]; then
  echo "ppo_vs_torch.sh: no taskphase executable found (build it, or pass --taskphase PATH)" >&2
  exit 2
fi

tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT

echo "# machine: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ //'), $(nproc) cores"
echo "# taskphase: $taskphase"

"$taskphase" bench ppo --arch "$arch" --wait-idle "$wait_idle" | tee "$tmp/tp.txt"
isa="$(sed -n 's/.* isa=\([^ ]*\).*/\1/p' "$tmp/tp.txt" | head -1)"
echo "# taskphase build ISA: ${isa:-unknown}"

have_torch=0
if [ -f "$peer" ]; then
  for py in $(type -ap python3) /usr/bin/python3; do
    if "$py" -c 'import torch, numpy' 2>/dev/null; then have_torch=1; break; fi
  done
fi
if [ "$have_torch" = 0 ]; then
  echo "# torch peer skipped: no python3 with torch and numpy, or no $peer"
  exit 0
fi

columns="avx2"
if [ "$avx512" = 1 ] && [ "$isa" = "avx512" ]; then columns="avx2 avx512"; fi
for col in $columns; do
  flags=(--arch "$arch" --only a,b,c --wait-idle "$wait_idle")
  [ "$col" = avx512 ] && flags+=(--avx512)
  python3 "$peer" "${flags[@]}" > "$tmp/torch_$col.txt"
  echo "# torch peer ($col): $(grep -m1 '^# torch_ppo_bench' "$tmp/torch_$col.txt" | sed 's/^# //')"
  grep -v '^#' "$tmp/torch_$col.txt"
  awk -v col="$col" '
    function field(line, key,   n, i, kv) {
      n = split(line, kv, " ")
      for (i = 2; i <= n; i++) if (index(kv[i], key "=") == 1) return substr(kv[i], length(key) + 2)
      return ""
    }
    FNR == NR { if ($1 ~ /^taskphase_/) { name = substr($1, 11); tp[name] = field($0, "samples_per_s"); tpl[name] = field($0, "other_load_cores") } next }
    $1 ~ /^torch_/ {
      name = substr($1, 7)
      if (name in tp) {
        t = field($0, "samples_per_s")
        printf "ratio_%s_%s ratio=%.3f taskphase_samples_per_s=%s torch_samples_per_s=%s taskphase_other_load_cores=%s torch_other_load_cores=%s\n", \
               col, name, tp[name] / t, tp[name], t, tpl[name], field($0, "other_load_cores")
      }
    }' "$tmp/tp.txt" "$tmp/torch_$col.txt"
done
