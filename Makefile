# pt_control: the two commands of README.md, and friends.
#   make demo [EXAMPLE=1|1-guas|1-song|2|2-noise|3|3-tp3|3-tp4|4|5]   closed-loop demo (3 nodes, bag, plot)
#   make demo EXAMPLE=arm                                          the MuJoCo arm, every joint (docs/robots.md)
#   make test                                                      full test suite
#   make bench        every benchmark, one table (docs/BENCHMARKS.md); make soak: 10-minute memory soak
#   make golden       regenerate the golden bags in tests/data (only for an intended behaviour change)
#   make docker-test  build docker/Dockerfile with podman, the demo run inside (docs/container.md)
SHELL := /bin/bash
VENV ?= $(CURDIR)/.venv
EXAMPLE ?= 1
RUN := tools/with_env.sh $(VENV)
STAMP := $(VENV)/.pt_control_installed
SOURCES := $(shell find src -name '*.py' -o -name '*.xml' -o -name '*.yaml' -o -name '*.cfg' | sort)

.PHONY: setup build demo test test-core bench soak golden docker-test clean

setup: $(STAMP)

$(STAMP): requirements.txt requirements-python.txt tools/bootstrap.sh
	tools/bootstrap.sh $(VENV)

ros2_ws/install/.built: $(STAMP) $(SOURCES)
	cd ros2_ws && ../$(RUN) colcon build --event-handlers console_direct- > colcon_build.log || { cat colcon_build.log; exit 1; }
	touch $@

build: ros2_ws/install/.built

demo: build
	$(RUN) python -m pt_bringup.demo --example $(EXAMPLE)

# the packages' tests (src/*/test: computation, no timing) two at a time, one file per worker;
# the node-process tests (tests/: timeouts, real time) one at a time
test: build
	$(RUN) python -m pytest -n 2 --dist loadfile src
	$(RUN) python -m pytest tests

test-core: build
	$(RUN) python -m pytest src/pt_core/test

bench: build
	$(RUN) python benchmarks/run.py

soak: build
	$(RUN) python benchmarks/bench_soak.py --minutes 10

golden: build
	$(RUN) python tools/make_golden_bags.py

docker-test:
	tools/docker_test.sh

clean:
	rm -rf ros2_ws/build ros2_ws/install ros2_ws/log
