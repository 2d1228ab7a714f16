# Sourced by scripts/run.sh and scripts/test.sh: make sure this machine can run
# rastergen, then activate its virtual environment. Safe to run again: each step
# only does work when something is missing or has changed.
#
#   RASTERGEN_VENV   where the virtual environment lives (default: .venv in the repo)
#   RASTERGEN_EXTRAS pip extras to install, e.g. "test" (set by the calling script)
#   RASTERGEN_SYSTEM_EXTRA more Debian packages, e.g. "chromium" (set by the calling script)
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${RASTERGEN_VENV:-$ROOT/.venv}"
EXTRAS="${RASTERGEN_EXTRAS:-}"

# Debian packages: Python with venv, and Mesa's EGL for headless OpenGL (llvmpipe).
# and BLAS/LAPACK for OpenSeesPy (without them rastergen loads the wheel's own BLAS).
SYSTEM_PACKAGES=(python3 python3-venv libegl1 libgl1-mesa-dri libgbm1 libblas3 liblapack3)
# RASTERGEN_CYCLES=1: also the Cycles backend's environment (Blender as a Python module)
CYCLES="${RASTERGEN_CYCLES:-0}"
CYCLES_VENV="${RASTERGEN_CYCLES_VENV:-$ROOT/.venv-cycles}"
CYCLES_PIP=("bpy==4.5.*" "numpy>=1.26,<2")
# RASTERGEN_SYSTEM_EXTRA: more Debian packages the calling script needs (test.sh: chromium)
if [ -n "${RASTERGEN_SYSTEM_EXTRA:-}" ]; then
    read -r -a _extra <<< "$RASTERGEN_SYSTEM_EXTRA"
    SYSTEM_PACKAGES+=("${_extra[@]}")
fi
if [ "$CYCLES" = "1" ]; then  # the libraries bpy's module links against
    SYSTEM_PACKAGES+=(libx11-6 libxrender1 libxfixes3 libxi6 libxkbcommon0 libsm6 libice6 libxext6 libgl1)
fi

log() { printf '[rastergen setup] %s\n' "$*" >&2; }

is_installed() { dpkg-query -W -f='${Status}' "$1" 2>/dev/null | grep -q "install ok installed"; }

as_root() {  # what runs a command as root here: nothing (root), "sudo", or fails
    if [ "$(id -u)" -eq 0 ]; then echo ""; elif command -v sudo >/dev/null 2>&1; then echo sudo; else return 1; fi
}

missing_packages() {
    local p
    command -v dpkg-query >/dev/null 2>&1 || return 0  # not Debian: nothing to check
    for p in "${SYSTEM_PACKAGES[@]}"; do
        is_installed "$p" || echo "$p"
    done
}

python_ok() {  # a Python >= 3.11 with venv and ensurepip
    "$1" -c 'import sys, venv, ensurepip; sys.exit(sys.version_info < (3, 11))' 2>/dev/null
}

find_python() {
    local c
    for c in "${PYTHON:-}" python3.13 python3.12 python3.11 python3; do
        [ -n "$c" ] && command -v "$c" >/dev/null 2>&1 && python_ok "$c" && { echo "$c"; return 0; }
    done
    return 1
}

install_system_packages() {
    local need
    need=$(missing_packages | tr '\n' ' ')
    # A Python that already works (e.g. pyenv) makes the Debian python packages optional.
    if find_python >/dev/null; then
        need=$(echo "$need" | tr ' ' '\n' | grep -v '^python3' | tr '\n' ' ' || true)
    fi
    [ -z "${need// /}" ] && return 0
    local sudo
    if ! sudo=$(as_root); then
        log "missing system packages: $need"
        log "install them as root: apt-get install $need"
        exit 1
    fi
    log "installing system packages: $need"
    $sudo apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends $need >/dev/null
}

# Debian 12 ships Mesa 22.3; bookworm-backports' Mesa 25.0 (the same LLVM 15) renders the
# same bytes (the quickstart's dataset, file for file) and the generator's frame loop in
# 0.86-0.87x the time (docs/benchmarks.md, "Throughput"), so on Debian 12 the setup takes
# llvmpipe from there: it adds the backports suite to apt's sources (packages come from
# it only when asked for by name) and installs the Mesa packages this machine has from
# it. RASTERGEN_DISTRO_MESA=1 keeps Debian's own Mesa; the other systems keep theirs.
BACKPORTS_LIST=/etc/apt/sources.list.d/rastergen-bookworm-backports.list
MESA_PACKAGES=(libegl-mesa0 libgl1-mesa-dri libgbm1 mesa-libgallium)
MESA_ALSO=(libglx-mesa0 libgl1-mesa-dev libegl1-mesa-dev libgbm-dev mesa-vulkan-drivers)

