# snaptune — `make demo`, `make test`, `make setup`, `make bench`.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: setup demo test bench bench-kernel bench-phantom ccx clean

setup: $(STAMP)

# torch==2.13.0 goes in first (the CPU wheel); everything else is pinned in requirements.txt.
$(STAMP): requirements.txt constraints.txt pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet torch==2.13.0
	$(BIN)/pip install --quiet -r requirements.txt -c constraints.txt
	$(BIN)/pip install --quiet --no-deps -e .
	touch $(STAMP)

# CalculiX for the solver round-trip tests: installed from Debian when missing and root.
ccx:
	@if ! command -v ccx >/dev/null 2>&1; then \
	  if [ "$$(id -u)" = "0" ]; then \
	    echo "installing CalculiX (calculix-ccx)"; \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq calculix-ccx >/dev/null; \
	  else echo "warning: ccx missing and not root; install calculix-ccx for the solver tests" >&2; fi; \
	fi

test: setup ccx
	$(BIN)/python -m pytest -n 2 -q

demo: setup ccx
	rm -rf demo-out
	$(BIN)/snaptune template --out demo-out/template.vtu
	$(BIN)/snaptune quality demo-out/template.vtu
	$(BIN)/snaptune quality demo-out/template.vtu --json > demo-out/quality.json
	$(BIN)/snaptune export demo-out/template.vtu --format inp --out demo-out/template.inp
	$(BIN)/snaptune export demo-out/template.vtu --format stl --out demo-out/surfaces
	$(BIN)/snaptune export demo-out/template.vtu --format usd --out demo-out/template.usda
	$(BIN)/snaptune render demo-out/template.vtu --out demo-out/template.png --title "standard tricuspid template"
	$(BIN)/snaptune phantom --out demo-out/phantom --n 1 --seed 2026
	$(BIN)/snaptune mesh demo-out/phantom/case_0000/image.nii.gz --out demo-out/mesh
	$(BIN)/snaptune render demo-out/mesh/mesh.vtu --out demo-out/mesh/mesh.png --title "snap mesh of the demo phantom"
	@if command -v ccx >/dev/null 2>&1; then \
	  $(BIN)/snaptune simulate demo-out/template.vtu --out demo-out/calculix; \
	  $(BIN)/snaptune simulate demo-out/mesh/mesh.vtu --out demo-out/mesh/calculix; \
	else echo "ccx not installed: skipping the CalculiX valve-opening runs (make ccx)"; fi
	@echo "demo results are in demo-out/"

bench: setup ccx
	$(BIN)/python benchmarks/bench_template.py --ccx

bench-kernel: setup
	$(BIN)/python benchmarks/bench_kernel.py --iters 15

bench-phantom: setup
	$(BIN)/python benchmarks/bench_phantom.py --cases 4

clean:
	rm -rf demo-out .pytest_cache
