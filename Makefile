# Two entry points, each installs what it needs (see README):
#   make train   - the main job (papermill nbs/train.ipynb) on the embedded synthetic benchmark; RUN=DIR, ABLATION=, ARGS=
#   make report  - the study's report (results/report/) rendered from the committed ledger alone (results/): trains nothing
#   make study   - train the plan's next missing cells (ARM=primary RUNS=2; SMOKE=1: a one-cell smoke plan in a temp ledger), then the report
#   make docs    - execute every notebook and render an offline static site into _docs/ (local MathJax via npm)
#   make gpu-wheels - download the wheels that benchmarks/gpu_check.sh installs on an offline CUDA machine (WHEELS=DIR,
#                  PYVER= its Python: 3.12)
#   make test    - nbdev_test on every notebook (one pytest case each) + the pytest suite, one single-threaded pytest
#                  worker per core (pytest-xdist; two 2-thread workers on 2 cores would contend for them)
VENV ?= .venv
ABLATION ?= full
RUN ?= runs/default
ARGS ?=                # more papermill parameters, e.g. ARGS="-p dataset folder -p data_path my_videos"

$(VENV)/.installed: settings.ini setup.py
	python3 -m venv $(VENV)
	$(VENV)/bin/pip install -q torch==2.13.0
	$(VENV)/bin/pip install -q -e ".[dev,export]"
	$(VENV)/bin/python -m ipykernel install --sys-prefix --name python3 >/dev/null
	touch $@

setup: $(VENV)/.installed

train: setup
	mkdir -p $(RUN)
	$(VENV)/bin/papermill --log-output nbs/train.ipynb $(RUN)/train.ipynb -p ablation $(ABLATION) -p out_dir $(RUN) $(ARGS)

ARM ?=
RUNS ?= 1
SMOKE ?= 0
report: setup
	$(VENV)/bin/depthpose-study report

study: setup
	mkdir -p runs
	$(VENV)/bin/papermill --log-output nbs/study.ipynb runs/study.ipynb -p arm "$(ARM)" -p max_runs $(RUNS) $(if $(filter 1,$(SMOKE)),-p smoke True,)

docs: setup
	$(VENV)/bin/python docs/build_site.py --out _docs
	@echo "site: _docs/index.html"

WHEELS ?= .whl
PYVER ?= 3.12
gpu-wheels:
	python3 -m pip download -q --no-deps --only-binary=:all: --python-version $(PYVER) --implementation cp \
	  $(foreach v,1 2014 _2_5 _2_17 _2_26 _2_27 _2_28 _2_34,--platform manylinux$(v)_x86_64) \
	  -d $(WHEELS) -r benchmarks/gpu_wheels.txt
	@echo "wheels: $(WHEELS) (bash benchmarks/gpu_check.sh with WHEELS=$(WHEELS))"

test: setup
	OMP_NUM_THREADS=1 $(VENV)/bin/pytest tests -q -rA --durations=0 -n auto --dist worksteal

.PHONY: setup train report study docs test gpu-wheels
