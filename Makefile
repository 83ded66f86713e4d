# Everything installs itself into a local .venv on first use (torch==2.13.0 first: the CPU build).
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-stamp

.PHONY: demo test test-slow lint bench reproduce reproduce-all clean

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

# The paper's experiments (its Tables 1-4, the noise study and the speed sweep, both trackers), and the columns
# this project adds beyond the paper (NS-DWA, the crowd-trained and path-following policies, the driving table,
# robot awareness). Both write outputs/eval/<name>, and the report copies them into experiments/ first.
PAPER_EVALS := table1 table2 table3 noise speed encounters
EXTRA_EVALS := table1_dwa table1_path table1_scan table2_dwa table3_dwa table2_crowd table2_path table2_scan table3_crowd table3_path \
	table2_monitor table3_monitor driving robot_awareness table1_precision noise_precision real_crowds

reproduce: $(STAMP)  ## the paper's experiments (both trackers), then REPRODUCTION.md (25.3 min on 2 cores from cold caches, 12-25)
	for r in $(PAPER_EVALS); do $(VENV)/bin/trl-nav eval recipes/eval_$$r.yaml --workers 2 || exit 1; done
	$(PY) scripts/reproduction_report.py --collect outputs/eval

reproduce-all: $(STAMP)  ## the paper's experiments and every column beyond them, then REPRODUCTION.md (hours)
	for r in $(PAPER_EVALS) $(EXTRA_EVALS); do $(VENV)/bin/trl-nav eval recipes/eval_$$r.yaml --workers 2 || exit 1; done
	$(PY) scripts/reproduction_report.py --collect outputs/eval

clean:
	rm -rf $(VENV) outputs .pytest_cache
