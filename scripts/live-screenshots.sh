#!/usr/bin/env bash
# Runs the console's browser test (tests/live/console_browser_test.mjs: the
# live view and the whole guided flow in headless chromium) with its
# screenshots going into docs/images/ and its figures into
# docs/images/console_browser_test.json. Needs a build (bash scripts/test.sh
# or scripts/live.sh first).
set -euo pipefail
cd "$(dirname "$0")/.."
MOCAP_SCREENSHOT_DIR=docs/images node tests/live/console_browser_test.mjs build/release/apps/mocap
