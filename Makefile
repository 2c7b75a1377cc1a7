# nao-foql: two commands, `make run` and `make test`; both set up what is missing first.
# Set-up is driven by stamp files in .venv/, so a second `make setup` only checks
# time stamps and takes seconds.

PYTHON ?= python3
VENV := .venv
VPY := $(VENV)/bin/python
MSGS := ros2_ws/src/nao_foql_msgs
MSGS_BUILD := build/nao_foql_msgs
PY_PACKAGES := nao_foql_sim nao_fastslam nao_foql_planner nao_fpi_controller nao_safety nao_live_view
PY_PACKAGE_FILES := $(foreach p,$(PY_PACKAGES),ros2_ws/src/$(p)/setup.py ros2_ws/src/$(p)/setup.cfg ros2_ws/src/$(p)/package.xml)
MSGS_FILES := $(MSGS)/CMakeLists.txt $(MSGS)/package.xml $(wildcard $(MSGS)/msg/*.msg $(MSGS)/srv/*.srv)

.PHONY: setup run test test-missions test-fast bench clean

setup: $(VENV)/.stamp-packages

$(VENV)/.stamp-venv: tools/check_system.sh
	@tools/check_system.sh $(PYTHON)
	@test -x $(VPY) || $(PYTHON) -m venv $(VENV)
	@touch $@

# requirements.txt pins every package with the sha256 of its files (made by `make pins`);
# pip installs it in hash-checking mode and refuses any file whose hash differs.
$(VENV)/.stamp-requirements: requirements.txt $(VENV)/.stamp-venv
	@echo "nao-foql setup: installing pinned requirements (hash-checked) into $(VENV) ..."
	@mkdir -p build
	@$(VPY) -m pip install --quiet --disable-pip-version-check --require-hashes -r requirements.txt \
	  > build/pip-requirements.log 2>&1 || { cat build/pip-requirements.log; \
	  if grep -q 'DO NOT MATCH THE HASHES' build/pip-requirements.log; then \
	    echo "nao-foql setup: a downloaded file does not match its pinned hash in requirements.txt: the registry changed a release, or the download was tampered with; nothing was installed; see README 'Pinned requirements'"; \
	  elif grep -qE 'Hashes are required|must have their versions pinned' build/pip-requirements.log; then \
	    echo "nao-foql setup: requirements.txt lacks a pin or a hash (hand-edited?): edit requirements.in and run 'make pins'; see README 'Pinned requirements'"; \
	  else echo "nao-foql setup: installing requirements.txt failed (pip's messages above, also in build/pip-requirements.log)"; fi; exit 1; }
	@touch $@

# Regenerates requirements.txt from requirements.in: uv (pinned, with its hash) in a
# throwaway venv resolves for CPython >= $(PINS_PYTHON) on any platform and writes every
# file's hash. Existing pins are kept unless requirements.in changes them, so a re-run
# with nothing changed writes the same file. Upgrade a transitive package with
# `make pins PINS_ARGS='--upgrade-package NAME'`.
PINS_PYTHON := 3.11
PINS_UV := uv==0.13.15 --hash=sha256:58264a947daa2a6da71cd7d63542c0cb3369e70aec905fa13d936d7c67c93b28
PINS_ARGS ?=
.PHONY: pins
pins:
	@echo "nao-foql pins: resolving requirements.in into requirements.txt (uv, in a throwaway venv) ..."
	@t=$$(mktemp -d) && trap 'rm -rf "$$t"' EXIT && \
	  $(PYTHON) -m venv "$$t/venv" && echo '$(PINS_UV)' > "$$t/uv.txt" && \
	  "$$t/venv/bin/python" -m pip install -qq --disable-pip-version-check --require-hashes -r "$$t/uv.txt" && \
	  { [ ! -f requirements.txt ] || cp requirements.txt "$$t/requirements.txt"; } && \
	  UV_CACHE_DIR="$$t/cache" "$$t/venv/bin/uv" pip compile --quiet --no-config --universal \
	    --python-version $(PINS_PYTHON) --generate-hashes --index-url https://pypi.org/simple \
	    --custom-compile-command 'make pins' $(PINS_ARGS) requirements.in -o "$$t/requirements.txt" && \
	  { sed -n 1,2p "$$t/requirements.txt"; \
	    echo "# Do not edit: edit requirements.in and run 'make pins' (README 'Pinned requirements')."; \
	    sed 1,2d "$$t/requirements.txt"; } > requirements.txt
	@echo "nao-foql pins: requirements.txt written; 'git diff requirements.txt' shows what changed"

# nao_foql_msgs: plain CMake build with the wheels, installed into the venv prefix
# so it imports with no environment variables set (see ../shared/PLATFORM.md).
$(VENV)/.stamp-msgs: $(MSGS_FILES) $(VENV)/.stamp-requirements
	@echo "nao-foql setup: building nao_foql_msgs ..."
	@rm -rf $(MSGS_BUILD) && mkdir -p build
	@AMENT_PREFIX_PATH=$(abspath $(VENV)) CMAKE_PREFIX_PATH=$(abspath $(VENV)) \
	  cmake -S $(MSGS) -B $(MSGS_BUILD) -DCMAKE_INSTALL_PREFIX=$(abspath $(VENV)) \
	  -DPython3_EXECUTABLE=$(abspath $(VPY)) -DBUILD_TESTING=OFF > $(MSGS_BUILD).log 2>&1 \
	  || (tail -30 $(MSGS_BUILD).log; echo "nao-foql setup: cmake configure of nao_foql_msgs failed, full log in $(MSGS_BUILD).log"; exit 1)
	@cmake --build $(MSGS_BUILD) -j2 >> $(MSGS_BUILD).log 2>&1 \
	  || (tail -30 $(MSGS_BUILD).log; echo "nao-foql setup: build of nao_foql_msgs failed, full log in $(MSGS_BUILD).log"; exit 1)
	@cmake --install $(MSGS_BUILD) >> $(MSGS_BUILD).log 2>&1
	@touch $@

# The four ament_python packages, editable, so tests and scripts run the source tree.
$(VENV)/.stamp-packages: $(PY_PACKAGE_FILES) $(VENV)/.stamp-msgs
	@echo "nao-foql setup: installing the Python packages (editable) ..."
	@PYTHONWARNINGS=ignore $(VPY) -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation \
	  $(foreach p,$(PY_PACKAGES),-e ros2_ws/src/$(p))
	@touch $@

run: setup
	$(VPY) scripts/bringup.py --scenario paper_two_obstacles --until-goal --timeout 300

test: setup
	$(VPY) -m pytest tests -m "not missions"

test-missions: setup
	$(VPY) -m pytest tests -m missions

test-fast: setup
	$(VPY) -m pytest tests -m "not slow"

bench: setup
	$(VPY) scripts/bench.py --json bench.json

clean:
	rm -rf $(VENV) build runs bench.json
