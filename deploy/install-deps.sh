#!/usr/bin/env bash
# Installs the Debian 12 packages E-Motion builds and tests with, and only those that are missing.
# Idempotent: when everything is there it changes nothing and runs no apt-get at all.
# Usage: deploy/install-deps.sh [--ci] [--print]
#   --ci     also what CI's sanitizer and fuzzing builds need (clang and its runtimes)
#   --print  list what would be installed, then exit
set -euo pipefail

# Keep this list in step with deploy/Dockerfile and docs/operations.md.
packages=(
  build-essential cmake ninja-build ccache pkg-config git
  libgrpc++-dev protobuf-compiler-grpc libprotobuf-dev protobuf-compiler
  libsqlite3-dev libsodium-dev libusb-1.0-0-dev libboost-dev
  libglfw3-dev libglm-dev
  catch2 libbenchmark-dev zlib1g-dev
  libimgui-dev libespeak-ng-dev espeak-ng-data libasound2-dev xvfb xauth libgl1-mesa-dri fonts-dejavu-core  # emotion-client
  chromium                      # the report test renders HTML headless
  chromium-driver python3-selenium   # the portal's browser test (tests/web/browser_test.py)
  libssl-dev                    # emotion-web's HTTPS
  libkainjow-mustache-dev       # emotion-web's page templates (client/web/templates.h)
  libboost-program-options-dev  # every program's command line (ops/flags.h)
  sqlite3 openssl               # backups and trial TLS certificates (deploy/clinic)
  libpq-dev                     # emotion-server on PostgreSQL (--db postgresql://...)
  prometheus-cpp-dev            # /metrics of emotion-server and emotion-web (--metrics-listen)
  libsystemd-dev                # the journal's structured fields (ops/log.h); the reminder's sd-bus
  dbus-daemon                   # the reminder's test runs a session bus of its own
  python3-yaml                  # the monitoring files' test (tests/deploy/monitoring_test.py)
  curl                          # the package test signs in to the installed portal
  xz-utils                      # the upgrade test's fixtures are xz-compressed (tests/data/upgrades)
  tzdata                        # the patients' time zones (server/programme/programme_view.h)
  postgresql-15                 # the tests against PostgreSQL start a cluster of their own
)

# `make asan`, `make fuzz`, `make tsan` (.ci/run): clang, its sanitizer runtimes and libFuzzer;
# `make format-check`: clang-format; `make tidy-check`: clang-tidy.
ci_packages=(clang libclang-rt-14-dev clang-format-14 clang-tidy-14)

print=0
for arg in "$@"; do
  case "$arg" in
    --ci) packages+=("${ci_packages[@]}") ;;
    --print) print=1 ;;
    *) echo "install-deps: unknown option $arg (use --ci, --print)" >&2; exit 2 ;;
  esac
done

missing=()
for p in "${packages[@]}"; do
  status=$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null || true)
  [ "$status" = "install ok installed" ] || missing+=("$p")
done

if [ "$print" = 1 ]; then
  [ ${#missing[@]} -eq 0 ] || printf '%s\n' "${missing[@]}"
  exit 0
fi
if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi

echo "install-deps: installing ${missing[*]}"
sudo=""
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null || { echo "install-deps: not root and no sudo; install: ${missing[*]}" >&2; exit 1; }
  sudo="sudo"
fi
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -q
$sudo apt-get install -y -q --no-install-recommends "${missing[@]}"
