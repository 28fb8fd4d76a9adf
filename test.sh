#!/usr/bin/env bash
# The project's whole test suite (the README's test command; .ci/run calls it):
# every Rust test, doc test and example build, then a check that the numerical
# core builds without the CLI and plotting dependencies, then the Python
# package (python/) and its tests in a virtual environment.
set -euo pipefail
cd "$(dirname "$0")"
# Doc tests are compiled by rustdoc, which does not take the test profile's
# opt-level: unoptimised, the examples that integrate (Lorenz's spectrum in
# lib.rs) spend longer running than compiling them optimised takes.
RUSTDOCFLAGS="-C opt-level=1 ${RUSTDOCFLAGS:-}" cargo test --locked
cargo check --locked --lib --no-default-features

# Python: a virtual environment (reused if present) with the test
# dependencies, the package built from this tree (maturin, the `pyext`
# profile of Cargo.toml: a release build with cheaper settings, see there),
# and pytest, whose identity tests run the binary `cargo test` just built.
venv="${HYBRIDSIM_VENV:-.venv-test}"
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
venv="$(cd "$venv" && pwd)"
# maturin, called by pip without build isolation, is found on PATH.
export PATH="$venv/bin:$PATH"
"$venv/bin/python" -m pip install -q --disable-pip-version-check \
  maturin pytest numpy pandas matplotlib "dask[distributed]" mypy
MATURIN_PEP517_ARGS="--profile pyext" \
  "$venv/bin/python" -m pip install -q --disable-pip-version-check --no-build-isolation --force-reinstall --no-deps ./python
HYBRIDSIM_BIN="$PWD/target/debug/hybridsim" "$venv/bin/python" -m pytest -q -p no:cacheprovider python/tests
