#!/usr/bin/env bash
# Installs what vkskin needs to build and to run its tests: the Vulkan loader, Mesa's lavapipe
# (a CPU Vulkan driver, so no GPU is needed), glslang (GLSL -> SPIR-V for build.rs), the
# Khronos validation layer (every GPU test runs under it) and Xvfb (the window viewer's tests).
# Idempotent: packages already present are left alone.
set -euo pipefail

DEBIAN_PACKAGES=(
    libvulkan1 mesa-vulkan-drivers glslang-tools vulkan-validationlayers vulkan-tools xvfb
    # The window viewer: winit opens these X11 libraries at run time.
    libx11-6 libx11-xcb1 libxcursor1 libxi6 libxkbcommon-x11-0
)

missing_debian() {
    local missing=()
    for p in "${DEBIAN_PACKAGES[@]}"; do
        dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
    done
    echo "${missing[@]:-}"
}

if command -v apt-get >/dev/null 2>&1 && command -v dpkg-query >/dev/null 2>&1; then
    missing=$(missing_debian)
    if [ -z "$missing" ]; then
        echo "deps.sh: all packages present (${DEBIAN_PACKAGES[*]})"
        exit 0
    fi
    SUDO=""
    if [ "$(id -u)" -ne 0 ]; then
        if command -v sudo >/dev/null 2>&1; then SUDO="sudo"; else
            echo "deps.sh: need root (or sudo) to install: $missing" >&2; exit 1
        fi
    fi
    echo "deps.sh: installing $missing"
    $SUDO apt-get update -qq
    # shellcheck disable=SC2086
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends $missing
    echo "deps.sh: done"
    exit 0
fi

cat >&2 <<'MSG'
deps.sh: this is not a Debian/Ubuntu system, so nothing was installed. Install these yourself:
  Fedora:     sudo dnf install vulkan-loader mesa-vulkan-drivers glslang vulkan-validation-layers vulkan-tools xorg-x11-server-Xvfb libX11 libXcursor libXi libxkbcommon-x11
  Arch:       sudo pacman -S vulkan-icd-loader vulkan-swrast glslang vulkan-validation-layers vulkan-tools xorg-server-xvfb libx11 libxcursor libxi libxkbcommon-x11
  openSUSE:   sudo zypper install libvulkan1 libvulkan_lvp glslang-devel vulkan-validationlayers vulkan-tools xvfb-run libX11-6 libXcursor1 libXi6 libxkbcommon-x11-0
  macOS:      brew install molten-vk vulkan-loader glslang vulkan-validationlayers  (no lavapipe; MoltenVK has no geometry shader)
MSG
exit 1
