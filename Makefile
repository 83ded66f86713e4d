# Everything installs itself into a local .venv on first use (torch==2.13.0 first: the CPU build).
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-stamp

.PHONY: demo test test-slow lint bench reproduce clean

$(STAMP): pyproject.toml
	python3 -m venv $(VENV)
	$(PY) -m pip install -q torch==2.13.0
	$(PY) -m pip install -q -e ".[dev]"
	touch $(STAMP)

demo: $(STAMP)  ## short evaluation of the shipped policy, prints SR-CR-TR, writes outputs/demo.gif
	$(VENV)/bin/trl-nav demo

test: $(STAMP)  ## lint + type check + the default (non-slow) test suite
	$(VENV)/bin/ruff check trl_nav tests scripts
	$(VENV)/bin/mypy
	$(PY) -m pytest -q -rs

test-slow: $(STAMP)
	$(PY) -m pytest -q -m slow

bench: $(STAMP)
	$(PY) scripts/bench_env.py --threads 1

reproduce: $(STAMP)  ## every experiment of the paper (both trackers), then REPRODUCTION.md (hours on 2 cores)
	for r in table1 table2 table3 noise speed; do $(VENV)/bin/trl-nav eval recipes/eval_$$r.yaml --workers 2 || exit 1; done
	for r in table1_dwa table1_path table2_dwa table3_dwa table2_crowd table2_path table3_crowd table3_path encounters driving robot_awareness; do \
		$(VENV)/bin/trl-nav eval recipes/eval_$$r.yaml --workers 2 --out outputs/eval/$$r || exit 1; done
	$(PY) scripts/reproduction_report.py --collect outputs/eval

clean:
	rm -rf $(VENV) outputs .pytest_cache
