#!/usr/bin/env bash
# Runs `taskphase bench offpolicy` and its PyTorch peer (bench/torch_off_policy.py) back to back
# and prints the ratios, taskphase updates/s over torch updates/s, from this one invocation only.
#
# usage: bench/off_policy_vs_torch.sh [--taskphase PATH] [--torch-threads N] [--wait-idle S]
# The taskphase update runs on one thread; the peer gets --torch-threads (default 1; 2 is the
# whole machine here). Without torch (tools/install-deps.sh --bench installs it) only the
# taskphase lines are printed.
set -u -o pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/.." && pwd)"
taskphase=""
threads=1
wait_idle=0
while [ $# -gt 0 ]; do
  case "$1" in
    --taskphase) taskphase="$2"; shift 2 ;;
    --torch-threads) threads="$2"; shift 2 ;;
    --wait-idle) wait_idle="$2"; shift 2 ;;
    -h|--help) sed -n '2,8p' "$0"; exit 0 ;;
    *) echo "off_policy_vs_torch.sh: unknown option $1" >&2; exit 2 ;;
  esac
done
if [ -z "$taskphase" ]; then
  for cand in "$root/build/shell/taskphase" "$root"/build*/shell/taskphase; do
    if [ -x "$cand" ]; then taskphase="$cand"; break; fi
  done
fi
if [ -z "$taskphase" ] || [ ! -x "$taskphase" ]; then
  echo "off_policy_vs_torch.sh: no taskphase executable found (build it, or pass --taskphase PATH)" >&2
  exit 2
fi
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
echo "# machine: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ //'), $(nproc) cores"
"$taskphase" bench offpolicy --wait-idle "$wait_idle" | tee "$tmp/tp.txt"
py=""
for cand in $(type -ap python3) /usr/bin/python3; do
  if "$cand" -c 'import torch' 2>/dev/null; then py="$cand"; break; fi
done
if [ -z "$py" ]; then
  echo "# torch peer skipped: no python3 with torch"
  exit 0
fi
"$py" "$here/torch_off_policy.py" --threads "$threads" | tee "$tmp/torch.txt"
for w in $(sed -n 's/^taskphase_\([^ ]*\) .*/\1/p' "$tmp/tp.txt"); do
  a=$(sed -n "s/^taskphase_$w .*updates_per_s=\([^ ]*\).*/\1/p" "$tmp/tp.txt")
  b=$(sed -n "s/^torch_$w .*updates_per_s=\([^ ]*\).*/\1/p" "$tmp/torch.txt")
  [ -n "$a" ] && [ -n "$b" ] && awk -v w="$w" -v a="$a" -v b="$b" -v t="$threads" \
    'BEGIN { printf "ratio_%s taskphase/torch=%.2f (torch threads %s)\n", w, a / b, t }'
done
