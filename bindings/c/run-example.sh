#!/usr/bin/env bash
# Builds the C API (liftfeat-c), compiles examples/match.c against its static
# library and matches the committed demo pair; prints `matches: N`.
#
#   bash bindings/c/run-example.sh                 # debug build (reuses the test build)
#   bash bindings/c/run-example.sh --release       # release build
#   bash bindings/c/run-example.sh --check-header  # also: include/liftfeat.h is current
#   bash bindings/c/run-example.sh A.png B.png     # another pair
#
# Environment: CC (default cc), CXX (default c++), CARGO_TARGET_DIR (default target/).
set -euo pipefail

HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
ROOT=$(cd "$HERE/../.." && pwd)
cd "$ROOT"

profile=debug
cargo_profile=()
check_header=0
images=()
for arg in "$@"; do
    case "$arg" in
        --release) profile=release; cargo_profile=(--release) ;;
        --check-header) check_header=1 ;;
        -*) echo "unknown option: $arg" >&2; exit 2 ;;
        *) images+=("$arg") ;;
    esac
done
if [ ${#images[@]} -eq 0 ]; then
    images=(tests/data/images/oakd_bedroom_chair_left_160x120.png
            tests/data/images/oakd_bedroom_chair_right_160x120.png)
fi
if [ ${#images[@]} -ne 2 ]; then
    echo "give two images, or none for the demo pair" >&2
    exit 2
fi

if [ "$check_header" -eq 1 ]; then
    if ! command -v cbindgen >/dev/null 2>&1; then
        echo "cbindgen not found: cargo install --locked cbindgen" >&2
        exit 1
    fi
    fresh=$(mktemp)
    trap 'rm -f "$fresh"' EXIT
    (cd "$HERE" && cbindgen --quiet --config cbindgen.toml --crate liftfeat-c --output "$fresh")
    if ! diff -u "$HERE/include/liftfeat.h" "$fresh"; then
        echo "bindings/c/include/liftfeat.h is out of date: run" >&2
        echo "  (cd bindings/c && cbindgen --config cbindgen.toml --crate liftfeat-c --output include/liftfeat.h)" >&2
        exit 1
    fi
    echo "header: bindings/c/include/liftfeat.h is current"
fi

cargo build -q -p liftfeat-c "${cargo_profile[@]}"
target=${CARGO_TARGET_DIR:-$ROOT/target}/$profile
out="$target/c-example"
mkdir -p "$out"
# The Rust standard library and tract need threads, dynamic loading and libm;
# tract's assembly kernels carry no stack note, so say the stack is not executable.
libs=(-lpthread -ldl -lm -Wl,-z,noexecstack)
"${CC:-cc}" -std=c99 -Wall -Wextra -Werror -I "$HERE/include" \
    "$HERE/examples/match.c" "$target/libliftfeat_c.a" "${libs[@]}" -o "$out/match"
"${CXX:-c++}" -std=c++17 -Wall -Wextra -Werror -I "$HERE/include" \
    "$HERE/examples/match.cpp" "$target/libliftfeat_c.a" "${libs[@]}" -o "$out/match_cpp"
"$out/match" "${images[@]}"
"$out/match_cpp" "${images[@]}"
