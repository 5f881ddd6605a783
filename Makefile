# Two entry points for a fresh clone: `make demo` and `make test`.
# Both build .venv from this repository's own files first.
SHELL := /bin/bash
.SHELLFLAGS := -o pipefail -c
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
DEMO_OUT ?= demo_out

.PHONY: venv demo test bench clean

venv: $(STAMP)

$(STAMP): requirements.txt setup.py
	@test -x $(BIN)/python || $(PY) -m venv $(VENV)
	@echo "installing dependencies into $(VENV) (first run takes about a minute)"
	@# grep only hides pip's notes about absent local indexes; `|| true` keeps grep's
	@# "nothing left to print" from failing the step, while pipefail keeps pip's own failure.
	@$(BIN)/pip install -q --disable-pip-version-check --upgrade pip 2>&1 | { grep -v 'is ignored' || true; }
	@$(BIN)/pip install -q --disable-pip-version-check -r requirements.txt 2>&1 | { grep -v 'is ignored' || true; }
	@$(BIN)/pip install -q --disable-pip-version-check --no-deps -e . 2>&1 | { grep -v 'is ignored|BuildBackendWarning|Editable|warnings.warn|careful with folders|name as your package|take precedence|\*\*\*\*|!!|wheel_obj|^ *$$' -E || true; }
	@touch $(STAMP)

demo: venv
	$(BIN)/hot demo --out $(DEMO_OUT)

test: venv
	$(BIN)/python -m pytest -q tests

clean:
	rm -rf $(VENV) build install log $(DEMO_OUT)
