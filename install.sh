#!/usr/bin/env bash
# Set up intrashape on a fresh Debian/Ubuntu machine: the one system library Open3D needs, a
# virtual environment in .venv, and the library with the workflow and test tools.
set -euo pipefail
cd "$(dirname "$0")"

if ! ldconfig -p 2>/dev/null | grep -q libusb-1.0.so.0; then
    SUDO=""
    if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq libusb-1.0-0 >/dev/null
fi

PYTHON="${PYTHON:-python3}"
if [ ! -x .venv/bin/python ]; then
    "$PYTHON" -m venv .venv
fi
.venv/bin/python -m pip install --quiet --upgrade pip
.venv/bin/python -m pip install --quiet -e ".[test]"
# WITH_SLURM=1 bash install.sh: also the SLURM executor plugin (profiles/slurm, issue 12).
if [ -n "${WITH_SLURM:-}" ]; then
    .venv/bin/python -m pip install --quiet -e ".[slurm]"
fi
.venv/bin/python -c "import open3d, pymeshlab, snakemake; print('intrashape: environment ready')"
