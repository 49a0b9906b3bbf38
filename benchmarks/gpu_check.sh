#!/usr/bin/env bash
# GPU check, one call on a CUDA machine, from the repository root:
#
#     DEADLINE_S=480 bash benchmarks/gpu_check.sh [OUT_DIR]          # default runs/gpu_check; about 8 minutes at most
#
# (the parts' own time limits add up to 19.5 minutes, 23.5 with 2+ GPUs; DEADLINE_S, below, caps the whole)
# 1. render the default synthetic benchmark (data/synthetic, which step_time.py reads) with one worker per core;
# 2. the notebook cells flagged `#| cuda` (nbdev_test --flags cuda) of every notebook that has them;
# 3. benchmarks/step_time.py for baseline and full at 640x192, batch 4, in fp32 and in bf16 (ratios: full / baseline);
# 4. a smoke training run of nbs/train.ipynb on the GPU (papermill, -p device cuda);
# 5. step_time.py in fp32 for baseline and full, eager and with compile=inductor (one call each, the compiled after the
#    eager; 4 warm-up steps: the compiling ones), last of the one-GPU parts: it may take its whole 240 s;
# 6. with 2 or more GPUs: the same smoke run in 2 processes (depthpose-train -p nproc 2: torchrun, DDP, NCCL).
# Everything lands in OUT_DIR/gpu_check.json and a table in gpu_check.md (benchmarks/gpu_check_summary.py: each part's
# ok, seconds, and its numbers or the tail of its output; GIT_COMMIT= names the commit where the tree has no .git);
# a part that fails does not stop the others.
#
# Environment: PY, the interpreter (default .venv/bin/python, else python3). WHEELS=DIR, for a machine without network
# whose Python already has torch and the scientific stack (numpy, scipy, matplotlib, opencv, scikit-image, tqdm,
# tensorboard) but not the rest: the wheels of benchmarks/gpu_wheels.txt in DIR (`make gpu-wheels` downloads them on a
# machine with network, for Python 3.12: PYVER=) and this package are installed into OUT_DIR/site, which goes first on
# PYTHONPATH. DEVICE=cpu rehearses every part on a machine without a GPU (the `#| cuda` cells then fail; its numbers
# say nothing about a GPU), and STEP_ARGS, step_time.py arguments that override the parts' own (e.g. "--height 64
# --width 192"), makes it quick.
# DEADLINE_S=N: the whole check ends within about N s (from its start, the install included; the parts' own limits add
# up to more): a part gets at most the time left, one with under 15 s left is skipped (rc -1), and the JSON is written.
set -uo pipefail
cd "$(dirname "$0")/.."
T0=$(date +%s); OUT=${1:-runs/gpu_check}; DEVICE=${DEVICE:-cuda}; STEP_ARGS=${STEP_ARGS:-}; DEADLINE_S=${DEADLINE_S:-0}
if [ -z "${PY:-}" ]; then if [ -x .venv/bin/python ]; then PY=.venv/bin/python; else PY=python3; fi; fi
BIN=$(dirname "$(command -v "$PY")")
mkdir -p "$OUT"
if [ -n "${WHEELS:-}" ]; then
  if ! compgen -G "$WHEELS/*.whl" > /dev/null; then
    echo "gpu_check: no wheels in WHEELS=$WHEELS; \`make gpu-wheels WHEELS=$WHEELS\` downloads them (PYVER= the Python of this machine)" >&2
    exit 1
  fi
  SITE="$(cd "$OUT" && pwd)/site"
  # one pip call for the wheels and this package: a second `--target --upgrade` call would replace SITE/bin
  if ! "$PY" -m pip install --no-index --no-deps --no-build-isolation --no-compile --no-cache-dir --upgrade \
         --target "$SITE" "$WHEELS"/*.whl . > "$OUT/wheels.log" 2>&1; then
    tail -20 "$OUT/wheels.log" >&2
    echo "gpu_check: installing $WHEELS/*.whl and this package into $SITE failed (whole log: $OUT/wheels.log)" >&2; exit 1
  fi
  export PYTHONPATH="$SITE${PYTHONPATH:+:$PYTHONPATH}"; BIN="$SITE/bin"
fi
part() {   # part NAME TIMEOUT_S COMMAND...: run it, record ok / seconds / log
  local name=$1 limit=$2; shift 2
  local t0=$(date +%s)
  if [ "$DEADLINE_S" -gt 0 ]; then                # the parts share DEADLINE_S: a part gets at most what is left
    local left=$(( DEADLINE_S - (t0 - T0) ))
    if [ "$left" -lt 15 ]; then
      echo "skipped: DEADLINE_S=$DEADLINE_S s reached" > "$OUT/$name.log"; echo '{"rc": -1, "seconds": 0}' > "$OUT/$name.status.json"
      return
    fi
    [ "$left" -lt "$limit" ] && limit=$left
  fi
  timeout "$limit" "$@" > "$OUT/$name.log" 2>&1; local rc=$?
  echo "{\"rc\": $rc, \"seconds\": $(( $(date +%s) - t0 ))}" > "$OUT/$name.status.json"
}
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader > "$OUT/gpu.txt" 2> /dev/null ||
  echo "none: nvidia-smi is missing or failed" > "$OUT/gpu.txt"
part render 300 "$PY" data_scripts/make_synthetic.py --root data/synthetic --workers "$(nproc)"   # its defaults: the default benchmark
for nb in $(grep -l '#| cuda' nbs/*.ipynb); do
  part "cuda_cells_$(basename "$nb" .ipynb)" 180 "$BIN/nbdev_test" --flags cuda --path "$nb"
done
for prec in fp32 bf16; do
  part "step_time_$prec" 150 "$PY" benchmarks/step_time.py --device "$DEVICE" --height 192 --width 640 --batch-size 4 \
       --steps 6 --warmup 2 --presets baseline full --precision "$prec" --out "$OUT/step_time_$prec.json" $STEP_ARGS
done
part smoke_train 150 "$BIN/papermill" nbs/train.ipynb "$OUT/smoke_train.ipynb" -p smoke True -p device "$DEVICE" \
     -p out_dir "$OUT/smoke_run" -p data_path "$OUT/data/synthetic"
part step_time_compile 240 "$PY" benchmarks/step_time.py --device "$DEVICE" --height 192 --width 640 --batch-size 4 \
     --steps 6 --round-steps 6 --warmup 4 --presets baseline full baseline:compile=inductor full:compile=inductor \
     --out "$OUT/step_time_compile.json" $STEP_ARGS
if [ "$(nvidia-smi -L 2>/dev/null | wc -l)" -ge 2 ]; then
  part ddp_smoke_train 240 "$BIN/depthpose-train" -p smoke True -p device "$DEVICE" -p nproc 2 \
       -p out_dir "$OUT/ddp_smoke_run" -p data_path "$OUT/data/synthetic"
fi
SET=""          # the command as run, for the summary's header
[ -n "${WHEELS:-}" ] && SET+="WHEELS=$WHEELS "
[ "$DEVICE" != cuda ] && SET+="DEVICE=$DEVICE "
[ "$DEADLINE_S" -gt 0 ] && SET+="DEADLINE_S=$DEADLINE_S "
[ -n "$STEP_ARGS" ] && SET+="STEP_ARGS='$STEP_ARGS' "
"$PY" benchmarks/gpu_check_summary.py "$OUT" --command "${SET}bash benchmarks/gpu_check.sh $OUT" ${GIT_COMMIT:+--commit "$GIT_COMMIT"}
