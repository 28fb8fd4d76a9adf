#!/usr/bin/env bash
# Peer comparison (on demand, not in CI):  bench/peers/run.sh [--quick]
# Creates a venv in bench/peers/.venv, installs the peers, builds hybridsim's
# release binary and the peer_timing example, runs peers.py, writes RESULTS.md.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
venv="$here/.venv"
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
"$venv/bin/pip" install -q --upgrade pip || true
for pkg in scipy numba numbalsoda sympy jitcode; do
  "$venv/bin/pip" install -q "$pkg" || echo "WARNING: pip install $pkg failed; continuing without it" >&2
done
(cd "$root" && cargo build --release --bin hybridsim --example peer_timing)
cd "$root"
"$venv/bin/python" "$here/peers.py" --root "$root" "$@"
