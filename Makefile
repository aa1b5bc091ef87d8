# Everything a fresh machine needs: `make train` (the main job) and `make test`.
# The editable install puts the checkout on sys.path, so Hydra finds hydra_plugins/ in place.
VENV ?= .venv
PY := $(VENV)/bin/python
SUDO := $(shell [ "$$(id -u)" = 0 ] || echo sudo)
export OMP_NUM_THREADS ?= 2
# The tiers run as pytest-xdist workers, one a core (each test uses one thread); a test file stays on
# one worker, so its module fixtures are built once. The ten slowest tests are listed at the end.
TEST_WORKERS ?= auto
PYTEST := $(PY) -m pytest -q -n $(TEST_WORKERS) --dist loadfile --durations=10

.PHONY: setup system-deps libero-deps metaworld-deps lerobot-interop train reproduce test test-slow test-all

setup: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml
	python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e ".[test]"
	touch $@

# What the tests need from the system: headless Chromium renders the HTML report (its browser
# test skips without it). Debian's package; installs only when missing, so reruns cost nothing.
system-deps:
	@command -v chromium >/dev/null || { $(SUDO) apt-get update -qq && $(SUDO) env DEBIAN_FRONTEND=noninteractive \
		apt-get install -y -qq --no-install-recommends chromium >/dev/null; }

# LIBERO's simulator (the .[libero] extra) and what MuJoCo needs to render on a CPU (MUJOCO_GL=osmesa):
# Debian's libosmesa6. Its slow tests skip without them.
libero-deps: setup
	@ldconfig -p | grep -q libOSMesa || { $(SUDO) apt-get update -qq && $(SUDO) env DEBIAN_FRONTEND=noninteractive \
		apt-get install -y -qq --no-install-recommends libosmesa6 >/dev/null; }
	@$(PY) -c "import libero" 2>/dev/null || $(PY) -m pip install -q -e ".[libero]"

# Meta-World (the .[metaworld] extra) and the same OSMesa library. Its tests skip without them.
metaworld-deps: setup
	@ldconfig -p | grep -q libOSMesa || { $(SUDO) apt-get update -qq && $(SUDO) env DEBIAN_FRONTEND=noninteractive \
		apt-get install -y -qq --no-install-recommends libosmesa6 >/dev/null; }
	@$(PY) -c "import metaworld" 2>/dev/null || $(PY) -m pip install -q -e ".[metaworld]"

# LeRobot's own dataset class, for the slow tier's interop test: lerobot 0.4.4 pins torch<2.11 and
# wandb<0.25, so it gets an environment of its own. Only what its datasets module imports is
# installed (tests/data/lerobot_env.txt); its robot, viewer and policy dependencies are not.
LEROBOT_VENV ?= .venv-lerobot
lerobot-interop: $(LEROBOT_VENV)/.installed

$(LEROBOT_VENV)/.installed: tests/data/lerobot_env.txt
	python3 -m venv $(LEROBOT_VENV)
	$(LEROBOT_VENV)/bin/pip install -q -r tests/data/lerobot_env.txt
	$(LEROBOT_VENV)/bin/pip install -q --no-deps lerobot==0.4.4
	touch $@

train: setup
	$(VENV)/bin/cowvla train +ablation=motion_cot

# The README's main-job row: the main job from an empty artifact root for seeds 0, 1, 2 (hours on a CPU).
reproduce: setup
	$(VENV)/bin/cowvla reproduce --seeds 0,1,2

test: setup
	$(PYTEST)

test-slow: setup system-deps libero-deps metaworld-deps lerobot-interop
	$(PYTEST) -m slow

test-all: setup system-deps libero-deps metaworld-deps lerobot-interop
	$(PYTEST) -m "slow or not slow"
