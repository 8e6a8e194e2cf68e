#!/usr/bin/env bash
# Unpack Debian bookworm-backports' Mesa (25.x, same LLVM 15 as bookworm's Mesa 22) into a private
# folder, without installing it or touching the system's apt configuration, for
# `tests/tools/measure_golden_fuzz.py --mesa-root DIR`. Usage: tests/tools/unpack_mesa_backports.sh [DIR]
set -euo pipefail
dest=$(realpath -m "${1:-/tmp/mesa-backports}")
state="$dest/apt"
mirror=$(awk '/^URIs:/ {print $2; exit}' /etc/apt/sources.list.d/debian.sources 2>/dev/null || true)
[ -n "$mirror" ] || mirror=$(awk '$1 == "deb" {print $2; exit}' /etc/apt/sources.list)
mkdir -p "$state/lists/partial" "$state/cache/archives/partial" "$dest/debs" "$dest/root"
echo "deb $mirror bookworm-backports main" > "$state/sources.list"
opts=(-o Dir::Etc::SourceList="$state/sources.list" -o Dir::Etc::SourceParts=/nonexistent
      -o Dir::State::Lists="$state/lists" -o Dir::Cache="$state/cache" -o APT::Sandbox::User=root)
apt-get "${opts[@]}" update -qq
cd "$dest/debs"
apt-get "${opts[@]}" download -qq libegl-mesa0/bookworm-backports libgbm1/bookworm-backports \
    mesa-libgallium/bookworm-backports libdrm2/bookworm-backports libdrm-amdgpu1/bookworm-backports \
    libdrm-intel1/bookworm-backports
for f in ./*.deb; do dpkg-deb -x "$f" "$dest/root"; done
ls "$dest/debs"
echo "unpacked into $dest/root; measure with: tests/tools/measure_golden_fuzz.py --mesa-root $dest/root"
