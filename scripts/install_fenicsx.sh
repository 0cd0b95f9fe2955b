#!/usr/bin/env bash
# Installs the FEniCSx reference toolchain used by scripts/reference/ and by the
# regeneration path of tests/fem_reference.rs: Debian's dolfinx 0.5.2 and gmsh 4.8 for
# /usr/bin/python3 (python3-dolfinx, python3-gmsh, gmsh; python3-scipy for node matching,
# python3-matplotlib for the benchmark's plot),
# and Debian's OpenBLAS (libopenblas0-pthread): without it apt may satisfy dolfinx's BLAS with
# the reference netlib libblas3, which makes MUMPS 2.4× slower (n64 Q9/Q4 hole: 5.5 s against
# 2.2 s) and would flatter fedem in scripts/bench/fem_vs_dolfinx.sh.
#
# Idempotent: does nothing when everything is already importable. Never fails: when it
# cannot install (no apt-get, not root, no network), it says so loudly and exits 0, and the
# tests fall back to the committed references under tests/references/.
set -u
PY=/usr/bin/python3
have() {
  [ -x "$PY" ] && "$PY" -c "import dolfinx, gmsh, scipy, matplotlib" >/dev/null 2>&1 && command -v gmsh >/dev/null 2>&1 &&
    dpkg -s libopenblas0-pthread >/dev/null 2>&1
}
if have; then
  echo "install_fenicsx: dolfinx $("$PY" -c 'import dolfinx; print(dolfinx.__version__)') and gmsh $(gmsh --version 2>&1 | tail -1) already installed"
  exit 0
fi
loud() {
  echo "################################################################################"
  echo "# install_fenicsx: $*"
  echo "# FEniCSx references will NOT be regenerated; tests use tests/references/ as committed."
  echo "################################################################################"
}
if ! command -v apt-get >/dev/null 2>&1; then
  loud "apt-get is not available on this machine"
  exit 0
fi
SUDO=""
if [ "$(id -u)" != 0 ]; then
  if command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then
    SUDO="sudo -n"
  else
    loud "not root and no password-less sudo: cannot run apt-get"
    exit 0
  fi
fi
export DEBIAN_FRONTEND=noninteractive
if ! $SUDO apt-get update -qq; then
  loud "apt-get update failed"
  exit 0
fi
if ! $SUDO apt-get install -y -qq python3-dolfinx python3-gmsh gmsh python3-scipy python3-matplotlib libopenblas0-pthread >/dev/null; then
  loud "apt-get install python3-dolfinx python3-gmsh gmsh python3-scipy python3-matplotlib libopenblas0-pthread failed"
  exit 0
fi
if have; then
  echo "install_fenicsx: installed dolfinx $("$PY" -c 'import dolfinx; print(dolfinx.__version__)'), BLAS $(readlink -f /usr/lib/x86_64-linux-gnu/libblas.so.3)"
else
  loud "packages installed but 'import dolfinx, gmsh, scipy, matplotlib' still fails on $PY"
fi
exit 0
