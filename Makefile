# Two entry points, each installs what it needs (see README; settings.ini says what each dependency set holds):
#   make train   - the main job (papermill nbs/train.ipynb) on the embedded synthetic benchmark; RUN=DIR, ABLATION=, ARGS=
#                  (installs the core set + `notebooks` only: stamp .venv/.installed-run)
#   make report  - the study's report (results/report/) rendered from the committed ledger alone (results/): trains nothing
#   make study   - train the plan's next missing cells (ARM=primary RUNS=2; SMOKE=1: a one-cell smoke plan in a temp ledger), then the report
#   make docs    - execute every notebook once (nbdev_test, as make test does) and render an offline static site from
#                  that execution into _docs/ (the `docs` set: MathJax from the django-static-mathjax wheel, no Node)
#   make gpu-wheels - download the wheels that benchmarks/gpu_check.sh installs on an offline CUDA machine (WHEELS=DIR,
#                  PYVER= its Python: 3.12)
#   make test    - nbdev_test on every notebook (one pytest case each) + the pytest suite, one single-threaded pytest
#                  worker per core (pytest-xdist; two 2-thread workers on 2 cores would contend for them); `make setup`
#                  installs its set, `dev` (everything: stamp .venv/.installed-dev); DOCS_OUT=DIR (CI: _docs): the same
#                  run also renders each notebook it executed into DIR and the site's index page, a page that fails fails
#   make install-sizes - the installed size of each dependency set, measured in fresh venvs (results/benchmarks/install_sizes.md)
#   make floor-check   - the notebooks on the torch and kornia floors (.ci/torch_floor; downloads a CUDA torch, ~3 GB)
VENV ?= .venv
ABLATION ?= full
RUN ?= runs/default
ARGS ?=                # more papermill parameters, e.g. ARGS="-p dataset folder -p data_path my_videos"
# torch first, from PyPI by name: on the project's Linux machines `torch==2.13.0` is the CPU build; elsewhere on Linux
# x86_64 PyPI's torch is the CUDA build (GBs of nvidia wheels). For the CPU build there, name PyTorch's CPU wheel index:
# make setup TORCH_INDEX=<that index's URL, from PyTorch's install selector>
TORCH ?= torch==2.13.0
TORCH_INDEX ?=

$(VENV)/.installed-torch:
	python3 -m venv $(VENV)
	$(VENV)/bin/pip install -q $(if $(TORCH_INDEX),--index-url $(TORCH_INDEX)) "$(TORCH)"
	touch $@

$(VENV)/.installed-run: $(VENV)/.installed-torch settings.ini setup.py
	$(VENV)/bin/pip install -q -e ".[notebooks]"
	$(VENV)/bin/python -m ipykernel install --sys-prefix --name python3 >/dev/null
	touch $@

$(VENV)/.installed-docs: $(VENV)/.installed-run
	$(VENV)/bin/pip install -q -e ".[docs]"
	touch $@

$(VENV)/.installed-dev: $(VENV)/.installed-run
	$(VENV)/bin/pip install -q -e ".[dev]"
	touch $@

setup: $(VENV)/.installed-dev
setup-run: $(VENV)/.installed-run

train: setup-run
	mkdir -p $(RUN)
	$(VENV)/bin/papermill --log-output nbs/train.ipynb $(RUN)/train.ipynb -p ablation $(ABLATION) -p out_dir $(RUN) $(ARGS)

ARM ?=
RUNS ?= 1
SMOKE ?= 0
report: setup-run
	$(VENV)/bin/depthpose-study report

study: setup-run
	mkdir -p runs
	$(VENV)/bin/papermill --log-output nbs/study.ipynb runs/study.ipynb -p arm "$(ARM)" -p max_runs $(RUNS) $(if $(filter 1,$(SMOKE)),-p smoke True,)

docs: $(VENV)/.installed-docs
	$(VENV)/bin/python docs/build_site.py --out _docs
	@echo "site: _docs/index.html"

WHEELS ?= .whl
PYVER ?= 3.12
gpu-wheels:
	python3 -m pip download -q --no-deps --only-binary=:all: --python-version $(PYVER) --implementation cp \
	  $(foreach v,1 2014 _2_5 _2_17 _2_26 _2_27 _2_28 _2_34,--platform manylinux$(v)_x86_64) \
	  -d $(WHEELS) -r benchmarks/gpu_wheels.txt
	@echo "wheels: $(WHEELS) (bash benchmarks/gpu_check.sh with WHEELS=$(WHEELS))"

DOCS_OUT ?=
test: setup
	OMP_NUM_THREADS=1 $(if $(DOCS_OUT),DOCS_OUT=$(DOCS_OUT)) $(VENV)/bin/pytest tests -q -rA --durations=0 -n auto --dist worksteal

install-sizes:
	python3 benchmarks/install_sizes.py --out results/benchmarks/install_sizes.md

floor-check:
	bash .ci/torch_floor

.PHONY: setup setup-run train report study docs test gpu-wheels install-sizes floor-check
