#!/usr/bin/env bash
# Builds LAMMPS for this CPU from Debian's own source of the packaged version (the same release as
# `lmp`), with the GRANULAR package and MPI, at -O3 -march=native: the build a user who times LAMMPS
# on one machine would make. Debian's `lammps` is compiled for any x86-64 (no FMA, no 256- or 512-bit
# registers). Prints the binary's path; run the comparison with it as
#   LMP=$(bash bench/lammps/build-native.sh) bash bench/compare.sh
# Needs root for apt-get (deb-src, cmake, libopenmpi-dev) and about 10 minutes on 2 cores.
set -euo pipefail
dir="${LAMMPS_BUILD_DIR:-$HOME/.cache/demverify-lammps-native}"
bin="$dir/build/lmp"
if [ -x "$bin" ]; then
    echo "$bin"
    exit 0
fi
if ! grep -rqs "deb-src" /etc/apt/sources.list /etc/apt/sources.list.d/; then
    cat > /etc/apt/sources.list.d/debian-src.sources <<'SRC'
Types: deb-src
URIs: http://deb.debian.org/debian
Suites: bookworm
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg
SRC
fi
{
    apt-get update -q
    DEBIAN_FRONTEND=noninteractive apt-get install -y -q cmake g++ libopenmpi-dev openmpi-bin
    mkdir -p "$dir"
    cd "$dir"
    apt-get source -q --download-only lammps
    tar xJf lammps_*.orig.tar.xz --strip-components=1
    mkdir -p build
    cd build
    cmake ../cmake -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_FLAGS_RELEASE="-O3 -march=native -DNDEBUG" \
        -DPKG_GRANULAR=on -DBUILD_MPI=yes -DBUILD_OMP=no \
        -DWITH_JPEG=no -DWITH_PNG=no -DWITH_FFMPEG=no -DWITH_GZIP=no
    make -j"$(nproc)"
} >&2
echo "$bin"
