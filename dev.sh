#!/usr/bin/env bash
# Set up the project's virtual environment (once; again whenever pyproject.toml changes) and then
#   bash dev.sh run  [run_scenario.py args]   run scenarios (default: fig5-acc and fig5-atc)
#   bash dev.sh test [pytest args]            run the whole test suite (2 workers; TEST_WORKERS=N to change;
#                                             the tests sharing a module fixture run on one worker)
#   bash dev.sh python ...                    any command in the environment
set -euo pipefail
cd "$(dirname "$0")"
PYTHON="${PYTHON:-python3}"
if [ ! -x .venv/bin/python ]; then
  "$PYTHON" -m venv .venv
fi
stamp=".venv/.installed-$(cat pyproject.toml | sha1sum | cut -c1-12)"
if [ ! -f "$stamp" ]; then
  echo "dev.sh: installing the environment into .venv (log: .venv/install.log) ..." >&2
  if ! { .venv/bin/python -m pip install --upgrade pip &&
         .venv/bin/python -m pip install -e ".[test,dask,parquet,fast]"; } > .venv/install.log 2>&1; then
    tail -n 30 .venv/install.log >&2
    echo "dev.sh: installation failed; the whole log is .venv/install.log" >&2
    exit 1
  fi
  rm -f .venv/.installed-* && touch "$stamp"
fi
# the compiled loops built ahead of time for these sources (sumo_vring/engines/kernel_aot.py; ~20 s, once per
# source): runs then need not load numba; where they cannot be built they load numba instead
# (kernel_aot.present: a module of these sources for this processor; a failed build is not retried for them)
failed=".venv/.kernel_aot-failed-$(cat sumo_vring/engines/kernel.py sumo_vring/io/csvtext.py | sha1sum | cut -c1-12)"
if [ ! -f "$failed" ] && ! .venv/bin/python -c \
    "from sumo_vring.engines import kernel_aot; raise SystemExit(not kernel_aot.present())"; then
  echo "dev.sh: building the compiled loops (log: .venv/kernel_aot.log) ..." >&2
  if ! .venv/bin/python -m sumo_vring.kernel_build > .venv/kernel_aot.log 2>&1; then
    echo "dev.sh: not built (.venv/kernel_aot.log); runs load numba for the compiled loops instead" >&2
    touch "$failed"
  fi
fi
cmd="${1:-run}"
[ $# -gt 0 ] && shift
case "$cmd" in
  run)    exec .venv/bin/python run_scenario.py "$@" ;;
  test)   exec .venv/bin/python -m pytest -q -n "${TEST_WORKERS:-2}" --dist loadgroup "$@" ;;
  python) exec .venv/bin/python "$@" ;;
  *)      echo "dev.sh: unknown command '$cmd': use run, test or python" >&2; exit 2 ;;
esac
