# trajectory_tracking: the two commands of the README.
#   make run    set up (as root on a fresh Debian 12) and run the main job on the simulated robot
#   make test   set up and run every test (lint, type check, Python 3.8 check, unit, rostest)
# `make setup` does the set-up alone; every step is idempotent and skipped when done.

SHELL := /bin/bash
ROOT := $(abspath $(dir $(lastword $(MAKEFILE_LIST))))
WS := $(ROOT)/.ws
VENV := $(ROOT)/.venv
PY := $(VENV)/bin/python
OUT ?= $(ROOT)/out
ROSENV := $(ROOT)/rosenv

# g++: catkin's CMake project() enables C and C++ (a fresh Debian 12 has no compiler).
# python3-numpy: catkin runs cfg/Executor.cfg under /usr/bin/python3, and its declarations import the core.
# iproute2: `ip netns` of the multi-host test (test/multihost/run_multihost.sh).
APT_PACKAGES := python3-rospy python3-roslaunch python3-rosbag python3-rostest librostest-dev \
  catkin catkin-lint rospack-tools rosbash python3-rostopic python3-geometry-msgs python3-nav-msgs \
  python3-std-msgs python3-std-srvs python3-visualization-msgs python3-tf2-ros ros-geometry-msgs \
  ros-nav-msgs ros-std-msgs ros-std-srvs ros-visualization-msgs python3-dynamic-reconfigure \
  python3-rosservice python3-rosnode python3-roswtf python3-rosmsg python3-rosparam \
  python3-diagnostic-updater python3-diagnostic-msgs ros-diagnostic-msgs python3-tf2-msgs ros-tf2-msgs tf2-tools \
  libdynamic-reconfigure-config-init-mutex-dev ros-message-generation ros-message-runtime python3-genpy python3-genmsg \
  python3-numpy python3-venv python3-pip xvfb xdotool g++ make iproute2

.PHONY: setup apt venv links workspace run test lint typecheck compat unit rostest bench experiments clean \
  check-installs fresh-check install-space print-apt-packages mutants

setup: apt venv workspace

apt:
	@if dpkg -s $(APT_PACKAGES) >/dev/null 2>&1; then echo "setup: Debian packages present"; \
	elif command -v apt-get >/dev/null && [ "$$(id -u)" = 0 ]; then \
	  echo "setup: installing Debian packages"; apt-get update -qq && \
	  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $(APT_PACKAGES) >/dev/null; \
	else echo "setup: missing Debian packages and not root on Debian; see docs/INSTALL.md (Ubuntu + Noetic route)"; \
	  dpkg -s $(APT_PACKAGES) 2>&1 | grep -i 'not installed' || true; exit 1; fi

$(VENV)/.stamp: requirements.txt requirements-dev.txt
	@echo "setup: venv $(VENV) (system site packages, /usr/bin/python3)"
	@test -x $(PY) || /usr/bin/python3 -m venv --system-site-packages $(VENV)
	@$(PY) -m pip install -q --disable-pip-version-check -r requirements-dev.txt
	@touch $@

venv: apt $(VENV)/.stamp

$(WS)/.stamp: CMakeLists.txt package.xml setup.py $(wildcard $(ROOT)/msg/*.msg) $(wildcard $(ROOT)/cfg/*.cfg) $(VENV)/.stamp
	@echo "setup: catkin workspace $(WS)"
	@$(MAKE) --no-print-directory links
	@cd $(WS) && . /opt/ros/noetic/setup.bash 2>/dev/null; \
	  catkin_make -DPYTHON_EXECUTABLE=/usr/bin/python3 -DCATKIN_ENABLE_TESTING=ON > $(WS)/build.log 2>&1 \
	  || { tail -40 $(WS)/build.log; exit 1; }
	@touch $@

workspace: venv links $(WS)/.stamp

# The package in the workspace is a folder of links to the repository's top-level entries
# (not a link to the repository itself, which holds .ws: rosrun's search would loop into it).
PKG_LINK := $(WS)/src/trajectory_tracking
links:
	@if [ -L $(PKG_LINK) ]; then rm -f $(PKG_LINK); fi
	@mkdir -p $(PKG_LINK)
	@for f in $(ROOT)/*; do ln -sfn "$$f" "$(PKG_LINK)/$$(basename "$$f")"; done
	@for l in $(PKG_LINK)/*; do [ -e "$$l" ] || rm -f "$$l"; done

run: setup
	@$(ROSENV) bash $(ROOT)/tools/run_main.sh "$(OUT)"

experiments: setup
	@d="$${TT_THESIS_DATA:-$(abspath $(ROOT)/..)/shared/thesis-data}"; if [ -d "$$d" ]; then \
	  $(ROSENV) rosrun trajectory_tracking experiments all --out "$(OUT)/experiments" --thesis-data "$$d"; \
	else echo "experiments: no thesis data in $$d (set TT_THESIS_DATA): the shipped trajectories, experiment 2 skipped"; \
	  $(ROSENV) rosrun trajectory_tracking experiments all --out "$(OUT)/experiments"; fi

lint: venv
	@echo "== lint (ruff)"; $(VENV)/bin/ruff check src scripts test bench tools

typecheck: venv
	@echo "== type check (mypy, core)"; $(VENV)/bin/mypy

compat: venv
	@echo "== Python 3.8 compatibility (vermin)"; \
	  $(VENV)/bin/vermin -q --no-tips --eval-annotations --violations -t=3.8- src scripts bench tools test \
	  && echo "vermin: all code runs on Python 3.8"

unit: setup
	@echo "== unit and property tests (pytest)"; $(ROSENV) $(PY) -m pytest -q test/unit

rostest: setup
	@echo "== ROS graph tests (rostest)"; $(ROSENV) bash $(ROOT)/tools/run_rostests.sh

test: setup
	@$(ROSENV) bash $(ROOT)/tools/run_all_tests.sh

# Hand-made mutants of the core's equations, guards and clamps against the unit tests, on a
# temporary copy of src/ (docs/TESTING.md); not part of `make test` (tens of minutes).
mutants: setup
	@$(ROSENV) $(PY) $(ROOT)/tools/mutants.py

bench: setup
	@$(ROSENV) bash -c 'for b in $(ROOT)/bench/bench_*.py; do echo "== $$b"; $(PY) $$b || exit 1; done'

# Every program and Python package that a test, tool, bench or documented command calls comes
# from APT_PACKAGES' dependency closure, the venv or the workspace (also a step of `make test`).
check-installs: setup
	@$(ROSENV) $(PY) $(ROOT)/tools/check_installs.py

# The catkin install space (catkin_make install) in a scratch workspace; its scripts, launch and
# config files must resolve (also a step of `make test`).
install-space: setup
	@$(ROSENV) bash $(ROOT)/tools/check_install_space.sh

# The strong proof, on demand (root, ~20-40 min): a fresh Debian 12 root (mmdebstrap), a fresh
# git clone of this repository's HEAD inside, `make test` there. Not part of `make test`.
fresh-check:
	@bash $(ROOT)/tools/fresh_root_check.sh

print-apt-packages:
	@echo $(APT_PACKAGES)

clean:
	rm -rf $(WS) $(OUT)
