#!/usr/bin/env bash
# Byte-identity check of a change: runs the same matrix of runs with two agvlab binaries
# (the build before a change and the build after it) and compares every output.
#
#   bash tests/identity.sh OLD_BINARY NEW_BINARY [SCRATCH_DIR]
#
# The matrix: every shipped world with its defaults; the car paths with LQR, pure
# pursuit, Stanley and the literal H-inf law; the 4WS paths with LQR and Stanley; the
# truck with LQR and pure pursuit; every path world on the design-model plant; the EKF
# and perfect state feedback; the Magic Formula vehicles; the disturbance profiles
# without compensation; the flatness velocity loop with and without compensation; the
# fixed and chapter tunings; other seeds; the external
# controller and estimator examples and a failing external controller. Then
# `reproduce all` and the smoke sweep. Compared: every file of every run directory
# (timing.json and the wall-clock fields aside), stdout without the wall time, stderr
# and the exit codes. Exit 0 when all are identical; the differing files are listed.
set -uo pipefail
[ $# -ge 2 ] || { sed -n 2,16p "$0"; exit 2; }
old=$(realpath "$1"); new=$(realpath "$2")
scratch=${3:-$(mktemp -d)}
cd "$(dirname "$0")/.."

matrix() { # BIN OUT
  local bin=$1 out=$2 i=0
  rm -rf "$out"; mkdir -p "$out"
  run() {
    i=$((i + 1)); local d; d="$out/$(printf %03d $i)"
    echo "$*" > "$d.cmd"
    "$bin" run "$@" --out "$d" > "$d.stdout" 2> "$d.stderr"; echo $? > "$d.rc"
  }
  for w in worlds/*.toml; do run "$(basename "$w" .toml)"; done
  for n in 1 2 3 4 5 6; do for c in lqr pure-pursuit stanley hinf-literal; do run car_path_$n --controller $c; done; done
  for n in 1 2 3 4 5 6; do for c in lqr stanley; do run ws4_path_$n --controller $c; done; done
  for n in 1 2 3; do for c in lqr pure-pursuit; do run truck_setpoint_$n --controller $c; done; done
  for n in 1 2 3 4 5 6; do run car_path_$n --plant model; run ws4_path_$n --plant model; done
  for n in 1 2 3; do run truck_setpoint_$n --plant model; done
  for w in car_path_3 car_path_4 ws4_path_3 ws4_path_4; do run $w --estimator ekf; run $w --estimator truth; done
  run car_path_3 --vehicle car_mf; run ws4_path_3 --vehicle ws4_mf; run truck_setpoint_2 --vehicle truck_trailer_mf
  for n in 1 2 3 4; do run disturbance_profile_$n --compensate off; done
  for n in 1 2 3 4; do for c in on off; do run disturbance_profile_$n --controller flatness --estimator dfkf --compensate $c; done; done
  for t in fixed chapter; do run car_path_3 --tuning $t; run ws4_path_5 --tuning $t; done
  run car_path_3 --seed 7; run truck_setpoint_1 --seed 11
  run car_path_3 --controller "exec:python3 examples/controllers/pd_steer.py"
  run car_path_3 --estimator "exec:python3 examples/estimators/luenberger.py"
  run car_path_3 --controller "exec:false"
  "$bin" reproduce all --out "$out/reproduce" > "$out/reproduce.stdout" 2>&1
  "$bin" sweep worlds/sweeps/smoke.toml --jobs 2 --out "$out/sweep" > /dev/null 2>&1
  echo "$i runs"
}

digest() { # OUT: one line per file, its contents normalized
  (cd "$1" && find . -type f ! -name timing.json ! -name '*.rrd' ! -name '*.stdout' -print0 | sort -z |
    while IFS= read -r -d '' f; do
      printf '%s %s\n' "$(sed -E 's/"wall_s": [0-9.e+-]+//; s#'"$1"'#OUT#g' "$f" | sha256sum | cut -c1-16)" "$f"
    done
   for f in *.stdout; do
      printf '%s %s\n' "$(sed -E 's/[0-9.]+ s wall//; s/in [0-9.]+ s//; s#'"$1"'#OUT#g' "$f" | sha256sum | cut -c1-16)" "$f"
   done)
}

matrix "$old" "$scratch/old" && matrix "$new" "$scratch/new"
if diff <(digest "$scratch/old") <(digest "$scratch/new") > "$scratch/diff.txt"; then
  echo "identical (outputs in $scratch)"
else
  echo "differ (outputs in $scratch):"; grep '^>' "$scratch/diff.txt" | cut -c20- ; exit 1
fi
