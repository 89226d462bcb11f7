#!/usr/bin/env bash
# Reproduce the thesis (Laaksonen 2012) end to end on grasp-ml's simulated
# hands: record data sets mirroring those of 4.5.2-4.5.4 and chapter 5, run
# every experiment of chapters 3-5, and write a report that puts each of
# grasp-ml's tables beside the thesis's numbers (scripts/reproduce_report.py,
# thesis numbers from scripts/thesis_reference.json).
#
#   scripts/reproduce-thesis.sh --quick            # small version, < 10 min on 2 cores (CI runs it)
#   scripts/reproduce-thesis.sh                    # full version (docs/results/README.md has its run time)
#   scripts/reproduce-thesis.sh --out DIR --seed N --threads N
#
# Data sets are regenerated from seeds (never committed) and kept in
# OUT/data/, so a second run reuses them; each is recorded to a temporary name
# and renamed when complete, so an interrupted run never reuses a half set.
# Everything is deterministic for a seed. Outputs: OUT/<experiment>/ and
# OUT/README.md (the report); the full run also copies the report and its
# plots to docs/results/ when --publish is given.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
source "$here/setup.sh"
root="$(graspml_root)"

mode=full
out=""
seed=1
threads=0
publish=0
while [ $# -gt 0 ]; do
  case "$1" in
    --quick) mode=quick ;;
    --out) out="$2"; shift ;;
    --seed) seed="$2"; shift ;;
    --threads) threads="$2"; shift ;;
    --publish) publish=1 ;;
    -h|--help) sed -n 2,18p "$0"; exit 0 ;;
    *) echo "reproduce-thesis: unknown option '$1' (see --help)" >&2; exit 2 ;;
  esac
  shift
done
out="${out:-$root/out/reproduce-$mode}"
if [ -z "${GRASPML_SKIP_BUILD:-}" ]; then
  graspml_install_packages
  graspml_build "$root/build"
fi
gm="$root/build/apps/grasp-ml/grasp-ml"
export GRASPML_CONFIG_DIR="$root/configs"
export SOURCE_DATE_EPOCH=1355270400  # provenance time: the same files on every run
mkdir -p "$out/data"
start_all=$(date +%s)

# Sizes: grasps per data set (D1-D11), per knowledge cell, per drift session;
# the pose grid of chapter 5; planning runs.
if [ "$mode" = quick ]; then
  n_d=24; n_k=5; n_s=30; grid=4x4x6; plan_runs=6; curve_sizes=12,24,48; folds=3
  # Table 5.1 in MuJoCo: pose grid per object, runs, pose particles.
  sim_grid=3x3x3; sim_runs=2; sim_particles=300
  gp_eval_opts=()
else
  n_d=300; n_k=60; n_s=300; grid=11x11x25; plan_runs=100; curve_sizes=50,100,150,200; folds=10
  sim_grid=7x7x7; sim_runs=100; sim_particles=1000
  # Fig. 5.9 fits exact, FITC 33 % and FITC 5 % GPs to each of the eight
  # outputs (7 joints + stability) of the 3,025-point grid. With
  # configs/gp.json's 3 restarts x 200 evaluations that is hours of one core
  # (an exact evaluation on 2,420 points is a 2,420^3 Cholesky); one run of
  # 40 evaluations is docs/gp.md's full-grid RMSE protocol.
  gp_eval_opts=(--restarts 1 --max-evaluations 40)
fi
# Objects of the MuJoCo Table 5.1: those whose sim:3f top grasps can hold in
# the lift test (box and sphere never do, docs/plan.md).
sim_objects="cylinder sauce_bottle bottle"

# The data sets belong to their sizes and seed: a run with other ones starts
# from fresh data instead of mixing.
params="mode=$mode seed=$seed n_d=$n_d n_k=$n_k n_s=$n_s grid=$grid"
if [ -f "$out/data/params.txt" ] && [ "$(cat "$out/data/params.txt")" != "$params" ]; then
  echo "reproduce-thesis: $out/data was recorded with other parameters; recording again" >&2
  rm -rf "$out/data"
  mkdir -p "$out/data"
fi
echo "$params" > "$out/data/params.txt"

timing="$out/timing.tsv"
: > "$timing"
step() {  # step NAME command...: run, time, log
  local name="$1"; shift
  local t0; t0=$(date +%s)
  echo "== $name" >&2
  "$@"
  echo -e "$name\t$(( $(date +%s) - t0 ))" >> "$timing"
}

