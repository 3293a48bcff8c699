#!/usr/bin/env bash
# Compiles tests/c/abi_check.c (C11, -Wall -Werror) against the cbindgen
# header and runs it on the FMU shared libraries: the test oscillator
# always, the plant and the controller when their release libraries have been built (by
# `cargo xtask fmu`). Then the C master tests/c/master.c runs the plant and controller FMUs
# in closed loop and its CSV is compared with the Rust master's `biped simulate --out`
# (tests/c/csv_compare.c). Ends with "c-abi: N passed, M failed"; exits non-zero
# on any failure.
set -euo pipefail
cd "$(dirname "$0")/../.."
root=$PWD
target=${CARGO_TARGET_DIR:-$root/target}
# the cargo profile the libraries were built in: scripts/test.sh sets `quick` (its test build's)
profile=${BIPED_PROFILE:-release}
lib_dir=$target/$profile
fmus=${BIPED_FMU_DIR:-$root/target/fmu}
build=$root/tests/c/build
mkdir -p "$build"

gcc -std=c11 -Wall -Wextra -Werror -pedantic -O1 -I"$root/include" -I"$root/tests/c" \
    "$root/tests/c/abi_check.c" -o "$build/abi_check" -ldl -lm
echo "compiled $build/abi_check"

cargo build --quiet --profile "$profile" -p fmi-testmodel
total_pass=0
total_fail=0
c_args() { # ID: abi_check arguments from the variable table (xtask)
  cargo xtask c-args "$1" 2>/dev/null ||
    cargo run --quiet --profile quick -p xtask --no-default-features -- c-args "$1" # without the plant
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
# Adds the counts of a check's last summary line (`NAME: P passed, F failed`) in LOG to the totals;
# a check without one (it crashed or hung) counts as one failure.
count_summary() { # count_summary NAME LOG WHAT
  local line p f
  line=$(grep -E "^$1: [0-9]+ passed, [0-9]+ failed\$" "$2" | tail -1 || true)
  if [[ -z $line ]]; then
    total_fail=$((total_fail + 1))
    echo "$3 did not finish"
    return
  fi
  read -r _ p _ f _ <<<"$line"
  total_pass=$((total_pass + p))
  total_fail=$((total_fail + ${f%,}))
}
# Runs a check program under valgrind memcheck (LOG its output) and counts it: passed with no
# invalid access and nothing definitely lost.
memcheck() { # memcheck WHAT LOG PROGRAM ARGS...
  local what=$1 log=$2
  shift 2
  if ABI_CHECK_KEEP_LIBRARY=1 valgrind -q --leak-check=full --errors-for-leak-kinds=definite --error-exitcode=3 \
      "$@" >"$log" 2>&1; then
    total_pass=$((total_pass + 1))
    echo "ok   memcheck $what: no invalid access, nothing definitely lost"
  else
    total_fail=$((total_fail + 1))
    echo "FAIL memcheck $what (see $log)"
    tail -30 "$log"
  fi
}
run() { # run ID LIB
  local id=$1 lib=$2 args
  read -ra args <<<"$(c_args "$id") $(matrix_args "$id")"
  echo "== abi_check $lib"
  set +e
  "$build/abi_check" "$lib" "${args[@]}" | tee "$build/$id.log"
  set -e
  count_summary abi_check "$build/$id.log" "abi_check on $lib"
}

run fmi_testmodel "$lib_dir/libfmi_testmodel.so"
for id in biped_plant biped_controller; do
  if [[ -f $lib_dir/lib$id.so ]]; then
    run $id "$lib_dir/lib$id.so"
  else
    echo "note: $lib_dir/lib$id.so not built (run cargo xtask fmu); $id not checked"
  fi
done
# Model Exchange: the plant's whole ME call sequence (a fixed-step master with zero location
# written in C, against the co-simulation run) and its misuse cases (tests/c/me_check.c).
gcc -std=c11 -Wall -Wextra -Werror -pedantic -O1 -I"$root/include" -I"$root/tests/c" \
    "$root/tests/c/me_check.c" -o "$build/me_check" -ldl -lm
if [[ -f $lib_dir/libbiped_plant.so && -f $fmus/biped_plant.fmu ]]; then
  read -r nx nz <<<"$(python3 -c 'import sys, zipfile, re
md = zipfile.ZipFile(sys.argv[1]).read("modelDescription.xml").decode()
ders = re.search(r"<Derivatives>(.*?)</Derivatives>", md, re.S)
print(len(re.findall(r"<Unknown ", ders.group(1))) if ders else 0, re.search(r"numberOfEventIndicators=\"(\d+)\"", md).group(1))' \
    "$fmus/biped_plant.fmu")"
  read -ra args <<<"$(c_args biped_plant)"
  fixed=$(printf '%s\n' "${args[@]}" | sed -n 's/^fixed=//p')
  me_args=("${args[@]}" nx="$nx" nz="$nz" input=1 fixed="$fixed")
  echo "== me_check libbiped_plant.so (nx=$nx nz=$nz)"
  set +e
  "$build/me_check" "$lib_dir/libbiped_plant.so" "${me_args[@]}" | tee "$build/me_check.log"
  set -e
  count_summary me_check "$build/me_check.log" me_check
fi
# valgrind memcheck over a short series of full life cycles (the long series: docs/robustness.md);
# on the oscillator it also covers the matrix's fatal state (a panic caught in every cell).
if command -v valgrind >/dev/null; then
  for id in fmi_testmodel biped_plant biped_controller; do
    lib=$lib_dir/lib$id.so
    [[ -f $lib ]] || continue
    read -ra args <<<"$(c_args "$id") $(matrix_args "$id")"
    echo "== valgrind memcheck, abi_check $lib cycles=${MEMCHECK_CYCLES:-200}"
    memcheck "$id" "$build/$id.memcheck.log" "$build/abi_check" "$lib" "${args[@]}" cycles="${MEMCHECK_CYCLES:-200}"
  done
  # the Model Exchange sequence and its misuse cases, once
  if [[ -x $build/me_check && -n ${me_args+set} ]]; then
    echo "== valgrind memcheck, me_check libbiped_plant.so"
    memcheck "me_check biped_plant" "$build/me_check.memcheck.log" \
      "$build/me_check" "$lib_dir/libbiped_plant.so" "${me_args[@]}"
  fi
else
  echo "note: valgrind not installed; memcheck skipped"
fi

# The C master: the two FMUs unpacked, loaded by dlopen, connected by name from their
# modelDescription.xml, stepped in the Rust master's Gauss-Seidel order; the CSV must equal
# `biped simulate --out` to 1e-9 (it is bit-identical when the order is the same).
tally() { # tally ok|fail MESSAGE
  if [[ $1 == ok ]]; then total_pass=$((total_pass + 1)); echo "ok   $2"; else total_fail=$((total_fail + 1)); echo "FAIL $2"; fi
}
for c in master csv_compare; do
  gcc -std=c11 -Wall -Wextra -Werror -pedantic -O1 -I"$root/include" "$root/tests/c/$c.c" -o "$build/$c" -ldl -lm
done
echo "compiled $build/master, $build/csv_compare"
if [[ -f $fmus/biped_plant.fmu && -f $fmus/biped_controller.fmu ]]; then
  stop=${C_MASTER_STOP:-5}
  for id in biped_plant biped_controller; do
    rm -rf "$build/fmu/$id"
    python3 -m zipfile -e "$fmus/$id.fmu" "$build/fmu/$id"
  done
  echo "== C master, $stop s"
  if "$build/master" "$build/fmu/biped_plant" "$build/fmu/biped_controller" stop="$stop" out="$build/c_master.csv" >"$build/c_master.log"; then
    summary=$(grep '^master: ' "$build/c_master.log")
    echo "$summary"
    read -r steps fallen <<<"$(sed -E 's/.* step (-?[0-9]+), fallen (-?[0-9]+),.*/\1 \2/' <<<"$summary")"
    if [[ $summary == *"terminated 0"* && $fallen == 0 && $steps -ge 3 ]]; then
      tally ok "C master: $(grep -c '^connect ' "$build/c_master.log") connections by name, walks $stop s ($steps steps, no fall)"
    else
      tally fail "C master: did not walk: $summary"
    fi
  else
    tally fail "C master exited with an error (see $build/c_master.log)"
    tail -5 "$build/c_master.log"
  fi
  # the Rust master: $BIPED_BIN when the caller has just built it (scripts/test.sh, after cargo
  # test, whose integration tests build it: `cargo build -p biped` would build it again with
  # other dependency features), else built here
  biped=${BIPED_BIN:-}
  if [[ -z $biped ]]; then
    cargo build --quiet --profile "$profile" -p biped
    biped=$lib_dir/biped
  fi
  # The C master runs the FMUs' own start values: the lean-back gait's (the Rust master's default gait is upright).
  "$biped" simulate --gait lean-back --plant "$fmus/biped_plant.fmu" --controller "$fmus/biped_controller.fmu" \
    --stop "$stop" --out "$build/rust_master.csv" >/dev/null
  if line=$("$build/csv_compare" "$build/c_master.csv" "$build/rust_master.csv" 1e-9); then
    tally ok "C master = Rust master to 1e-9: $line"
  else
    tally fail "C master differs from the Rust master: $line"
  fi
  # The comparison can fail: a 1e-3 N m disturbance torque on d[3] (unknown to the Rust run) must show.
  "$build/master" "$build/fmu/biped_plant" "$build/fmu/biped_controller" stop="$stop" out="$build/c_master_d3.csv" 'set=d[3]=1e-3' >/dev/null
  if line=$("$build/csv_compare" "$build/c_master_d3.csv" "$build/rust_master.csv" 1e-9); then
    tally fail "csv_compare did not see a disturbance of 1e-3 N m: $line"
  else
    tally ok "csv_compare sees a 1e-3 N m disturbance on d[3]: $line"
  fi
  # Any master, any controller: the C master and the Rust master with the third-party C PD FMU
  # (tests/c/third_party_pd, built here as tests/python/test_third_party_controller.py does).
  pd=$root/tests/c/third_party_pd
  pdb=$build/fmu/third_party_pd
  guid=$(sed -n 's/.* guid="\([^"]*\)".*/\1/p' "$pd/modelDescription.xml" | head -1)
  rm -rf "$pdb" "$build/fmu/third_party_pd.fmu"
  mkdir -p "$pdb/binaries/linux64"
  cp "$pd/modelDescription.xml" "$pdb/"
  gcc -std=c11 -Wall -Wextra -Werror -pedantic -O2 -shared -fPIC -DPD_GUID="\"$guid\"" "$pd/third_party_pd.c" \
    -o "$pdb/binaries/linux64/third_party_pd.so" -lm
  (cd "$pdb" && python3 -m zipfile -c ../third_party_pd.fmu modelDescription.xml binaries)
  "$build/master" "$build/fmu/biped_plant" "$pdb" stop="$stop" out="$build/c_master_pd.csv" >"$build/c_master_pd.log" || true
  "$biped" simulate --gait lean-back --plant "$fmus/biped_plant.fmu" --controller "$build/fmu/third_party_pd.fmu" \
    --stop "$stop" --out "$build/rust_master_pd.csv" >/dev/null || true
  summary=$(grep '^master: ' "$build/c_master_pd.log" || echo "no summary")
  line=""
  if [[ $summary == *"terminated 0"* && $summary == *"fallen 0"* ]] &&
    line=$("$build/csv_compare" "$build/c_master_pd.csv" "$build/rust_master_pd.csv" 1e-9); then
    tally ok "C master with the third-party PD walks and = Rust master with it: $line"
  else
    tally fail "C master with the third-party PD: $summary; ${line:-no comparison}"
  fi
else
  echo "note: $fmus/biped_plant.fmu or biped_controller.fmu missing (run cargo xtask fmu); C master not run"
fi
echo "c-abi: $total_pass passed, $total_fail failed"
[[ $total_fail -eq 0 ]]
