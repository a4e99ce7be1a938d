#!/usr/bin/env bash
# Runs the console's browser tests (tests/live/console_browser_test.mjs: the
# live view and the whole guided flow in headless chromium;
# tests/live/rigid_bodies_browser_test.mjs: the props scene's rigid bodies)
# with their screenshots going into docs/images/ and the first one's figures
# into docs/images/console_browser_test.json. Needs a build (bash scripts/test.sh
# or scripts/live.sh first).
set -euo pipefail
cd "$(dirname "$0")/.."
MOCAP_SCREENSHOT_DIR=docs/images node tests/live/console_browser_test.mjs build/release/apps/mocap
MOCAP_SCREENSHOT_DIR=docs/images node tests/live/rigid_bodies_browser_test.mjs build/release/apps/mocap