# record NAME HAND OBJECT STRATEGY N SEED [extra record options]
record() {
  local name="$1" hand="$2" object="$3" strategy="$4" n="$5" s="$6"; shift 6
  local f="$out/data/$name.h5"
  [ -f "$f" ] && return 0
  rm -f "$f.partial"
  local t0; t0=$(date +%s)
  "$gm" record -q --hand "$hand" --object "$object" --strategy "$strategy" --n "$n" --seed "$s" \
    --threads "$threads" --session "$name" -o "$f.partial" "$@"
  mv "$f.partial" "$f"
  recorded_in "$f" "$t0"
}
# recorded_in FILE T0: keep the recording time beside the data set, so a run
# that reuses it (a second start) still reports what recording it cost.
recorded_in() { echo "$(( $(date +%s) - $2 ))" > "$1.seconds"; }
# record_into FILE-NAME ...: several recordings appended into one file (knowledge sets)
append_into() {
  local name="$1" hand="$2" object="$3" strategy="$4" n="$5" s="$6"; shift 6
  local f="$out/data/$name.h5.partial"
  local opt=()
  [ -f "$f" ] && opt=(--append)
  "$gm" record -q --hand "$hand" --object "$object" --strategy "$strategy" --n "$n" --seed "$s" \
    --threads "$threads" -o "$f" "${opt[@]}" "$@"
}

record_datasets() {
  # 4.5.2: D1-D5 three-finger hand (SDH), D6-D11 parallel jaw (WRT-102).
  record D1 sim:3f cylinder side "$n_d" $((seed + 1))
  record D2 sim:3f bottle side "$n_d" $((seed + 2))
  record D3 sim:3f bottle top "$n_d" $((seed + 3))
  record D4 sim:3f cylinder spherical "$n_d" $((seed + 4))
  record D5 sim:3f bottle spherical "$n_d" $((seed + 5))
  record D6 sim:pjg box side "$n_d" $((seed + 6))
  record D7 sim:pjg box top "$n_d" $((seed + 7))
  record D8 sim:pjg cylinder side "$n_d" $((seed + 8))
  record D9 sim:pjg bottle side "$n_d" $((seed + 9))
  record D10 sim:pjg sauce_bottle side "$n_d" $((seed + 10))
  record D11 sim:pjg sphere top "$n_d" $((seed + 11))
}

record_knowledge() {
  # 4.5.3: primitive shapes at three scales with top, side and spherical
  # grasps (three-finger hand), plus "natural" objects (bottle, sauce bottle).
  local f="$out/data/knowledge.h5"
  [ -f "$f" ] && return 0
  rm -f "$f.partial"
  local k=100 t0; t0=$(date +%s)
  for object in box cylinder sphere; do
    for scale in 0.75 1 1.25; do
      for strategy in side top spherical; do
        k=$((k + 1))
        append_into knowledge sim:3f "$object" "$strategy" "$n_k" $((seed + k)) --scale "$scale" --session "k$k"
      done
    done
  done
  for object in bottle sauce_bottle; do
    for strategy in side top; do
      k=$((k + 1))
      append_into knowledge sim:3f "$object" "$strategy" "$n_k" $((seed + k)) --session "k$k"
    done
  done
  mv "$f.partial" "$f"
  recorded_in "$f" "$t0"
}

record_sessions() {
  # Table 4.16: two recording sessions of the same grasps in one file; the
  # second with a sensor that has lost 15 % of its gain, reads 40 counts
  # high and keeps drifting (the thesis's drift and hysteresis, chapter 6).
  local f="$out/data/sessions.h5"
  [ -f "$f" ] && return 0
  rm -f "$f.partial"
  local t0; t0=$(date +%s)
  append_into sessions sim:pjg cylinder side "$n_s" $((seed + 201)) --session S1
  append_into sessions sim:pjg cylinder side "$n_s" $((seed + 202)) --session S2 \
    --set sensor.session_gain=0.85 --set sensor.session_offset=40 --drift -0.2
  mv "$f.partial" "$f"
  recorded_in "$f" "$t0"
}

record_grid() {
  # Chapter 5: a pose grid (x, z, theta) of one object for the GP model.
  record G1 sim:3f cylinder grid 1 $((seed + 301)) --grid "$grid"
}

