#!/usr/bin/env bash
# The real Foxglove viewer the test tests/foxglove_viewer.rs drives: Debian's
# Chromium (headless, WebGL through SwiftShader) and the npm packages of
# tests/foxglove/ (the Foxglove Studio 1.48 web bundle from
# @foxglove/studio-base, React 17, puppeteer-core, @mcap/core), pinned by its
# package-lock.json. Idempotent: a second run checks and returns at once.
set -euo pipefail
cd "$(dirname "$0")/../.."

if ! command -v node >/dev/null 2>&1 || ! command -v npm >/dev/null 2>&1; then
  echo "node/npm missing: installing Debian's nodejs and npm"
  apt-get update -qq && apt-get install -y -qq nodejs npm >/dev/null
fi

if [ ! -x /usr/bin/chromium ]; then
  echo "installing Debian's chromium"
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends chromium >/dev/null
fi

harness=tests/foxglove
# npm ci only when node_modules is missing or older than the lock file.
stamp="$harness/node_modules/.package-lock.json"
if [ ! -f "$stamp" ] || [ "$harness/package-lock.json" -nt "$stamp" ]; then
  echo "npm ci in $harness"
  (cd "$harness" && npm ci --no-audit --no-fund --loglevel=error)
fi
