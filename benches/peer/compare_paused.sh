#!/usr/bin/env bash
# Like compare.sh, but for a machine with a long computation running: each window stops the
# processes in PAUSE_PIDS (SIGSTOP), runs ROUNDS interleaved rounds of ours and lbmpy for one
# case, and continues them (SIGCONT). Keep a window shorter than the paused workers' lease
# (30 s by default): three rounds take about 17 s.
#   usage: PAUSE_PIDS="123 456" benches/peer/compare_paused.sh PYTHON METHOD PRECISION [ROUNDS]
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
py="$1"; method="$2"; prec="$3"; rounds="${4:-3}"
bin="${RHEOSWEEP_BIN:-${CARGO_TARGET_DIR:-$here/../../target}/release/rheosweep}"
# shellcheck disable=SC2086
[ -n "${PAUSE_PIDS:-}" ] && kill -STOP $PAUSE_PIDS
trap '[ -n "${PAUSE_PIDS:-}" ] && kill -CONT $PAUSE_PIDS' EXIT
for _ in $(seq "$rounds"); do
  o=$("$bin" bench kernel --nx 200 --ny 200 --collision "$method" --precision "$prec" --seconds 1 --json \
    | "$py" -c 'import json,sys; print(round(json.load(sys.stdin)["mlups"], 1))')
  l=$("$py" "$here/lbmpy_kernel.py" --method "$method" --precision "$prec" --json \
    | "$py" -c 'import json,sys; d=json.load(sys.stdin); print(round(d["mlups"], 1), round(d["kernel_mlups"], 1))')
  echo "$method $prec ours $o lbmpy(periodic, kernel) $l"
done
