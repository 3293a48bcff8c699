#!/usr/bin/env bash
# Compiles tests/c/abi_check.c (C11, -Wall -Werror) against the cbindgen
# header and runs it on the FMU shared libraries: the test oscillator
# always, the plant and the controller when their release libraries have been built (by
# `cargo xtask fmu`). Ends with "c-abi: N passed, M failed"; exits non-zero
# on any failure.
set -euo pipefail
cd "$(dirname "$0")/../.."
root=$PWD
target=${CARGO_TARGET_DIR:-$root/target}
build=$root/tests/c/build
mkdir -p "$build"

gcc -std=c11 -Wall -Wextra -Werror -pedantic -O1 -I"$root/include" -I"$root/tests/c" \
    "$root/tests/c/abi_check.c" -o "$build/abi_check" -ldl -lm
echo "compiled $build/abi_check"

cargo build --quiet --release -p fmi-testmodel
total_pass=0
total_fail=0
c_args() { # ID: abi_check arguments from the variable table (xtask)
  cargo run --quiet --release -p xtask -- c-args "$1" 2>/dev/null ||
    cargo run --quiet --release -p xtask --no-default-features -- c-args "$1" # without the plant
}
# How the state matrix of abi_check reaches the states beyond stepComplete, per FMU, and a Real
# input it can set in every state that allows setting (value references of the variable tables):
# the oscillator's F (6), t_terminate (11) and panic_on_step (12); the plant's tau[1] (0), and the
# plant alone falls within its first second; the controller's q[1] (0). By default abi_check sets
# the fixed= parameter to -1 to reach the error state.
matrix_args() { # ID
  case $1 in
    fmi_testmodel) echo "input=6:0.5 discard=11:0.5 discard_time=1 fatal=12" ;;
    biped_plant) echo "input=0:0.0 discard_time=1" ;;
    biped_controller) echo "input=0:0.0" ;;
  esac
}
run() { # run ID LIB
  local id=$1 lib=$2 line args
  read -ra args <<<"$(c_args "$id") $(matrix_args "$id")"
  echo "== abi_check $lib"
  set +e
  "$build/abi_check" "$lib" "${args[@]}" | tee "$build/$id.log"
  set -e
  line=$(grep -E '^abi_check: [0-9]+ passed, [0-9]+ failed$' "$build/$id.log" | tail -1 || true)
  if [[ -z $line ]]; then
    total_fail=$((total_fail + 1))
    echo "abi_check on $lib did not finish"
    return
  fi
  read -r _ p _ f _ <<<"$line"
  total_pass=$((total_pass + p))
  total_fail=$((total_fail + ${f%,}))
}

run fmi_testmodel "$target/release/libfmi_testmodel.so"
for id in biped_plant biped_controller; do
  if [[ -f $target/release/lib$id.so ]]; then
    run $id "$target/release/lib$id.so"
  else
    echo "note: $target/release/lib$id.so not built (run cargo xtask fmu); $id not checked"
  fi
done
# valgrind memcheck over a short series of full life cycles (the long series: docs/robustness.md);
# on the oscillator it also covers the matrix's fatal state (a panic caught in every cell).
if command -v valgrind >/dev/null; then
  for id in fmi_testmodel biped_plant biped_controller; do
    lib=$target/release/lib$id.so
    [[ -f $lib ]] || continue
    read -ra args <<<"$(c_args "$id") $(matrix_args "$id")"
    echo "== valgrind memcheck, abi_check $lib cycles=${MEMCHECK_CYCLES:-200}"
    if ABI_CHECK_KEEP_LIBRARY=1 valgrind -q --leak-check=full --errors-for-leak-kinds=definite --error-exitcode=3 \
        "$build/abi_check" "$lib" "${args[@]}" cycles="${MEMCHECK_CYCLES:-200}" >"$build/$id.memcheck.log" 2>&1; then
      total_pass=$((total_pass + 1))
      echo "ok   memcheck $id: no invalid access, nothing definitely lost"
    else
      total_fail=$((total_fail + 1))
      echo "FAIL memcheck $id (see $build/$id.memcheck.log)"
      tail -30 "$build/$id.memcheck.log"
    fi
  done
else
  echo "note: valgrind not installed; memcheck skipped"
fi
echo "c-abi: $total_pass passed, $total_fail failed"
[[ $total_fail -eq 0 ]]
