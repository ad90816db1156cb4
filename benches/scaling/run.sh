#!/usr/bin/env bash
# Throughput of 1, 2 and 3 `rheosweep worker` processes (one job thread each) against one
# server with no job threads of its own, on a fresh PostgreSQL database (or on $DATABASE).
#   usage: benches/scaling/run.sh [BINARY] [JOBS]
# Each round submits a fresh sweep of JOBS small single-vesicle jobs (a `seed`-free Λ axis
# shifted per round so nothing is cached), starts N workers with --once and times until the
# last one exits (the queue is empty and every job has ended). Prints one line per N.
set -euo pipefail
cd "$(dirname "$0")/../.."
bin="${1:-target/release/rheosweep}"
jobs="${2:-12}"
db="rs_scaling_$$"
if [ -n "${DATABASE:-}" ]; then
  url="$DATABASE"   # e.g. sqlite:///tmp/scaling.sqlite, to compare the backends
else
  admin="${DATABASE_ADMIN:-$(.ci/postgres)}"
  psql "$admin" -qc "CREATE DATABASE $db" >/dev/null
  url="${admin%/*}/$db"
fi
export RUST_LOG=warn RHEOSWEEP_PROGRESS_EVERY_S=0.5 RHEOSWEEP_CHECKPOINT_EVERY_S=30
out=$(mktemp -d)
"$bin" serve --bind 127.0.0.1:0 --database "$url" --workers 0 >"$out/serve" 2>"$out/serve.err" &
server=$!
cleanup() {
  kill "$server" 2>/dev/null || true
  wait "$server" 2>/dev/null || true
  rm -rf "$out"
  [ -n "${DATABASE:-}" ] || psql "$admin" -qc "DROP DATABASE IF EXISTS $db" >/dev/null
}
trap cleanup EXIT
for _ in $(seq 100); do grep -q listening "$out/serve" 2>/dev/null && break; sleep 0.1; done
api=$(sed -n 's/^listening on //p' "$out/serve")
echo "# $(nproc) cores; $jobs jobs per round (r0 = 8, Re = 0.2, one vesicle, strain 60); backend ${url%%:*}"
printf "%-8s %10s %12s %10s\n" workers wall_s jobs_per_min speedup
base=""
for n in 1 2 3; do
  lambdas=$(python3 -c "print(','.join(str(1.0 + 0.01*$n + 0.5*i) for i in range($jobs)))")
  cat >"$out/sweep.json" <<JSON
{"name": "scaling-$n", "base": {"r0": 8, "re": 0.2, "confinement": 0.25, "strain_skip": 20, "strain_end": 60},
 "axes": {"lambda": [$lambdas]}}
JSON
  "$bin" sweep submit "$out/sweep.json" --server "$api" >/dev/null 2>&1
  t0=$(date +%s.%N)
  pids=()
  for _ in $(seq "$n"); do "$bin" worker --database "$url" --workers 1 --once >/dev/null & pids+=($!); done
  for p in "${pids[@]}"; do wait "$p"; done
  t1=$(date +%s.%N)
  wall=$(python3 -c "print(f'{$t1 - $t0:.1f}')")
  [ -z "$base" ] && base=$wall
  python3 -c "print(f'{$n:<8} {$wall:>10} {60*$jobs/$wall:>12.1f} {$base/$wall:>10.2f}')"
done
