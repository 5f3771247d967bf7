# Two set-up commands work on a fresh machine: `make hil` and `make test`.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: hil test bench golden clean sysdeps

# System packages: iproute2 (ip, for the private network namespace of the
# udp_multicast bus), util-linux (unshare), a C compiler for the C reference.
sysdeps:
	@command -v ip >/dev/null 2>&1 && command -v unshare >/dev/null 2>&1 && command -v cc >/dev/null 2>&1 || \
	  { apt-get update && apt-get install -y --no-install-recommends iproute2 util-linux gcc libc6-dev; }

$(STAMP): pyproject.toml | sysdeps
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

hil: $(STAMP)
	$(VENV)/bin/hil-bench run configs/scenarios/default.toml --out runs/default --force

test: $(STAMP)
	$(PY) -m pytest -n 2 -q

bench: $(STAMP)
	@for f in benchmarks/bench_*.py; do echo "== $$f"; $(PY) $$f || exit 1; done

golden: $(STAMP)
	$(PY) -m tests.golden.generate

clean:
	rm -rf $(VENV) runs build *.egg-info
