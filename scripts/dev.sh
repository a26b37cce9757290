#!/usr/bin/env bash
# Sets up what the project needs on a fresh Debian/Ubuntu machine, then runs one job:
#   scripts/dev.sh serve [server.py options]   serve the demo and print its URL
#   scripts/dev.sh test  [pytest options]      lint (ruff, ESLint, glslangValidator), the JS unit
#                                              tests (node --test) and all tests
#                                              (with the bench extra, OpenCV, installed)
# Set-up is idempotent and quick when nothing changed: a virtualenv in .venv with the pip
# packages, npm dev packages in node_modules, and Debian's chromium, firefox-esr, webkit2gtk-driver
# (WebKitWebDriver + MiniBrowser), xvfb (their X display) and glslang-tools.
set -euo pipefail
cd "$(dirname "$0")/.."

say() { printf '[dev] %s\n' "$*" >&2; }

need_apt=()
ensure_system() {
  local want=("$@")
  need_apt=()
  for pkg in "${want[@]}"; do
    case "$pkg" in
      chromium) [ -x /usr/lib/chromium/chromium ] || command -v chromium >/dev/null || need_apt+=(chromium) ;;
      glslang-tools) command -v glslangValidator >/dev/null || need_apt+=(glslang-tools) ;;
      firefox-esr) command -v firefox-esr >/dev/null || command -v firefox >/dev/null || need_apt+=(firefox-esr) ;;
      webkit2gtk-driver) command -v WebKitWebDriver >/dev/null || need_apt+=(webkit2gtk-driver) ;;
      xvfb) command -v Xvfb >/dev/null || need_apt+=(xvfb) ;;
      python3-venv) python3 -c 'import ensurepip' 2>/dev/null || need_apt+=(python3-venv) ;;
      nodejs) command -v npm >/dev/null || need_apt+=(nodejs npm) ;;
    esac
  done
  [ ${#need_apt[@]} -eq 0 ] && return 0
  if [ "$(id -u)" -eq 0 ] && command -v apt-get >/dev/null; then
    say "installing ${need_apt[*]} with apt-get"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need_apt[@]}" >/dev/null
  else
    say "missing: ${need_apt[*]}. Install them with: sudo apt-get install ${need_apt[*]}"
    exit 2
  fi
}

# covers HAVE WANT: every comma-separated extra in WANT is in HAVE.
covers() {
  local have=",$1," extra
  local IFS=,
  for extra in $2; do
    case "$have" in *",$extra,"*) ;; *) return 1 ;; esac
  done
  return 0
}

ensure_python() {
  if ! python3 -c 'import sys; sys.exit(sys.version_info < (3, 11))'; then
    say "Python >= 3.11 is required (found $(python3 --version 2>&1))"
    exit 2
  fi
  local stamp=.venv/.installed extras="$1"
  local want hash have
  hash="$(sha256sum pyproject.toml | cut -c1-16)"
  want="$hash-$extras"
  # The stamp is "<pyproject hash>-<extras installed>". A venv set up with more extras than
  # this job asks for is kept as it is: `serve` after `test` must not reinstall (and `test`
  # after `serve` then reinstall again), so only a missing extra or a changed pyproject.toml
  # triggers pip.
  if [ -x .venv/bin/python ] && [ -f "$stamp" ]; then
    have="$(cat "$stamp")"
    if [ "${have%%-*}" = "$hash" ] && covers "${have#*-}" "$extras"; then
      return 0
    fi
  fi
  say "setting up .venv (pip install -e '.[$extras]')"
  [ -x .venv/bin/python ] || python3 -m venv .venv
  .venv/bin/python -m pip install -q --upgrade pip >/dev/null
  .venv/bin/python -m pip install -q -e ".[$extras]"
  echo "$want" > "$stamp"
}

ensure_npm() {
  local stamp=node_modules/.installed want
  want="$(sha256sum package-lock.json | cut -c1-16)"
  if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then
    return 0
  fi
  say "installing npm dev packages (npm ci)"
  npm ci --no-audit --no-fund --loglevel=error
  echo "$want" > "$stamp"
}

job="${1:-}"
[ $# -gt 0 ] && shift
case "$job" in
  serve)
    ensure_system python3-venv
    ensure_python test
    exec .venv/bin/python server.py "$@"
    ;;
  test)
    ensure_system python3-venv nodejs chromium firefox-esr webkit2gtk-driver xvfb glslang-tools
    # The bench extra (OpenCV) too: tests/test_markers.py proves the shipped marker
    # dictionaries equal to OpenCV's tables, and that proof must run in CI, not skip there.
    # The dask extra: tests/test_distributed.py runs real local Dask clusters.
    ensure_python test,bench,dask
    ensure_npm
    say "ruff"
    .venv/bin/ruff check .
    .venv/bin/ruff format --check .
    say "eslint"
    npm run --silent lint
    say "glslangValidator"
    npm run --silent lint:glsl
    say "node --test (the pure JS modules)"
    node --test tests/js/*.test.mjs
    say "pytest"
    exec .venv/bin/python -m pytest "$@"
    ;;
  *)
    echo "usage: scripts/dev.sh serve [server options] | test [pytest options]" >&2
    exit 2
    ;;
esac