mesa_from_backports() {
    [ "${RASTERGEN_DISTRO_MESA:-0}" = "1" ] && return 0
    command -v dpkg-query >/dev/null 2>&1 && [ -r /etc/os-release ] || return 0
    local release
    release=$(. /etc/os-release && echo "${ID:-}:${VERSION_CODENAME:-}")
    [ "$release" = "debian:bookworm" ] || return 0
    local have
    have=$(dpkg-query -W -f='${Version}' libgl1-mesa-dri 2>/dev/null || true)
    [ -n "$have" ] && dpkg --compare-versions "$have" ge 25 && return 0
    local sudo
    if ! sudo=$(as_root); then
        log "keeping Debian's Mesa ${have:-}: Mesa 25 from bookworm-backports needs root"
        return 0
    fi
    local pkgs=("${MESA_PACKAGES[@]}") p
    for p in "${MESA_ALSO[@]}"; do
        if is_installed "$p"; then pkgs+=("$p"); fi  # one version of Mesa at a time
    done
    log "installing Mesa 25 (llvmpipe) from bookworm-backports: ${pkgs[*]} (RASTERGEN_DISTRO_MESA=1 keeps Debian's)"
    local added=0
    if [ ! -f "$BACKPORTS_LIST" ]; then
        echo "deb http://deb.debian.org/debian bookworm-backports main" | $sudo tee "$BACKPORTS_LIST" >/dev/null
        added=1
    fi
    if ! { $sudo apt-get update -qq \
        && DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends \
            -t bookworm-backports "${pkgs[@]}" >/dev/null; }; then
        log "could not install Mesa 25 from bookworm-backports; rendering with Debian's Mesa ${have:-}"
        # the suite goes again if it came with this try (apt's later updates need not reach it)
        if [ "$added" = 1 ]; then $sudo rm -f "$BACKPORTS_LIST"; fi
    fi
}

make_venv() {
    local py
    py=$(find_python) || { log "no Python >= 3.11 with venv found"; exit 1; }
    if [ ! -x "$VENV/bin/python" ]; then
        log "creating virtual environment $VENV ($($py --version))"
        "$py" -m venv "$VENV"
        "$VENV/bin/python" -m pip install -q --upgrade pip
    fi
}

install_package() {
    # reinstall only when the project's metadata or the requested extras changed
    local stamp="$VENV/.rastergen-install-${EXTRAS:-base}" want
    want="$(cat "$ROOT/pyproject.toml" | sha256sum | cut -c1-16) extras=[$EXTRAS]"
    if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then return 0; fi
    log "installing rastergen${EXTRAS:+[$EXTRAS]} into $VENV"
    "$VENV/bin/python" -m pip install -q -e "$ROOT${EXTRAS:+[$EXTRAS]}"
    echo "$want" > "$stamp"
}

find_python311() {  # bpy 4.5 is built for Python 3.11 only
    local c
    for c in python3.11 "$VENV/bin/python" python3; do
        command -v "$c" >/dev/null 2>&1 || continue
        "$c" -c 'import sys, venv; sys.exit(sys.version_info[:2] != (3, 11))' 2>/dev/null \
            && { echo "$c"; return 0; }
    done
    return 1
}

install_cycles() {  # its own environment: bpy 4.5 needs numpy < 2, rastergen has numpy 2
    [ "$CYCLES" = "1" ] || return 0
    local stamp="$CYCLES_VENV/.rastergen-cycles" want="${CYCLES_PIP[*]}" py
    if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then return 0; fi
    py=$(find_python311) || { log "the Cycles backend needs Python 3.11 (bpy 4.5); none found"; exit 1; }
    log "creating $CYCLES_VENV for the Cycles backend (bpy 4.5, about 370 MB)"
    "$py" -m venv "$CYCLES_VENV"
    "$CYCLES_VENV/bin/python" -m pip install -q --upgrade pip
    "$CYCLES_VENV/bin/python" -m pip install -q "${CYCLES_PIP[@]}"
    echo "$want" > "$stamp"
}

install_system_packages
mesa_from_backports
make_venv
install_package
install_cycles
if [ "$CYCLES" = "1" ]; then export RASTERGEN_BLENDER_PYTHON="$CYCLES_VENV/bin/python"; fi
# shellcheck disable=SC1091
source "$VENV/bin/activate"
cd "$ROOT"
