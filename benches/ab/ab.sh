#!/usr/bin/env bash
# In-process A/B of the simulation core against an earlier commit (docs/performance.md,
# fourteenth session). Builds one program that links both versions of vesicle-lbm (this
# checkout's, and BASE's in a temporary worktree, its version renamed so that Cargo accepts
# both), and steps the same run with each in alternating sample blocks (ABBA), pinned to one
# core. Both runs compute the same bits when the change keeps them (checked at the end), so each
# block pair does the same work under nearly the same host conditions: on a VM whose speed
# drifts by ±20 % between runs, separate processes cannot resolve a change of a few per cent.
# (The program is abx.rs, not main.rs, which Cargo would take for a bench target of the root
# package.)
# Usage: benches/ab/ab.sh BASE [ROUNDS] [PARAMS_JSON]
#   BASE: a commit; ROUNDS: sample-block pairs (default 200); PARAMS_JSON: the run's
#   parameters, as in a job's "params" (default: the paper-size case of `bench run`, f32), or
#   box:PRECISION:COLLISION:NX:NY:STEPS[:PATH] for the fluid alone in the periodic box of
#   `bench kernel` (e.g. box:f64:trt:200:200:200:avx2; PATH avx512, avx2 or portable
#   forces a kernel path), for changes to the kernel.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
repo="$(cd "$here/../.." && pwd)"
base="${1:?usage: ab.sh BASE [ROUNDS] [PARAMS_JSON]}"
rounds="${2:-200}"
params="${3:-}"
work="${AB_WORK:-/tmp/rheosweep-ab}"
target="${AB_TARGET_DIR:-$work/target}"
mkdir -p "$work"
old="$work/base"
if [ -d "$old" ]; then git -C "$repo" worktree remove --force "$old"; fi
git -C "$repo" worktree add --detach "$old" "$base" >/dev/null
sed -i 's/^version = ".*"/version = "0.0.0-base"/' "$old/crates/vesicle-lbm/Cargo.toml"
mkdir -p "$work/abx/src"
cp "$here/abx.rs" "$work/abx/src/main.rs"
cat > "$work/abx/Cargo.toml" <<TOML
[package]
name = "abx"
version = "0.1.0"
edition = "2021"

[dependencies]
new = { package = "vesicle-lbm", path = "$repo/crates/vesicle-lbm" }
old = { package = "vesicle-lbm", path = "$old/crates/vesicle-lbm" }
serde_json = "1"

[profile.release]
overflow-checks = false
debug = "line-tables-only"

[workspace]
TOML
CARGO_TARGET_DIR="$target" cargo build --release --manifest-path "$work/abx/Cargo.toml" >&2
if [ -z "$params" ]; then
  params='{"aspect":1.0,"ca":10.0,"collision":"trt","confinement":0.2,"init":"shear","kappa_a":0.01,"kappa_p":3.0,"kernel":"peskin4","lambda":4.0,"min_window":20.0,"node_spacing":1.0,"precision":"f32","r0":20.0,"re":0.5,"sample_every":0.1,"seed":1,"snapshots":[],"stop":"fixed","strain_end":208.33333333333334,"strain_skip":62.5,"swelling":0.8,"tau_out":1.0,"threads":1,"tolerance":0.01,"trt_magic":0.1875}'
fi
pin=()
if command -v taskset >/dev/null; then pin=(taskset -c "${PIN_CORE:-0}"); fi
"${pin[@]}" "$target/release/abx" "$rounds" "$params"
git -C "$repo" worktree remove --force "$old"
