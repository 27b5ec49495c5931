#!/usr/bin/env bash
# Learning from the field, in the simulator:
#   a CNN trained on vineyard type A is deployed on type B; the robot drives B with its depth
#   layer and labels its own frames; the CNN is fine-tuned on them (with a replay share of A).
# Reports the accuracy on B before and after, A's accuracy before and after (forgetting), and
# the share of wrong auto-labels (against the simulator's ground truth). A control fine-tunes on
# the same frames with their true labels (ORACLE=0 skips it).
# Resumable: a step whose output exists is skipped. Sizes are set for a 2-core CPU; raise them
# with the environment variables below on a bigger machine.
set -euo pipefail
cd "$(dirname "$0")/.."
A=${A:-full_canopy}            # the vineyard the model was trained on
B=${B:-dormant}                # the vineyard it is deployed on
N_A=${N_A:-600}                # simulator frames of A (70/15/15 split)
N_TEST=${N_TEST:-300}          # labelled test frames of B
N_AUTO=${N_AUTO:-300}          # frames the robot labels itself on B
EPOCHS=${EPOCHS:-4}            # training epochs on A
FT_EPOCHS=${FT_EPOCHS:-3}      # fine-tuning epochs on the auto-labels
SHARE=${SHARE:-0.3}            # replay share of A's training split while fine-tuning
SIZE=${SIZE:-160}              # network input (square)
THREADS=${THREADS:-2}
DATA=${DATA:-data/field}
OUT=${OUT:-runs/field}
export MUJOCO_GL=${MUJOCO_GL:-egl}
V=".venv/bin/vinenav"
mkdir -p "$DATA" "$OUT"
step() { echo "[field] $*" >&2; }

if [ ! -f "$DATA/$A/manifest.csv" ]; then
  step "1/7 simulator data set of $A ($N_A frames)"
  $V dataset synth --out "$DATA/$A" --n "$N_A" --vineyard "$A" --seed 1
  $V dataset split "$DATA/$A" --seed 0
fi
if [ ! -f "$DATA/${B}_test/manifest.csv" ]; then
  step "2/7 labelled test set of $B ($N_TEST frames)"
  $V dataset synth --out "$DATA/${B}_test" --n "$N_TEST" --vineyard "$B" --seed 2
  $V dataset split "$DATA/${B}_test" --fractions 0 0 1
fi
if [ ! -f "$OUT/model_A/model.safetensors" ]; then
  step "3/7 train on $A"
  $V train --data "$DATA/$A" --out "$OUT/model_A" --epochs "$EPOCHS" --input-size "$SIZE" "$SIZE" \
    --threads "$THREADS" --seed 0
fi
step "4/7 evaluate on $B and on $A before fine-tuning"
[ -f "$OUT/before.json" ] || $V evaluate "$OUT/model_A" --data "$DATA/${B}_test" --json "$OUT/before.json" --threads "$THREADS"
[ -f "$OUT/old_before.json" ] || $V evaluate "$OUT/model_A" --data "$DATA/$A" --json "$OUT/old_before.json" --threads "$THREADS"
if [ ! -f "$DATA/${B}_auto/autolabel.json" ]; then
  step "5/7 the robot labels $N_AUTO frames in $B"
  rm -rf "$DATA/${B}_auto"
  $V autolabel --vineyard "$B" --frames "$N_AUTO" --out "$DATA/${B}_auto" --seed 3
fi
if [ ! -f "$OUT/model_A_ft/model.safetensors" ]; then
  step "6/7 fine-tune on the auto-labels with a replay share of $SHARE of $A"
  $V train --finetune "$OUT/model_A" --data "$DATA/${B}_auto" --replay "$DATA/$A" --replay-share "$SHARE" \
    --epochs "$FT_EPOCHS" --input-size "$SIZE" "$SIZE" --out "$OUT/model_A_ft" --threads "$THREADS" --seed 0
fi
step "7/7 evaluate after fine-tuning"
[ -f "$OUT/after.json" ] || $V evaluate "$OUT/model_A_ft" --data "$DATA/${B}_test" --json "$OUT/after.json" --threads "$THREADS"
[ -f "$OUT/old_after.json" ] || $V evaluate "$OUT/model_A_ft" --data "$DATA/$A" --json "$OUT/old_after.json" --threads "$THREADS"
if [ "${ORACLE:-1}" = 1 ]; then
  # Control: the same frames with the simulator's true labels, fine-tuned the same way.
  if [ ! -f "$OUT/model_A_oracle/model.safetensors" ]; then
    step "control: fine-tune on the same frames with their true labels"
    $V experiment field --oracle "$DATA/${B}_auto" "$DATA/${B}_oracle" --overwrite  # a copy from an interrupted run
    $V train --finetune "$OUT/model_A" --data "$DATA/${B}_oracle" --replay "$DATA/$A" --replay-share "$SHARE" \
      --epochs "$FT_EPOCHS" --input-size "$SIZE" "$SIZE" --out "$OUT/model_A_oracle" --threads "$THREADS" --seed 0
  fi
  [ -f "$OUT/oracle_after.json" ] || $V evaluate "$OUT/model_A_oracle" --data "$DATA/${B}_test" --json "$OUT/oracle_after.json" --threads "$THREADS"
fi
$V experiment field "$OUT" "$DATA/${B}_auto" --overwrite  # the summary of this run, anew
