"""What the serving tests share: one smoke chain's servable artifacts (finetune, pixel_bc,
state_bc), built once, and a server on a free loopback port that the test itself runs and stops."""

from __future__ import annotations

import asyncio
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

from cowvla.config.compose import compose
from cowvla.serving import PolicyServer, ServedPolicy
from cowvla.serving.loading import load_served_policy
from cowvla.stages.pipeline import run_pipeline
from tests.conftest import SMOKE

CHAIN_OVERRIDES = [*SMOKE, "finetune.curve_every=0"]
SERVED = ("finetune", "pixel_bc", "state_bc")


@pytest.fixture(scope="session")
def chain(tmp_path_factory) -> dict[str, Path]:
    """``root`` and the artifact folder of each servable stage of one smoke chain."""
    root = tmp_path_factory.mktemp("serve_chain")
    cfg = compose([*CHAIN_OVERRIDES, f"paths.root={root}"])
    out = {"root": root}
    for stage in SERVED:
        out[stage] = run_pipeline(cfg, target=stage, log=lambda line: None)[stage].artifact.path
    return out


@pytest.fixture(scope="session")
def served(chain) -> dict[str, ServedPolicy]:
    return {stage: load_served_policy(chain[stage]) for stage in SERVED}


@contextmanager
def running_server(served: ServedPolicy, port: int = 0, **options) -> Iterator[PolicyServer]:
    """A `PolicyServer` on 127.0.0.1, its event loop on a thread of the test; stopped on exit."""
    loop = asyncio.new_event_loop()
    thread = threading.Thread(target=loop.run_forever, daemon=True)
    thread.start()
    server = PolicyServer(served, port=port, **options)
    try:
        asyncio.run_coroutine_threadsafe(server.start(), loop).result(timeout=600)
        yield server
    finally:
        asyncio.run_coroutine_threadsafe(server.stop(), loop).result(timeout=600)
        loop.call_soon_threadsafe(loop.stop)
        thread.join(timeout=600)
        loop.close()


def wait_until(condition: Callable[[], bool], seconds: float = 120.0) -> bool:
    deadline = time.monotonic() + seconds
    while not condition():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.02)
    return True
