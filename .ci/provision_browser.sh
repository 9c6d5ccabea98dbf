#!/usr/bin/env bash
# CI: the headless browser of tests/test_annotate_browser.py (issue #10): Debian's own
# chromium and chromedriver (never a downloaded browser) and the Selenium test driver
# (also in the `test` extra). Needs root for apt-get; without it the browser test skips.
set -euo pipefail

if command -v chromium >/dev/null && command -v chromedriver >/dev/null; then
    echo "provision_browser: $(chromium --version 2>/dev/null || echo chromium) already installed"
elif [ "$(id -u)" -eq 0 ] && command -v apt-get >/dev/null; then
    apt-get update
    DEBIAN_FRONTEND=noninteractive apt-get install -y chromium chromium-driver
else
    echo "provision_browser: cannot install chromium (no root or no apt-get); the browser test will skip" >&2
fi
python3 -m pip install "selenium>=4.20"
