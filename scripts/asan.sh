#!/usr/bin/env bash
# AddressSanitizer (with LeakSanitizer) over the seeded random C-ABI call fuzzer of
# analysis/tests/cosim.rs (random_call_sequences_never_crash: 50,000 calls on each FMU).
#
# The FMU libraries, fmi::import and the test are built with -Zsanitizer=address on the stable
# toolchain (RUSTC_BOOTSTRAP=1 allows the -Z flag; the sanitizer runtime ships with rust-std, no
# rust-src or build-std needed: the standard library itself is not instrumented, but every
# allocation goes through the instrumented malloc). Everything goes to target/asan, so the ordinary
# build is not touched. --target keeps the flags off build scripts and proc macros. The test
# executable is linked with --export-dynamic so the dlopen'ed FMU libraries find the ASan runtime
# in it. The FMUs are the ordinary ones of `cargo xtask fmu` with the instrumented library put in
# their place (target/asan/fmu), handed to the test with BIPED_FMU_DIR; FMI_IMPORT_NODELETE keeps
# the libraries mapped until exit so LeakSanitizer sees their per-process tables as reachable.
#
# Usage: bash scripts/asan.sh [TEST_FILTER]   (default: random_call_sequences_never_crash;
#        "" runs every test of analysis/tests/cosim.rs)
# Takes about 7 minutes from scratch on 2 cores (mostly the instrumented build), 1 s to run.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
filter=${1-random_call_sequences_never_crash}
triple=$(rustc -vV | sed -n 's/^host: //p')

echo "== asan: the ordinary FMUs (modelDescription.xml, resources)"
cargo xtask fmu

export CARGO_TARGET_DIR=$root/target/asan
export RUSTC_BOOTSTRAP=1
export RUSTFLAGS="-Zsanitizer=address -Cforce-frame-pointers=yes -Clink-arg=-Wl,--export-dynamic"
# Optimised as the release profile, but without LTO and with parallel code generation: the
# instrumented build is long enough as it is.
export CARGO_PROFILE_RELEASE_LTO=false CARGO_PROFILE_RELEASE_CODEGEN_UNITS=16

echo "== asan: instrumented FMU libraries ($triple)"
cargo build --release --target "$triple" -p biped_plant -p biped_controller

echo "== asan: FMUs with the instrumented libraries in target/asan/fmu"
mkdir -p "$CARGO_TARGET_DIR/fmu"
for id in biped_plant biped_controller; do
  python3 - "$root/target/fmu/$id.fmu" "$CARGO_TARGET_DIR/fmu/$id.fmu" "$CARGO_TARGET_DIR/$triple/release/lib$id.so" "binaries/linux64/$id.so" <<'EOF'
import sys, zipfile
src, dst, lib, member = sys.argv[1:]
with zipfile.ZipFile(src) as zi, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zo:
    for info in zi.infolist():
        zo.writestr(info, open(lib, "rb").read() if info.filename == member else zi.read(info))
EOF
done

echo "== asan: instrumented analysis/tests/cosim.rs"
cargo test --release --target "$triple" -p analysis --test integration --no-run

echo "== asan: run ${filter:-every test}"
export BIPED_FMU_DIR=$CARGO_TARGET_DIR/fmu
export FMI_IMPORT_NODELETE=1
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:detect_stack_use_after_return=1:check_initialization_order=1:strict_string_checks=1}
start=$(date +%s%N)
set +e
cargo test --release --target "$triple" -p analysis --test integration -- ${filter:-cosim::} --nocapture 2>&1 | tee "$CARGO_TARGET_DIR/asan.log"
status=${PIPESTATUS[0]}
set -e
ms=$((($(date +%s%N) - start) / 1000000))
if grep -qE "ERROR: (AddressSanitizer|LeakSanitizer)" "$CARGO_TARGET_DIR/asan.log"; then
  echo "asan: sanitizer errors (see $CARGO_TARGET_DIR/asan.log)"
  exit 1
fi
[[ $status -eq 0 ]] || { echo "asan: the tests failed ($status)"; exit "$status"; }
echo "asan: clean (AddressSanitizer and LeakSanitizer); the tests ran in $ms ms"
