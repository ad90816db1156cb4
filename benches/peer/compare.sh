#!/usr/bin/env bash
# Same-run comparison with lbmpy (issue "Speed"): interleaves `rheosweep bench kernel` and the
# lbmpy kernel, ROUNDS times per case, and prints the median MLUPS of each and their ratio.
# Usage: benches/peer/compare.sh [PYTHON] [ROUNDS]   (PYTHON: a Python >= 3.12 with lbmpy)
# Both programs run pinned to one core (PIN_CORE, default 0; PIN_CORE= to not pin): on a VM
# whose vCPUs differ in speed, each process otherwise lands on either and the ratio shows the
# core as much as the code (docs/performance.md, thirteenth session).
# IEEE=1 builds lbmpy's kernel with -O3 instead of pystencils' default -Ofast (no -ffast-math;
# lbmpy_kernel.py --ieee), the arithmetic rheosweep's kernel keeps.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
py="${1:-python3}"
rounds="${2:-5}"
bin="${RHEOSWEEP_BIN:-${CARGO_TARGET_DIR:-$here/../../target}/release/rheosweep}"
peer_flags=()
if [ -n "${IEEE-}" ]; then peer_flags=(--ieee); fi
pin=()
if [ -n "${PIN_CORE-0}" ] && command -v taskset >/dev/null; then pin=(taskset -c "${PIN_CORE-0}"); fi
median() { sort -g | awk '{a[NR]=$1} END {print (NR%2 ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2)}'; }
printf '%-5s %-4s %-4s %10s %12s %12s %7s\n' case prec thr ours lbmpy lbmpy_kernel ratio
for prec in f64 f32; do
  for method in trt bgk; do
    ours=(); peer=(); peerk=()
    for _ in $(seq "$rounds"); do
      ours+=("$("${pin[@]}" "$bin" bench kernel --nx 200 --ny 200 --collision "$method" --precision "$prec" --seconds 1 --json \
        | "$py" -c 'import json,sys; print(json.load(sys.stdin)["mlups"])')")
      out="$("${pin[@]}" "$py" "$here/lbmpy_kernel.py" --method "$method" --precision "$prec" ${peer_flags[@]+"${peer_flags[@]}"} --json)"
      peer+=("$(echo "$out" | "$py" -c 'import json,sys; print(json.load(sys.stdin)["mlups"])')")
      peerk+=("$(echo "$out" | "$py" -c 'import json,sys; print(json.load(sys.stdin)["kernel_mlups"])')")
    done
    o=$(printf '%s\n' "${ours[@]}" | median); p=$(printf '%s\n' "${peer[@]}" | median)
    k=$(printf '%s\n' "${peerk[@]}" | median)
    printf '%-5s %-4s %-4s %10.1f %12.1f %12.1f %7.2f\n' "$method" "$prec" 1 "$o" "$p" "$k" "$(echo "$o / $p" | bc -l)"
  done
done
