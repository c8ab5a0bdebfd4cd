#!/usr/bin/env bash
# Makes sure the Debian packages that `make test` and `make demo` need are
# present. Quiet when they are; installs what is missing when run as root;
# otherwise prints the one command to run and exits 1.
#
# Each check tests the capability itself (a command, a library the cross
# compiler can find, a Python module) rather than asking dpkg, so a tool
# installed another way (pyenv's python, a newer cmake) counts as present.
#
# For testing this script:
#   QZ_DEPS_SIMULATE_MISSING="pkg ..."  treat these packages as missing
#   QZ_DEPS_SIMULATE_NOT_ROOT=1         behave as if not root
#   QZ_DEPS_DRY_RUN=1                   print the apt-get commands instead of running them
set -euo pipefail

python=${PYTHON:-python3}

have() { command -v "$1" >/dev/null 2>&1; }

# The newlib build for the exact multilib the toolchain file selects; with a
# missing multilib gcc just echoes the bare file name back.
have_newlib_m4f() {
    local libc
    libc=$(arm-none-eabi-gcc -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard \
        -print-file-name=libc.a 2>/dev/null) || return 1
    [[ $libc == /* && -f $libc ]]
}

# Debian's python3 ships the venv module without ensurepip unless python3-venv
# is installed, and then `python3 -m venv` fails half-way; check both.
have_python_venv() {
    "$python" -m venv --help >/dev/null 2>&1 && "$python" -m ensurepip --version >/dev/null 2>&1
}

# cffi compiles the core into an extension module, which needs Python.h.
have_python_headers() {
    "$python" -c 'import os, sys, sysconfig
sys.exit(not os.path.isfile(os.path.join(sysconfig.get_paths()["include"], "Python.h")))' >/dev/null 2>&1
}

# The fuzz target needs clang with libFuzzer and the sanitizer runtimes (Debian ships the
# runtimes apart from clang, in libclang-rt-dev): link a one-line fuzzer to be sure.
have_libfuzzer() {
    have clang || return 1
    local dir rc
    dir=$(mktemp -d) || return 1
    printf '#include <stddef.h>\n#include <stdint.h>\nint LLVMFuzzerTestOneInput(const uint8_t *d, size_t n) { (void)d; (void)n; return 0; }\n' >"$dir/f.c"
    clang -fsanitize=fuzzer,address,undefined "$dir/f.c" -o "$dir/f" >/dev/null 2>&1
    rc=$?
    rm -rf "$dir"
    return $rc
}

# package  check...
checks=(
    "cmake                    have cmake"
    "ninja-build              have ninja"
    "gcc                      have gcc"
    "make                     have make"
    "gcc-arm-none-eabi        have arm-none-eabi-gcc"
    "binutils-arm-none-eabi   have arm-none-eabi-nm && have arm-none-eabi-objdump && have arm-none-eabi-size"
    "libnewlib-arm-none-eabi  have arm-none-eabi-gcc && have_newlib_m4f"
    "qemu-system-arm          have qemu-system-arm"
    "python3                  have $python"
    "python3-venv             have_python_venv"
    "python3-dev              have_python_headers"
    "valgrind                 have valgrind"
    "clang                    have clang"
    "libclang-rt-dev          have_libfuzzer"
)

missing_packages() {
    local entry pkg check
    for entry in "${checks[@]}"; do
        read -r pkg check <<<"$entry"
        if [[ " ${QZ_DEPS_SIMULATE_MISSING:-} " == *" $pkg "* ]] || ! eval "$check"; then
            printf '%s ' "$pkg"
        fi
    done
}

missing=$(missing_packages)
missing=${missing% }
[[ -z $missing ]] && exit 0

if [[ $(id -u) -ne 0 || -n ${QZ_DEPS_SIMULATE_NOT_ROOT:-} ]]; then
    echo "missing Debian packages; run: sudo apt-get install -y $missing" >&2
    exit 1
fi

run() {
    if [[ -n ${QZ_DEPS_DRY_RUN:-} ]]; then
        echo "would run: $*" >&2
    else
        "$@"
    fi
}

echo "ensure-deps: installing $missing" >&2
run apt-get update -q
# shellcheck disable=SC2086 # one word per package
run env DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends $missing

[[ -n ${QZ_DEPS_DRY_RUN:-} ]] && exit 0
QZ_DEPS_SIMULATE_MISSING=
still=$(missing_packages)
if [[ -n $still ]]; then
    echo "ensure-deps: still missing after apt-get install: ${still% }" >&2
    exit 1
fi
