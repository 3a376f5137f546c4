# `make run` and `make test` each create or update .venv first.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: run results test bench clean-data

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	# The CPU build of torch first (a plain `torch` requirement would pull a CUDA build).
	$(PY) -m pip install -q torch==2.13.0
	$(PY) -m pip install -q -e ".[dev]"
	touch $(STAMP)

# Table 2 at the default scale as committed in results/elastic_beam/table2.md (all four
# models, three seeds, two jobs at a time on one thread each; data generated on demand), then
# the report, which says where it wrote.
run: $(STAMP)
	$(PY) -m src.run sweeps=seeds experiment=table2 launcher=joblib
	$(PY) -m src.report

# Everything in results/ at the default scale: Tables 2, 3, 5 and 6 and the studies (three
# seeds each), the stability and error-against-run-time reports, then the tables, figures
# and index (about 6 hours on 2 cores).
results: $(STAMP)
	for e in table2 table3 table5 table6; do $(PY) -m src.run sweeps=seeds experiment=$$e launcher=joblib || exit 1; done
	for s in window_length message_passing global_attributes sine_generalization training_budget; do \
		$(PY) -m src.run sweeps=$$s launcher=joblib || exit 1; done
	for d in elastic_beam elastoplastic_beam plate cloth; do \
		$(PY) -m src.stability data=$$d && $(PY) -m src.cost data=$$d || exit 1; done
	$(PY) -m src.report

# The import contracts (pyproject.toml, [tool.importlinter]), then the tests: one worker per
# core (pytest-xdist); a test file stays on one worker, so the fixtures a file shares are built once.
test: $(STAMP)
	$(VENV)/bin/lint-imports
	$(PY) -m pytest -q -n auto --dist loadfile

bench: $(STAMP)
	$(PY) -m src.bench generate data=elastic_beam scale=paper
	$(PY) -m src.bench train model=piers data=elastic_beam scale=default
	for scene in elastic_beam plate cloth; do $(PY) -m src.bench peers data=$$scene || exit 1; done

clean-data:
	rm -rf data
