#!/usr/bin/env bash
# Rebuilds the bundled default CNN model (src/vinenav/assets/models/default.onnx + .json)
# from simulator data, on CPUs:
#   1. 5,000 labelled frames over the five vineyard presets (data/synth, 180x240),
#   2. the paper's random 70/15/15 split (seed 0),
#   3. transfer learning from the offline ImageNet EfficientNet-Lite0 weights at 120x160:
#      stem + blocks 0-3 frozen and their outputs cached for 3 augmented copies (zoom,
#      brightness, mirroring with left/right swapped), 8 epochs of RMSprop on the rest,
#   4. evaluation of the checkpoint on the test split (Table 2),
#   5. export to ONNX (fp32, fp16, static int8) with the edge tools, mirror-averaged (each
#      frame's logits averaged with its mirror image's, left/right swapped), evaluation of each,
#   6. the int8 model (fp16 if int8 loses accuracy) copied into the package.
# Usage: scripts/make_default_model.sh [--skip-data]   (env THREADS=2, SKIP_TRAIN=1 to re-export)
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
THREADS=${THREADS:-2}
DATA=data/synth
RUN=runs/default
export MUJOCO_GL=${MUJOCO_GL:-egl}

if [ "${1:-}" != "--skip-data" ]; then
  rm -rf "$DATA"
  $PY -m vinenav dataset synth --out "$DATA" --n 5000 --size 180 240 --seed 0
  $PY -m vinenav dataset split "$DATA" --seed 0
fi

if [ -z "${SKIP_TRAIN:-}" ]; then  # SKIP_TRAIN=1: export an existing runs/default
  $PY -m vinenav train --data "$DATA" --out "$RUN" --arch efficientnet_lite0 --pretrained imagenet \
    --input-size 120 160 --freeze-blocks 4 --cache-copies 3 --epochs 8 --batch-size 64 \
    --lr 3e-4 --zoom 0.15 --brightness 0.3 --mirror --seed 0 --threads "$THREADS"
fi
$PY -m vinenav evaluate "$RUN" --data "$DATA" --split test --out "$RUN/eval" \
  --json "$RUN/eval/report.json" --threads "$THREADS" --overwrite
$PY -m vinenav evaluate "$RUN" --data "$DATA" --split test --mirror-average \
  --out "$RUN/eval_mirror" --json "$RUN/eval_mirror/report.json" --threads "$THREADS" --overwrite

$PY -m vinenav export "$RUN" --out "$RUN/export" --name default --fp16 --int8 --calib 200 \
  --mirror-average
for m in "$RUN"/export/default*.onnx; do
  n=$(basename "$m" .onnx)
  $PY -m vinenav evaluate "$m" --data "$DATA" --split test --out "$RUN/eval_$n" \
    --json "$RUN/eval_$n/report.json" --threads "$THREADS" --overwrite
done
$PY - "$RUN" <<'PY'
import json, shutil, sys
from pathlib import Path
run = Path(sys.argv[1])
acc = {p.parent.name[5:]: json.loads(p.read_text())["report"]["accuracy"]
       for p in run.glob("eval_default*/report.json")}
print("[default] test accuracy:", acc)
ref = json.loads((run / "eval_mirror" / "report.json").read_text())["report"]["accuracy"]
pick = next((n for n in ("default_int8", "default_fp16") if n in acc and acc[n] >= ref - 0.005),
            "default_fp16")
dest = Path("src/vinenav/assets/models")
dest.mkdir(parents=True, exist_ok=True)
shutil.copyfile(run / "export" / f"{pick}.onnx", dest / "default.onnx")
side = json.loads((run / "export" / f"{pick}.json").read_text())
side["metrics"] = {"test_accuracy": acc[pick], "torch_test_accuracy": ref, "source": pick}
(dest / "default.json").write_text(json.dumps(side, indent=2) + "\n")
print(f"[default] bundled {pick} ({(dest / 'default.onnx').stat().st_size / 1e6:.1f} MB)")
PY