step record.D1-D11 record_datasets
step record.knowledge record_knowledge
step record.sessions record_sessions
step record.grid record_grid

# Chapter 5 in MuJoCo: a pose grid per object around its centre (x, z within
# +-30 mm, theta within +-60 deg: where the planner searches), each grid
# point one top grasp with the lift test of configs/plan_sim.json's world
# (no +-90 deg rotations). The file name carries the grid size, so quick and
# full never mix.
sim_grid_set=(--set 'strategies.grid.x=[-0.03,0.03]' --set 'strategies.grid.z=[-0.03,0.03]'
  --set 'strategies.grid.theta_deg=[-60,60]' --set 'protocol.rotate_axes=[]')
record_sim_grids() {
  for o in $sim_objects; do
    record "P_${o}_$sim_grid" sim:3f "$o" grid 1 $((seed + 311)) --grid "$sim_grid" "${sim_grid_set[@]}"
  done
}
step record.sim_grids record_sim_grids

D=()
for i in $(seq 1 11); do D+=("$out/data/D$i.h5"); done
ev=("$gm" eval --seed "$seed" --threads "$threads" -k "$folds" -q)

# Tables 4.3-4.5 and Fig. 4.15: every representation x classifier on D1-D11.
step tables_4_3-4_5 "${ev[@]}" --data "${D[@]}" --features all --classifiers all --histograms -o "$out/t4_3-4_5"
# Fig. 4.11: classification rate of each single moment feature.
mkdir -p "$out/fig_4_11"
step fig_4_11 "$gm" extract "$out/data/D1.h5" --features moments --per-feature-rate "$out/fig_4_11/rates.csv" \
  -o "$out/fig_4_11/features.h5"
K="$out/data/knowledge.h5"
# Table 4.6: learning curve; Table 4.7: unknown objects (leave one object out);
# Table 4.8: train on one object, test on the others; Table 4.9: the hierarchy;
# Table 4.10: trained on the primitive shapes, tested on the natural objects.
step table_4_6 "${ev[@]}" --data "$K" --protocol curve --sizes "$curve_sizes" -f moments -c adaboost,svm -o "$out/t4_6"
step table_4_7 "${ev[@]}" --data "$K" --protocol loo --group object -f moments -c adaboost,svm -o "$out/t4_7"
step table_4_8 "${ev[@]}" --data "$K" --protocol train-test --group object --train-on cylinder -f moments -c adaboost,svm \
  -o "$out/t4_8"
step table_4_9 "${ev[@]}" --data "$K" --protocol hierarchy --level root --level object_class --level object_class,strategy \
  -f moments -c adaboost -o "$out/t4_9"
step table_4_10 "${ev[@]}" --data "$K" --protocol train-test --group object --train-on box,cylinder,sphere \
  --test-on bottle,sauce_bottle -f moments -c adaboost,svm -o "$out/t4_10"
# Tables 4.11-4.15, Figs 4.6-4.7: continuous stability on D8; Table 4.16: session 1 -> session 2.
step tables_4_11-4_15 "$gm" eval --continuous "$out/data/D8.h5" --seed "$seed" --threads "$threads" -k "$folds" -q \
  -o "$out/t4_11-4_15" --plot-sequences "$("/usr/bin/python3" -c '
import h5py, sys
with h5py.File(sys.argv[1], "r") as f:
    n = int(f.attrs["sequence_count"]); ids = [x.decode() for x in f["sequences/id"][:n]]; lab = list(f["sequences/label"][:n])
print(",".join([ids[lab.index(1)], ids[lab.index(0)]]))' "$out/data/D8.h5")"
S="$out/data/sessions.h5"
step table_4_16 "$gm" eval --continuous "$S" --train-sessions S1 --test-sessions S2 --seed "$seed" --threads "$threads" -q \
  -o "$out/t4_16"
step table_4_16_same_session "$gm" eval --continuous "$S" --where session=S2 --seed "$seed" --threads "$threads" \
  -k "$folds" -q -o "$out/t4_16_same"
# Drift (issue 14): how far apart the sessions are, and single-shot cross-session
# rates with each compensation beside the same-session rate.
step drift_measure "$gm" drift "$S" --sessions S1,S2 -o "$out/drift" -q
step drift_compensation "${ev[@]}" --data "$S" --train-sessions S1 --test-sessions S2 -f moments -c svm \
  --compensate none,baseline,robust,session -o "$out/drift_eval"
