# phri_gripper: the two commands are `make demo` (the main job) and `make test`; `make check`
# is the quick inner loop while editing.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
# Every test and tool talks to real DDS on this machine only.
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST
export RMW_IMPLEMENTATION ?= rmw_fastrtps_cpp

.PHONY: venv test check lint demo bench models mutation fuzz clean
# Test processes (pytest-xdist workers) for `make test` and `make check`: the machine's two cores.
JOBS ?= 2

venv: $(STAMP)

$(STAMP): requirements.lock setup.py setup.cfg
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip==24.3.1
	$(PY) -m pip install --quiet -r requirements.lock
	$(PY) -m pip install --quiet --no-deps --no-build-isolation -e .
	@# setup.cfg sends the executables to lib/phri_gripper for colcon / ros2 run;
	@# link them into the venv's bin too, where the README's commands find them.
	for exe in $(VENV)/lib/phri_gripper/*; do ln -sf "../lib/phri_gripper/$$(basename $$exe)" $(VENV)/bin/; done
	touch $(STAMP)

# Everything, as CI runs it: lint, the tests on JOBS workers (a file's tests stay on one, with
# its fixtures; each worker on a DDS domain of its own: test/conftest.py), then the tests
# marked `serial` (timing, load) alone.
test: lint
	$(PY) -m pytest -q -n $(JOBS) --dist loadfile -m 'not serial' test
	$(PY) -m pytest -q -m serial test

# Lint and the core tests (no ROS, no process started: test/support/selection.py), in about a minute.
check: lint
	$(PY) -m pytest -q -n $(JOBS) --dist loadfile $$($(PY) -m test.support.selection)

lint: $(STAMP)
	$(VENV)/bin/ruff check .

demo: $(STAMP)
	$(VENV)/bin/phri demo

bench: $(STAMP)
	$(PY) -m bench

# Mutation testing of the ROS-free cores (about 20 minutes; not part of `make test`):
# writes bench/results/mutation.md and ends with `mutation: K of N killed (P %)`.
mutation: $(STAMP)
	$(PY) -m bench.mutation

# The fuzz tests with fresh random examples (`make test` runs them derandomised).
fuzz: $(STAMP)
	HYPOTHESIS_PROFILE=random $(PY) -m pytest -q -k fuzz test

# The hybrid model shipped for the 4-finger gripper, trained on every real recording.
models: $(STAMP)
	$(VENV)/bin/phri train --gripper taislab_4f_compliant --method hybrid \
		--force --output models/taislab_4f_compliant_hybrid.npz bags/real/*/

clean:
	rm -rf $(VENV) build install log *.egg-info
