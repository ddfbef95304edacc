#!/usr/bin/env bash
# Installs what vkskin needs to build and to run its tests: the Vulkan loader, Mesa's lavapipe
# (a CPU Vulkan driver, so no GPU is needed), glslang (GLSL -> SPIR-V for build.rs), the
# Khronos validation layer (every GPU test runs under it) and Xvfb (the window viewer's tests);
# then node and the two glTF clients the export tests check every file with (the Khronos
# glTF-Validator and three.js, npm packages pinned in tools/gltf-check/package-lock.json and
# installed into tools/gltf-check/node_modules).
# Idempotent: packages already present are left alone, and `npm ci` runs only when
# tools/gltf-check/node_modules was not installed from the current lock.
set -euo pipefail
cd "$(dirname "$0")/.."

DEBIAN_PACKAGES=(
    libvulkan1 mesa-vulkan-drivers glslang-tools vulkan-validationlayers vulkan-tools xvfb
    # The window viewer: winit opens these X11 libraries at run time.
    libx11-6 libx11-xcb1 libxcursor1 libxi6 libxkbcommon-x11-0
)
# node and npm run tools/gltf-check (the export tests' glTF clients). Asked for only when the
# commands are missing: a node that came from elsewhere (nodesource, nvm) is used as it is.
if ! command -v node >/dev/null 2>&1 || ! command -v npm >/dev/null 2>&1; then
    DEBIAN_PACKAGES+=(nodejs npm)
fi

missing_debian() {
    local missing=()
    for p in "${DEBIAN_PACKAGES[@]}"; do
        dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
    done
    echo "${missing[@]:-}"
}

# Installs the Debian packages; 1 (after a message) where it cannot (no root and no sudo).
install_debian() {
    local missing
    missing=$(missing_debian)
    if [ -z "$missing" ]; then
        echo "deps.sh: all packages present (${DEBIAN_PACKAGES[*]})"
        return 0
    fi
    local SUDO=""
    if [ "$(id -u)" -ne 0 ]; then
        if command -v sudo >/dev/null 2>&1; then SUDO="sudo"; else
            echo "deps.sh: need root (or sudo) to install: $missing" >&2; return 1
        fi
    fi
    echo "deps.sh: installing $missing"
    $SUDO apt-get update -qq
    # shellcheck disable=SC2086
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends $missing
    echo "deps.sh: done"
}

# The glTF clients, exactly as the lock pins them. `npm ci` deletes node_modules and installs
# the lock's versions (never resolving newer ones), so it is reproducible but not free; a copy
# of the lock kept inside node_modules (written only after a successful install, and deleted
# by the next `npm ci` with the rest of the folder) says the folder already matches it.
install_node_packages() {
    local dir=tools/gltf-check
    local stamp=$dir/node_modules/.vkskin-package-lock.json
    if ! command -v npm >/dev/null 2>&1; then
        echo "deps.sh: npm is missing: install node and npm, then run scripts/deps.sh again" >&2
        return 1
    fi
    if [ -f "$stamp" ] && cmp -s "$dir/package-lock.json" "$stamp"; then
        echo "deps.sh: node packages present ($dir/node_modules matches $dir/package-lock.json)"
        return 0
    fi
    echo "deps.sh: installing node packages into $dir/node_modules (npm ci)"
    (cd "$dir" && npm ci --no-audit --no-fund --loglevel=error)
    cp "$dir/package-lock.json" "$stamp"
    echo "deps.sh: node packages done"
}

if command -v apt-get >/dev/null 2>&1 && command -v dpkg-query >/dev/null 2>&1; then
    install_debian
    install_node_packages
    exit 0
fi

cat >&2 <<'MSG'
deps.sh: this is not a Debian/Ubuntu system, so no system package was installed. Install these yourself:
  Fedora:     sudo dnf install vulkan-loader mesa-vulkan-drivers glslang vulkan-validation-layers vulkan-tools xorg-x11-server-Xvfb libX11 libXcursor libXi libxkbcommon-x11 nodejs npm
  Arch:       sudo pacman -S vulkan-icd-loader vulkan-swrast glslang vulkan-validation-layers vulkan-tools xorg-server-xvfb libx11 libxcursor libxi libxkbcommon-x11 nodejs npm
  openSUSE:   sudo zypper install libvulkan1 libvulkan_lvp glslang-devel vulkan-validationlayers vulkan-tools xvfb-run libX11-6 libXcursor1 libXi6 libxkbcommon-x11-0 nodejs npm
  macOS:      brew install molten-vk vulkan-loader glslang vulkan-validationlayers node  (no lavapipe; MoltenVK has no geometry shader)
MSG
# The node packages need no system package manager: install them where npm already is.
if command -v npm >/dev/null 2>&1; then
    install_node_packages
fi
exit 1
