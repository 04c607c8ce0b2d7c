# The two commands of the README:
#   make repro   create .venv if needed, install, and run the whole pipeline (dvc repro, independent
#                stages side by side: python -m ddtp.repro; a plain `dvc repro` gives the same results)
#   make test    install if needed, check the code with ruff and run the test suite (what CI runs, via .ci/run)
PYTHON ?= python3.11
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
CODE   := src stages tests scripts
export MLFLOW_DISABLE_TELEMETRY := true

.PHONY: install system-deps quickstart lint repro test timing timing-smoke bench-stage2 ui server server-stop screenshots clean-multirun

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[test]'
	touch $(STAMP)

install: $(STAMP)

repro: install
	PATH="$(CURDIR)/$(BIN):$$PATH" python -m ddtp.repro
	$(BIN)/python -m ddtp.tracking flush   # the stages' MLflow runs, written by a detached process

# the two models a user's part needs (README "Optimise your own part"): pulled from the DVC remote when it
# holds them (seconds), else made by the stages before them (the retraining cycle, about 13 min here)
MODELS := models/linear/lti.json models/ann/nl2_gen3
quickstart: install
	$(BIN)/dvc pull -q $(MODELS) || PATH="$(CURDIR)/$(BIN):$$PATH" $(BIN)/dvc repro sysid train_opt@gen3
	@echo "ready: .venv/bin/python stages/optimise_contour.py contour.path=part.csv"

lint: install   # ruff (pyproject.toml [tool.ruff]): the lint rules and the formatting, checked, never rewritten
	$(BIN)/ruff check $(CODE)
	$(BIN)/ruff format --check $(CODE)

system-deps:   # chromium and postgresql for the browser and tracking-server tests: installed as root where missing, else those tests skip
	@bash scripts/system_deps.sh

test: install lint system-deps
	PATH="$(CURDIR)/$(BIN):$$PATH" MLFLOW_SUPPRESS_PRINTING_URL_TO_STDOUT=true python -m pytest -q -n auto --dist loadfile   # one worker per core, a test file per worker (the smoke DAG on one, the rest beside it)

timing: install   # the whole DAG from clean, stage by stage -> reports/metrics/pipeline_timing.json, benchmarks.md
	PATH="$(CURDIR)/$(BIN):$$PATH" python scripts/time_pipeline.py
	$(BIN)/python -m ddtp.tracking flush

timing-smoke: install   # the smoke DAG (what the tests run) from cold in a fresh clone of the last commit -> pipeline_timing_smoke.json, benchmarks.md
	PATH="$(CURDIR)/$(BIN):$$PATH" python scripts/time_pipeline.py --profile smoke

bench-stage2: install   # stage 2 against IPOPT, long: three shapes, both axes, 10 min of CPU per IPOPT solve (~1 h on 2 cores)
	$(BIN)/python stages/bench_stage2.py benchmarks.ipopt_max_cpu_s=600 benchmarks.stage2.shapes=[letter_r,letter_h,airfoil] \
	  benchmarks.stage2.report=benchmarks_stage2_long
	PATH="$(CURDIR)/$(BIN):$$PATH" $(BIN)/dvc repro report   # the results page reads every metrics file
	$(BIN)/python -m ddtp.tracking flush

ui: install   # one experiment per chapter; open one with ?workflowType=machine_learning (its runs table)
	@echo "experiments: http://127.0.0.1:5000/#/experiments?workflowType=machine_learning (MLflow 3.18 opens the GenAI overview without ?workflowType)"
	$(BIN)/mlflow ui --backend-store-uri sqlite:///mlflow.db --port 5000

server: install   # the team's tracking server: mlflow server + PostgreSQL, state in .mlflow-server/ (ddtp.tracking_server)
	$(BIN)/python -m ddtp.tracking_server start

server-stop: install
	$(BIN)/python -m ddtp.tracking_server stop

screenshots: install   # reports/screenshots/: the results page, the MLflow runs table and model registry (headless chromium)
	$(BIN)/python scripts/screenshots.py

clean-multirun:
	rm -rf multirun
