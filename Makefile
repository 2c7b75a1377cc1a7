# nao-foql: two commands, `make run` and `make test`; both set up what is missing first.
# Set-up is driven by stamp files in .venv/, so a second `make setup` only checks
# time stamps and takes seconds.

PYTHON ?= python3
VENV := .venv
VPY := $(VENV)/bin/python
MSGS := ros2_ws/src/nao_foql_msgs
MSGS_BUILD := build/nao_foql_msgs
PY_PACKAGES := nao_foql_sim nao_fastslam nao_foql_planner nao_fpi_controller nao_safety
PY_PACKAGE_FILES := $(foreach p,$(PY_PACKAGES),ros2_ws/src/$(p)/setup.py ros2_ws/src/$(p)/setup.cfg ros2_ws/src/$(p)/package.xml)
MSGS_FILES := $(MSGS)/CMakeLists.txt $(MSGS)/package.xml $(wildcard $(MSGS)/msg/*.msg $(MSGS)/srv/*.srv)

.PHONY: setup run test test-fast bench clean

setup: $(VENV)/.stamp-packages

$(VENV)/.stamp-venv: tools/check_system.sh
	@tools/check_system.sh $(PYTHON)
	@test -x $(VPY) || $(PYTHON) -m venv $(VENV)
	@touch $@

$(VENV)/.stamp-requirements: requirements.txt $(VENV)/.stamp-venv
	@echo "nao-foql setup: installing pinned requirements into $(VENV) ..."
	@$(VPY) -m pip install --quiet --disable-pip-version-check -r requirements.txt
	@touch $@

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
	$(VPY) -m pytest tests

test-fast: setup
	$(VPY) -m pytest tests -m "not slow"

bench: setup
	$(VPY) scripts/bench.py --json bench.json

clean:
	rm -rf $(VENV) build runs bench.json
