#!/usr/bin/env bash
# Install what the browser check of the built book needs (`make browser`, called by .ci/run):
# Chromium and chromedriver from the Debian packages `chromium` and `chromium-driver` (apt, as
# root or through sudo), and the pinned Python packages of tools/browser-requirements.txt into
# .venv (with the lock file as constraints).  Anything already present is left alone.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
if ! command -v chromium >/dev/null 2>&1 || ! command -v chromedriver >/dev/null 2>&1; then
    if ! command -v apt-get >/dev/null 2>&1; then
        echo "install-browser: no apt-get here: install Chromium and its chromedriver, or set CHROMIUM and CHROMEDRIVER" >&2
        exit 1
    fi
    sudo=""
    [ "$(id -u)" = 0 ] || sudo="sudo"
    $sudo apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq chromium chromium-driver >/dev/null
fi
if ! "$PY" -c "import selenium" >/dev/null 2>&1; then
    "$PY" -m pip install --quiet -c constraints.txt -r tools/browser-requirements.txt
fi
echo "install-browser: $(chromium --version 2>/dev/null | head -1), $(chromedriver --version 2>/dev/null | cut -d' ' -f1-2), selenium $("$PY" -c 'import selenium; print(selenium.__version__)')"
