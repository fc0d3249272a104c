#!/usr/bin/env bash
# Make an IPOPT AMPL executable available to the suite, idempotently.
#
# Order of preference (chosen from what this machine offers, not from a release name):
#   1. an `ipopt` already on PATH, or the one this script built before (tools/bin/ipopt);
#   2. Debian's `coinor-ipopt` package, where the release has it (Debian 13: 3.14 + MUMPS);
#   3. otherwise (Debian 12 ships only the library) compile the AMPL driver from the
#      `Ipopt/src/Apps/AmplSolver` sources of Debian's own `coinor-ipopt` source package
#      against `coinor-libipopt-dev` and `libamplsolver-dev`, into tools/bin/ipopt.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
dest="$here/bin"
log() { echo "[install-ipopt] $*" >&2; }

works() { "$1" -v >/dev/null 2>&1; }

if command -v ipopt >/dev/null 2>&1 && works "$(command -v ipopt)"; then
  log "using $(command -v ipopt): $(ipopt -v 2>/dev/null | head -n1)"; exit 0
fi
if [ -x "$dest/ipopt" ] && works "$dest/ipopt"; then
  log "using $dest/ipopt: $("$dest/ipopt" -v 2>/dev/null | head -n1)"; exit 0
fi

SUDO=""
if [ "$(id -u)" != 0 ]; then
  command -v sudo >/dev/null 2>&1 || { log "need root (or sudo) to apt-get install IPOPT"; exit 1; }
  SUDO="sudo"
fi
export DEBIAN_FRONTEND=noninteractive
apt_updated=0
apt_update() { [ "$apt_updated" = 1 ] || { log "apt-get update"; $SUDO apt-get update -qq; apt_updated=1; }; }
candidate() { apt-cache policy "$1" 2>/dev/null | awk '/Candidate:/ {print $2}'; }

apt_update
cand="$(candidate coinor-ipopt)"
if [ -n "$cand" ] && [ "$cand" != "(none)" ]; then
  log "installing Debian's coinor-ipopt $cand"
  $SUDO apt-get install -y -qq coinor-ipopt >/dev/null
  works "$(command -v ipopt)" && { log "installed $(ipopt -v | head -n1)"; exit 0; }
fi

log "coinor-ipopt has no binary package here: building the AMPL driver from Debian's sources"
. /etc/os-release
suite="${VERSION_CODENAME:?cannot tell the Debian suite from /etc/os-release}"
if ! apt-get source --print-uris coinor-ipopt >/dev/null 2>&1; then
  log "adding a deb-src entry for $suite"
  $SUDO tee /etc/apt/sources.list.d/sizing-deb-src.sources >/dev/null <<SRC
Types: deb-src
URIs: http://deb.debian.org/debian
Suites: $suite
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg
SRC
  apt_updated=0; apt_update
fi
$SUDO apt-get install -y -qq coinor-libipopt-dev libamplsolver-dev pkg-config dpkg-dev g++ >/dev/null
work="$(mktemp -d)"; trap 'rm -rf "$work"' EXIT
(cd "$work" && apt-get source -qq coinor-ipopt >/dev/null 2>&1)
src="$(ls -d "$work"/coinor-ipopt-*/Ipopt/src | head -n1)"
[ -d "$src/Apps/AmplSolver" ] || { log "AmplSolver sources not found in the source package"; exit 1; }
mkdir -p "$dest"
# The installed headers lack the triplet-matrix headers AmplTNLP.cpp includes: take them
# from the same source tree, after the system include path so versions match.
libdir="$(dirname "$(ldconfig -p | awk '/libipopt\.so[^ ]* / {print $NF; exit}')")"
g++ -O2 -DHAVE_CSTDDEF -DHAVE_CSTRING -DHAVE_CSTDIO $(pkg-config --cflags ipopt) \
  -I"$src/LinAlg/TMatrices" -I"$src/LinAlg" -I"$src/Common" -I/usr/include/ampl-netlib-solvers \
  -o "$dest/ipopt.tmp" "$src/Apps/AmplSolver/ampl_ipopt.cpp" "$src/Apps/AmplSolver/AmplTNLP.cpp" \
  -L"$libdir" -lipopt -lamplsolver -ldl
mv "$dest/ipopt.tmp" "$dest/ipopt"
works "$dest/ipopt" || { log "built $dest/ipopt does not run"; exit 1; }
log "built $dest/ipopt: $("$dest/ipopt" -v | head -n1)"
