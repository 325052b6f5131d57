#!/usr/bin/env bash
# The one list of system packages SpaceMind needs (Debian 12). Idempotent: installs only what is missing.
set -euo pipefail

PACKAGES=(
  # build
  build-essential cmake ninja-build ccache pkg-config git
  # flight DDS (Fast DDS 2.9 + fastddsgen, which needs a JRE)
  libfastrtps-dev libfastcdr-dev fastddsgen fastdds-tools default-jre-headless
  # ground DDS (Cyclone DDS C API + idlc)
  cyclonedds-dev cyclonedds-tools
  # libraries
  libtinyxml2-dev nlohmann-json3-dev libhiredis-dev libcurl4-openssl-dev
  # DDS Security: the CA of spacemind pki (libcrypto); iproute2 for the network-namespace tests
  libssl-dev iproute2
  # simulator: ray casting, maths, PNG
  libembree-dev libeigen3-dev libpng-dev zlib1g-dev libdeflate-dev
  # simulator: the NASA FBX meshes (sm-sim --mesh-dir)
  libassimp-dev
  # tools: sandboxed script runtime for execute_code
  liblua5.4-dev
  # perception: image statistics, crop, zoom, PNG
  libopencv-dev
  # MCP Streamable HTTP
  libcpp-httplib-dev
  # skills: SKILL.md front matter; campaign files
  libyaml-cpp-dev
  # ground recorder: MCAP chunk compression
  libzstd-dev liblz4-dev
  # campaigns: the results database, the report's plots
  libsqlite3-dev gnuplot-nox
  # campaigns on Slurm: the executor's client commands, and the single-node cluster its test starts
  slurmctld slurmd slurm-client munge
  # services used by deployments and tests
  redis-server
  # tests and benchmarks
  libgtest-dev libgmock-dev libbenchmark-dev
  # fuzz targets (scripts/fuzz.sh): clang with libFuzzer
  clang libfuzzer-14-dev
  # the formatter (.clang-format; scripts/check-format.sh, run by ctest as Format.*)
  clang-format-14
  # process tools used by tests (pgrep/ps); python3 runs scripts/code-size.py (ctest CodeSize.*)
  procps python3
  # ground console browser test
  chromium
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

# Node.js runs the official MCP client in the tests; keep an existing installation (e.g. nodesource).
if ! command -v node >/dev/null 2>&1 || ! command -v npm >/dev/null 2>&1; then
  missing+=(nodejs npm)
fi

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#PACKAGES[@]} packages present"
  exit 0
fi

echo "install-deps: installing ${missing[*]}"
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
$SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
