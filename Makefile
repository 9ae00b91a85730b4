VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: demo test lint clean

# The environment: system packages (software OpenGL for the video, Chromium for the report test), then
# torch's CPU wheel first (an open range would pull a multi-GB CUDA build), then the project.
$(STAMP): pyproject.toml scripts/install_sysdeps.sh
	bash scripts/install_sysdeps.sh
	test -x $(PY) || python3.11 -m venv $(VENV) || python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet torch==2.13.0
	$(PY) -m pip install --quiet -e ".[dev,detect,cluster]"
	touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/mocon demo -o out/demo

lint: $(STAMP)
	$(VENV)/bin/ruff check src tests bench scripts experiments

test: lint
	bash scripts/install_sysdeps.sh opencv-doc
	$(VENV)/bin/pytest

clean:
	rm -rf $(VENV) out
