#!/usr/bin/env bash
# `meson install` into a staging folder gives a library with a versioned SONAME, headers and a
# pkg-config file from which the embedding example builds and runs.
# usage: test_install.sh BUILD_DIR SOURCE_ROOT
set -eu
build=$1 src=$2
stage=$(mktemp -d)
trap 'rm -rf "$stage"' EXIT
meson install -C "$build" --destdir "$stage" --quiet --no-rebuild >/dev/null
prefix=$(find "$stage" -name coh.pc -path '*pkgconfig*' | head -n 1)
[ -n "$prefix" ] || { echo "no coh.pc installed"; exit 1; }
pcdir=$(dirname "$prefix")
lib=$(find "$stage" -name 'libcoh.so.*.*' | head -n 1)
[ -n "$lib" ] || { echo "no versioned libcoh.so installed"; exit 1; }
soname=$(objdump -p "$lib" | awk '/SONAME/ {print $2}')
[ "$soname" = "libcoh.so.0" ] || { echo "SONAME is '$soname', expected libcoh.so.0"; exit 1; }
[ -f "$(find "$stage" -path '*include/coh/coh.h' | head -n 1)" ] || { echo "headers missing"; exit 1; }
# pkg-config with the staging folder as sysroot resolves -I and -L into it.
flags=$(PKG_CONFIG_PATH="$pcdir" PKG_CONFIG_SYSROOT_DIR="$stage" pkg-config --cflags --libs coh)
# A sanitizer build's library needs the sanitizer runtimes in the program too.
san=""
if ldd "$lib" | grep -q libasan; then san="-fsanitize=address,undefined"; fi
cc -std=c11 -Wall -Wextra -Werror $san "$src/examples/embed_caller_context.c" $flags -lm -o "$stage/example"
libdir=$(dirname "$lib")
# The image codecs are a module that libcoh loads from its own folder (host/io/image_module.h).
[ -f "$libdir/libcoh_oiio.so" ] || { echo "libcoh_oiio.so is not installed beside libcoh"; exit 1; }
LD_LIBRARY_PATH="$libdir" "$stage/example"
