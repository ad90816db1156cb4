#!/usr/bin/env bash
# The figures of docs/reproduction.md at "standard" accuracy (R0 = 15), through a server and a
# second worker process on one SQLite file, so that checkpoints carry them across sittings:
# rerun the same command after a stop and the queue continues where it was (finished points
# come from the server's results, running ones from their checkpoints).
#
#   benches/repro/standard.sh BINARY DIR [FIGURES...]     (default: fig1 fig3 fig4 fig5 fig6 fig7 fig8 fig9)
#
# Writes DIR/db.sqlite, DIR/serve.log, DIR/worker.log and the figures to docs/reproduction/.
# fig9 reuses fig6's N = 3, 6, 9 runs, and fig7's Ca = 10 curve fig6's N = 6 one (same job
# identities), so order matters little. About 9 CPU h on the 2-core machine (docs/reproduction.md).
set -euo pipefail
bin=$(readlink -f "$1"); dir=$(readlink -f "$2"); shift 2
figs=("$@"); [ ${#figs[@]} -gt 0 ] || figs=(fig1 fig3 fig4 fig5 fig6 fig7 fig8 fig9)
cd "$(dirname "$0")/../.."
mkdir -p "$dir"
port=${PORT:-18081}
db="sqlite://$dir/db.sqlite"
RHEOSWEEP_CHECKPOINT_EVERY_S=120 nice -n 5 "$bin" serve --bind "127.0.0.1:$port" --database "$db" --workers 1 \
  >>"$dir/serve.log" 2>&1 &
serve=$!
sleep 2
nice -n 5 "$bin" worker --database "$db" --workers 1 >>"$dir/worker.log" 2>&1 &
worker=$!
trap 'kill -TERM $worker $serve 2>/dev/null; wait $worker $serve 2>/dev/null || true' EXIT
for f in "${figs[@]}"; do
  "$bin" reproduce "$f" --accuracy standard --server "http://127.0.0.1:$port" 2>&1 | tee -a "$dir/reproduce.log"
done