step drift_same_session "${ev[@]}" --data "$S" --where session=S2 -f moments -c svm -o "$out/drift_same"
# Chapter 5: Fig. 5.9 (exact vs FITC GP on the recorded grid), Fig. 5.5 (a 2-D
# planning run), Table 5.1 and Fig. 5.10 (planning benchmark).
step fig_5_9 "$gm" gp eval --data "$out/data/G1.h5" --inputs x,z,theta --outputs joints,stability --seed "$seed" \
  "${gp_eval_opts[@]}" --threads "$threads" -o "$out/fig_5_9" --json > /dev/null
step fig_5_5 "$gm" plan run --object rect6x2 --true-pose 0,-0.3,-15 --grasps 4 --seed "$seed" -o "$out/fig_5_5" --json \
  > "$out/fig_5_5.json"
step table_5_1 "$gm" plan bench --runs "$plan_runs" --grasps 4 --objective both --seed "$seed" --threads "$threads" \
  -o "$out/table_5_1.md" --csv "$out/table_5_1.csv" --json > "$out/table_5_1.json"
# Table 5.1 with every grasp executed by the MuJoCo hand (issue 9 point 3): GP
# models of the simulated objects (stability threshold 0.5 = the simulator's
# label), plan bench --world sim:3f in the simulator's units (configs/plan_sim.json).
table_5_1_sim() {
  local d="$out/table_5_1_sim" models=() names=()
  mkdir -p "$d"
  for o in $sim_objects; do
    "$gm" gp fit --data "$out/data/P_${o}_$sim_grid.h5" --inputs x,z,theta --outputs joints,stability \
      --set stability_threshold=0.5 --seed "$seed" -o "$d/$o.gpm" > /dev/null
    models+=("$d/$o.gpm"); names+=("$o")
  done
  "$gm" plan bench --config "$root/configs/plan_sim.json" --world sim:3f \
    --objects "$(IFS=,; echo "${models[*]}")" --sim-objects "$(IFS=,; echo "${names[*]}")" \
    --runs "$sim_runs" --grasps 4 --particles "$sim_particles" --seed "$seed" --threads "$threads" \
    -o "$out/table_5_1_sim.md" --csv "$out/table_5_1_sim.csv" --json > "$out/table_5_1_sim.json"
}
step table_5_1_sim table_5_1_sim
# Chapter 3: one abstract action on two embodiments, and failure detection (Fig. 3.14).
mkdir -p "$out/ch3"
A="$root/configs/actions/pick_and_place.xml"
ch3() {
  "$gm" action translate "$A" --platform kin:3f --json > "$out/ch3/translate_3f.json"
  "$gm" action translate "$A" --platform kin:pjg --json > "$out/ch3/translate_pjg.json"
  "$gm" action run "$A" --platform kin:3f --log "$out/ch3/run_3f.json" --plot "$out/ch3/run_3f.png" --json \
    > "$out/ch3/summary_3f.json"
  "$gm" action run "$A" --platform kin:pjg --log "$out/ch3/run_pjg.json" --plot "$out/ch3/run_pjg.png" --json \
    > "$out/ch3/summary_pjg.json"
  # Heavier than declared: the grasp is lost during transport and detected.
  echo "(expected next: the action ends in its failure state — that is the failure detection of Fig. 3.14)" >&2
  "$gm" action run "$A" --platform kin:pjg --object-mass 1.5 --log "$out/ch3/run_fail.json" --plot "$out/ch3/run_fail.png" \
    --json > "$out/ch3/summary_fail.json" || true
}
step chapter_3 ch3

echo -e "total\t$(( $(date +%s) - start_all ))" >> "$timing"
step report /usr/bin/python3 "$here/reproduce_report.py" "$out" --mode "$mode" --seed "$seed" \
  --reference "$here/thesis_reference.json"
if [ "$publish" = 1 ]; then
  rm -rf "$root/docs/results"
  mkdir -p "$root/docs/results"
  /usr/bin/python3 "$here/reproduce_report.py" "$out" --mode "$mode" --seed "$seed" \
    --reference "$here/thesis_reference.json" --publish "$root/docs/results"
fi
echo "report: $out/README.md"
