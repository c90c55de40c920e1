# make demo: set up and render the default scene.   make test: set up and run the tests.
# make contracts: check the architecture's import contracts (pyproject.toml; also part of make test).
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: demo test contracts setup llvm chromium clean

setup: $(STAMP)

# The llvm variants need libLLVM >= 17 (Debian 12's default 15 aborts drjit 1.5); install 19
# when apt is there and we are root. Without it the package falls back to scalar_rgb.
llvm:
	@if ls /usr/lib/*/libLLVM-19.so* >/dev/null 2>&1 || ls /usr/lib/*/libLLVM.so.19* >/dev/null 2>&1; then :; \
	elif command -v apt-get >/dev/null 2>&1 && [ "$$(id -u)" = 0 ]; then \
	  echo "installing libllvm19 (apt)"; \
	  (apt-get install -y -q libllvm19 >/dev/null 2>&1 || (apt-get update -q >/dev/null && apt-get install -y -q libllvm19 >/dev/null)) \
	  || echo "warning: could not install libllvm19; rendering will use scalar_rgb"; \
	else echo "note: libLLVM 19 not found and not root/apt: rendering may fall back to scalar_rgb"; fi

$(STAMP): pyproject.toml
	@$(MAKE) --no-print-directory llvm
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[test]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/plasterbench render --preview

# The report test opens the page in headless Chromium (Debian's package) when it can be had.
chromium:
	@command -v chromium >/dev/null 2>&1 || { if command -v apt-get >/dev/null 2>&1 && [ "$$(id -u)" = 0 ]; then \
	  echo "installing chromium (apt) for the report test"; \
	  (apt-get install -y -q chromium >/dev/null 2>&1 || (apt-get update -q >/dev/null && apt-get install -y -q chromium >/dev/null)) \
	  || echo "warning: could not install chromium; the report's browser test will be skipped"; \
	else echo "note: no chromium; the report's browser test will be skipped"; fi; }

test: $(STAMP) chromium
	$(BIN)/python -m pytest -q

# No cache: it would be a folder in the working tree, and the check takes well under a second.
contracts: $(STAMP)
	$(BIN)/lint-imports --no-cache

clean:
	rm -rf $(VENV) renders .pytest_cache
