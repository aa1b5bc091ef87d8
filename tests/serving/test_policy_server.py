"""``cowvla serve`` over loopback: served actions equal in-process ones, ``policy=remote`` evaluates
like a local checkpoint, many clients at once, and every fault a server must survive.

Every server runs on 127.0.0.1 on a free port and is stopped by its test; every request loop
is bounded in count, every wait in time.
"""

from __future__ import annotations

import json
import socket
import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from cowvla.artifacts import Artifact
from cowvla.benchmarks.tabletop import TabletopBenchmark
from cowvla.cli import main
from cowvla.config.compose import compose
from cowvla.evaluation import PrivilegedPolicy
from cowvla.serving import PolicyClient, ServerError
from cowvla.serving.process import ServeProcess
from cowvla.serving.protocol import pack, unpack
from cowvla.serving.served import PolicySession
from cowvla.stages.finetune import load_policy
from cowvla.stages.pipeline import plan_keys
from cowvla.stages.reference_bc import reference_policy_maker
from cowvla.stages.vla_common import text_ids
from tests.serving.conftest import CHAIN_OVERRIDES, running_server, wait_until

BENCHMARK = TabletopBenchmark()
SIZE = 32  # the smoke preset's frames
PATIENCE = 600  # seconds any one wait may take (a loaded machine is slow, a hung server is not)


def _local_policy(path, stage: str):
    artifact = Artifact.at(path, stage, "test")
    if stage == "finetune":
        return load_policy(artifact, benchmark=BENCHMARK)
    return reference_policy_maker(artifact, text_ids(artifact.input("data").path))()


def _first_frames(tasks) -> np.ndarray:
    """``(B, 1, H, W, 3)``: each task's first evaluation state, rendered."""
    env = BENCHMARK.make_env(tasks, SIZE)
    obs = env.reset([BENCHMARK.initial_states(t, 1)[0] for t in tasks])
    return BENCHMARK.frames(obs)


@pytest.mark.parametrize("stage", ["finetune", "pixel_bc", "state_bc"])
def test_served_actions_equal_in_process_actions(chain, served, stage):
    """Two identical batches of environments, one driven in process, one through the server,
    step for step: the actions agree exactly (greedy decoding), so the environments never part."""
    tasks = BENCHMARK.tasks(["goal", "spatial"])[:3]
    states = [BENCHMARK.initial_states(t, 1)[0] for t in tasks]
    local = _local_policy(chain[stage], stage)
    with running_server(served[stage]) as server, \
            PolicyClient(server.url, frames=BENCHMARK.frames, views=BENCHMARK.views, timeout=PATIENCE) as remote:
        policies, envs = (local, remote), [BENCHMARK.make_env(tasks, SIZE) for _ in range(2)]
        observations = [env.reset(states) for env in envs]
        for policy, env in zip(policies, envs):
            if isinstance(policy, PrivilegedPolicy):
                policy.bind(env)
            policy.reset(tasks)
        taken = []
        for _ in range(25):  # three chunks of 10: the keyframe window slides once
            actions = [policy.act(obs) for policy, obs in zip(policies, observations)]
            np.testing.assert_array_equal(actions[0], actions[1])
            taken.append(actions[0])
            observations = [env.step(a)[0] for env, a in zip(envs, actions)]
        assert remote.steps == 30 and np.ptp(np.stack(taken)) > 0  # the policy did act


