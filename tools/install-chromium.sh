#!/usr/bin/env bash
# Debian's chromium for the tests that open the report in a headless browser (tests/browser.py).
# Idempotent; never fatal: without it those checks are skipped and pytest says so.
set -u
log() { echo "[install-chromium] $*"; }
if command -v chromium >/dev/null 2>&1 || command -v chromium-browser >/dev/null 2>&1; then
  exit 0
fi
SUDO=""
if [ "$(id -u)" != 0 ]; then
  command -v sudo >/dev/null 2>&1 || { log "no chromium and no root to apt-get install it: the browser checks will be skipped"; exit 0; }
  SUDO="sudo -n"
fi
command -v apt-get >/dev/null 2>&1 || { log "no apt-get: install chromium by hand, or the browser checks are skipped"; exit 0; }
log "apt-get install chromium"
if $SUDO apt-get install -y -qq chromium >/dev/null 2>&1 \
  || { $SUDO apt-get update -qq >/dev/null 2>&1 && $SUDO apt-get install -y -qq chromium >/dev/null 2>&1; }; then
  log "installed $(chromium --version 2>/dev/null)"
else
  log "apt-get could not install chromium: the browser checks will be skipped"
fi
exit 0
