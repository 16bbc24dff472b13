#!/usr/bin/env bash
# One entry point for a fresh machine: creates .venv/ (reused when present),
# installs the package and its dependencies, then runs what you ask for.
#   bash dev.sh demo      the main job (liftsim demo on the embedded default)
#   bash dev.sh test      ruff, mypy and the whole test suite (what CI runs)
#   bash dev.sh test-fast ruff, mypy and the tests not marked slow (the development lane, a few minutes)
#   bash dev.sh <args>    any liftsim sub-command, e.g. bash dev.sh frequencies config/highrise.yaml
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
cd "$here"
venv="$here/.venv"
stamp="$venv/.installed"
py="${PYTHON:-python3}"
if [ ! -x "$venv/bin/python" ]; then
  echo "dev.sh: creating virtual environment in $venv" >&2
  "$py" -m venv "$venv"
fi
# the install stamp holds the checksum of what the install depends on: a checkout or an editor that
# only touches these files (newer mtime, same content) does not re-run pip
want="$(cat requirements.txt setup.py constraints.txt | cksum)"
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
  echo "dev.sh: installing dependencies (first run takes a few minutes)" >&2
  "$venv/bin/python" -m pip install -q --upgrade pip >/dev/null
  # constraints.txt pins every package (and every dependency) to the versions the tests ran with.
  # First what the physics kernel needs, so it can compile (numba, cached on disk, so no run pays for
  # it) while the rest installs; the rest cannot change these (same pins)
  "$venv/bin/python" -m pip install -q -c constraints.txt numpy scipy pyyaml numba
  "$venv/bin/python" -m pip install -q -c constraints.txt --no-deps -e .
  echo "dev.sh: compiling the physics kernel (numba; once, then cached) while the rest installs" >&2
  compile_log="$(mktemp "${TMPDIR:-/tmp}/liftsim-compile.XXXXXX")"
  OPENBLAS_NUM_THREADS=1 "$venv/bin/python" -c \
    "from liftsim_ros.physics.warm_up import warm_up; print(f'{warm_up():.1f}')" >"$compile_log" 2>&1 &
  compile_pid=$!
  install_rc=0
  "$venv/bin/python" -m pip install -q -c constraints.txt -r requirements.txt || install_rc=$?
  waited_from=$SECONDS
  compile_rc=0
  wait "$compile_pid" || compile_rc=$?
  if [ "$compile_rc" -ne 0 ]; then
    echo "dev.sh: compiling the physics kernel failed (exit $compile_rc):" >&2
    cat "$compile_log" >&2
    rm -f "$compile_log"
    exit "$compile_rc"
  fi
  echo "dev.sh: physics kernel compiled in $(tail -n 1 "$compile_log") s, $((SECONDS - waited_from)) s of it after the install" >&2
  rm -f "$compile_log"
  [ "$install_rc" -eq 0 ] || exit "$install_rc"
  echo "$want" > "$stamp"
fi
export AMENT_PREFIX_PATH="${AMENT_PREFIX_PATH:-$venv}"
cmd="${1:-demo}"
shift || true
case "$cmd" in
  test)
    "$venv/bin/ruff" check liftsim_ros test
    "$venv/bin/mypy" liftsim_ros
    set +e
    "$venv/bin/python" -m pytest "$@"
    rc=$?
    set -e
    # pytest exit 5 = no tests collected: that is a failure for us.
    exit "$rc"
    ;;
  test-fast)
    "$venv/bin/ruff" check liftsim_ros test
    "$venv/bin/mypy" liftsim_ros
    exec "$venv/bin/python" -m pytest -m "not slow" "$@"
    ;;
  *)
    exec "$venv/bin/liftsim" "$cmd" "$@"
    ;;
esac