def test_eval_policy_remote_gives_the_local_summary(chain, served):
    root, overrides = chain["root"], [*CHAIN_OVERRIDES, f"paths.root={chain['root']}", "eval.suites=[goal]", "eval.n_videos=0"]
    assert main(["eval", f"checkpoint={chain['finetune']}", *overrides]) == 0
    with running_server(served["finetune"]) as server, running_server(served["finetune"]) as same, \
            running_server(served["pixel_bc"]) as other:
        remote = ["policy=remote", f"eval.remote={server.url}", *overrides]
        assert main(["eval", *remote]) == 0
        key = plan_keys(compose(["eval.policy=remote", f"eval.remote={server.url}", *overrides]))["eval"]
        # the key names what is served, not where: another address of the same artifact shares it
        assert key == plan_keys(compose(["eval.policy=remote", f"eval.remote={same.url}", *overrides]))["eval"]
        assert key != plan_keys(compose(["eval.policy=remote", f"eval.remote={other.url}", *overrides]))["eval"]
    local_key = plan_keys(compose([f"eval.checkpoint={chain['finetune']}", *overrides]))["eval"]
    local = json.loads((root / "artifacts" / "eval" / local_key / "summary.json").read_text())
    served_summary = json.loads((root / "artifacts" / "eval" / key / "summary.json").read_text())
    local.pop("decoding")  # the client does not forward the server's repair counters
    assert served_summary == local and local["average"]["n"] == 10
    episodes = [(root / "artifacts" / "eval" / k / "episodes.csv").read_text() for k in (local_key, key)]
    assert episodes[0] == episodes[1]


def test_eight_concurrent_clients_each_get_their_own_episodes(served):
    """Eight clients at once, two kinds of episode batches (different tasks, instructions and batch
    sizes) alternating: each client gets what a fresh in-process policy decides for its own batch."""
    tasks = BENCHMARK.tasks(["goal"])[:2]
    batches = [[tasks[0]], [tasks[1], tasks[0]]]
    frames = [_first_frames(batch) for batch in batches]
    expected = []
    for batch, images in zip(batches, frames):  # three decisions of a fresh in-process policy
        session = PolicySession(served["pixel_bc"])
        session.handle({"type": "reset", "instructions": [t.instruction for t in batch]})
        expected.append([session.handle({"type": "act", "images": images})["actions"] for _ in range(3)])
    assert not np.array_equal(expected[0][0][0], expected[1][0][0])  # the batches decide differently
    together, seen = threading.Barrier(8, timeout=PATIENCE), []
    with running_server(served["pixel_bc"]) as server:
        def client(i: int) -> list[np.ndarray]:
            with PolicyClient(server.url, timeout=PATIENCE) as policy:
                policy.start([t.instruction for t in batches[i % 2]])
                together.wait()  # all eight connected at once
                seen.append(server.sessions)
                return [policy.decide(frames[i % 2]) for _ in range(3)]

        with ThreadPoolExecutor(8) as pool:
            results = [f.result(timeout=PATIENCE) for f in [pool.submit(client, i) for i in range(8)]]
        assert max(seen) == 8
        assert wait_until(lambda: server.sessions == 0)
    for i, chunks in enumerate(results):
        for got, want in zip(chunks, expected[i % 2]):
            np.testing.assert_array_equal(got, want)


