# Every target creates or refreshes the local virtual environment .venv first.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
PYTEST_ARGS ?=

.PHONY: venv demo test test-slow lint type docs bench clean

$(STAMP): setup.cfg pyproject.toml constraints.txt
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	# torch first, pinned: the CPU build on this machine's disk (any other request pulls a CUDA build)
	$(PY) -m pip install --quiet -c constraints.txt torch==2.13.0
	$(PY) -m pip install --quiet -c constraints.txt -e ".[test,lint,docs,fabrication,distributed,data]"
	touch $(STAMP)

venv: $(STAMP)

demo: venv
	$(PY) -m sb3_span.zoo.demo

test: venv
	$(PY) -m pytest $(PYTEST_ARGS)

test-slow: venv
	$(PY) -m pytest -m slow $(PYTEST_ARGS)

lint: venv
	$(PY) -m ruff check .
	$(PY) -m ruff format --check .

# mypy on the installed layout: links put envs/ and zoo/ inside sb3_span/ as package_dir installs them
TYPECHECK := build/typecheck
type: venv
	rm -rf $(TYPECHECK) && mkdir -p $(TYPECHECK)/sb3_span
	for f in sb3_span/*; do ln -s ../../../$$f $(TYPECHECK)/sb3_span/; done
	ln -s ../../../envs $(TYPECHECK)/sb3_span/envs && ln -s ../../../zoo $(TYPECHECK)/sb3_span/zoo
	cd $(TYPECHECK) && ../../$(PY) -m mypy --config-file ../../pyproject.toml -p sb3_span

docs: venv
	$(PY) -m sphinx -W --keep-going -b html docs docs/_build/html

bench: venv
	$(PY) benchmarks/bench_stability.py
	$(PY) benchmarks/bench_env.py
	$(PY) benchmarks/bench_pettingzoo.py
	$(PY) benchmarks/bench_train.py

clean:
	rm -rf $(VENV) docs/_build out
