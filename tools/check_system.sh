#!/usr/bin/env bash
# Checks the system tools that `make setup` needs; one clear line per missing tool.
# Usage: tools/check_system.sh PYTHON
set -u
python=${1:-python3}
missing=0
say() { echo "nao-foql setup: $*" >&2; missing=1; }

if ! command -v "$python" >/dev/null 2>&1; then
  say "no '$python' found: install Python 3.11 (apt install python3.11 python3.11-venv)"
else
  version=$("$python" -c 'import sys; print("%d.%d" % sys.version_info[:2])')
  case "$version" in
    3.11|3.12) ;;
    *) say "Python $version found, but the pinned requirements install on 3.11 (3.12 compiles pybullet from source; numpy 2.4 needs >= 3.11, qi 3.1.5 has no 3.13 wheel): install 3.11 (apt install python3.11 python3.11-venv) and run 'make setup PYTHON=python3.11'" ;;
  esac
  "$python" -c 'import ensurepip, venv' >/dev/null 2>&1 || say "Python's venv module is missing: apt install python3-venv"
fi
[ "$(uname -m)" = x86_64 ] || say "this is $(uname -m): the ROS 2 Jazzy wheels on PyPI exist only for x86_64"
command -v cmake >/dev/null 2>&1 || say "cmake is missing (needed to build nao_foql_msgs): apt install cmake"
command -v c++ >/dev/null 2>&1 || command -v g++ >/dev/null 2>&1 || say "no C++ compiler (needed to build nao_foql_msgs): apt install g++"
exit $missing