def test_bad_requests_get_a_one_line_error_and_the_connection_stays_usable(served):
    limit = 20_000  # bytes: above every well-formed request below (a float32 frame is 12 KB)
    good = _first_frames(BENCHMARK.tasks(["goal"])[:1])
    with running_server(served["finetune"], max_message_mb=limit / 2**20) as server, \
            connect(server.url, compression=None) as raw:
        assert unpack(raw.recv(PATIENCE))["views"] == ["image"]

        def ask(payload) -> dict:
            raw.send(payload)
            return unpack(raw.recv(PATIENCE))

        act = {"type": "act", "images": good}
        faults = [
            (b"\xc1 not msgpack", "not a msgpack message"),
            ("a text frame", "got a text message; expected binary msgpack"),
            (pack({"kind": "act"}), "a msgpack map with a 'type' string"),
            (pack({"type": "fly"}), "unknown message type 'fly'; expected reset or act"),
            (pack(act), "act before reset"),
            (b"\x00" * (2 * limit), f"message of {2 * limit} bytes; this server takes at most {limit}"),
            (pack({"type": "reset", "instructions": "pick"}), "reset: expected 'instructions', a non-empty list"),
        ]
        expected = "expected uint8 (1, 1, 32, 32, 3): 1 episode(s) x 1 view(s) (image) of 32x32 pixels"
        shape_faults = [
            (pack({"type": "act", "images": good[:, :, :16, :16]}), "'images' is uint8 (1, 1, 16, 16, 3); " + expected),
            (pack({"type": "act", "images": np.concatenate([good, good], 1)}), "(1, 2, 32, 32, 3); " + expected),
            (pack({"type": "act", "images": good.astype(np.float32)}), "'images' is float32 (1, 1, 32, 32, 3); " + expected),
            (pack({"type": "act"}), "'images' is NoneType; " + expected),
        ]
        for payload, says in faults:
            reply = ask(payload)
            assert reply["type"] == "error" and says in reply["message"] and "\n" not in reply["message"], reply
        assert ask(pack({"type": "reset", "instructions": ["pick up the red block"]})) == {"type": "reset", "episodes": 1}
        for payload, says in shape_faults:
            reply = ask(payload)
            assert reply["type"] == "error" and says in reply["message"] and "\n" not in reply["message"], reply
            assert ask(pack(act))["actions"].shape == (1, 10, 3)  # still usable, episode and all
        # Far over the limit the websocket layer itself refuses the message (close code 1009):
        # that connection ends, the server goes on.
        with connect(server.url, compression=None) as flood:
            flood.recv(PATIENCE)
            flood.send(b"\x00" * (5 * limit))
            with pytest.raises(ConnectionClosed) as closed:
                flood.recv(PATIENCE)
            assert closed.value.rcvd.code == 1009
        assert ask(pack(act))["type"] == "actions"


def test_a_client_that_vanishes_mid_episode_frees_its_session(served):
    images = _first_frames(BENCHMARK.tasks(["goal"])[:1])
    with running_server(served["finetune"]) as server:
        with connect(server.url, compression=None) as raw:
            raw.recv(PATIENCE)
            raw.send(pack({"type": "reset", "instructions": ["pick up the red block"]}))
            raw.recv(PATIENCE)
            raw.send(pack({"type": "act", "images": images}))
            raw.recv(PATIENCE)
            raw.send(pack({"type": "act", "images": images}))  # and gone before the reply, no closing handshake
            assert server.sessions == 1
            raw.socket.shutdown(socket.SHUT_RDWR)
            assert wait_until(lambda: server.sessions == 0)
        with PolicyClient(server.url, timeout=PATIENCE) as client:
            client.start(["pick up the red block"])
            assert client.decide(images).shape == (1, 10, 3)


def test_a_port_in_use_is_one_line_and_exit_2(chain, capsys):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        code = main(["serve", f"checkpoint={chain['pixel_bc']}", "--port", str(port), "device=cpu"])
    lines = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert code == 2 and len(lines) == 1
    assert f"cowvla serve: error: --port {port}: 127.0.0.1:{port} is in use" in lines[0]


def test_sigterm_closes_the_connections_and_frees_the_port(chain, served):
    with ServeProcess([f"checkpoint={chain['pixel_bc']}", "device=cpu"], timeout=PATIENCE) as server:
        assert server.output[0].startswith("cowvla serve: pixel_bc ") and "views image at 32px" in server.output[0]
        port = int(server.url.rsplit(":", 1)[1])
        client = PolicyClient(server.url, timeout=PATIENCE)
        client.start(["pick up the red block"])
        assert server.stop(timeout=PATIENCE) == 0
        with pytest.raises(ServerError, match="no reply from the policy server"):
            client.decide(_first_frames(BENCHMARK.tasks(["goal"])[:1]))
    assert server.output[-1] == "cowvla serve: stopped"
    with running_server(served["pixel_bc"], port=port) as again:  # nothing holds the port any more
        assert again.port == port
