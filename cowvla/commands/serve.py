"""``cowvla serve``: a trained policy behind a websocket any robot or simulator process can query.

    cowvla serve checkpoint=artifacts/finetune/KEY [--host 127.0.0.1] [--port 8000] [--max-message-mb 64] [OVERRIDES]

``checkpoint=DIR`` is a finetune, pixel_bc or state_bc artifact folder; the overrides that apply
are ``device``, ``threads``, ``seed`` and ``eval.temperature`` (0: greedy). Once listening it
prints one line with its address (``--port 0`` picks a free port), serves until SIGTERM or Ctrl-C,
then closes every connection, frees the port and exits 0. A port in use is one line, exit 2.
The protocol is `cowvla.serving.protocol`; `cowvla.serving.PolicyClient` is its client.
"""

from __future__ import annotations

import asyncio
import signal

import torch

from cowvla.commands.evaluate import expand_shorthands
from cowvla.config.compose import compose
from cowvla.errors import UserError
from cowvla.serving import PolicyServer, ServedPolicy
from cowvla.serving.loading import load_served_policy
from cowvla.serving.server import DEFAULT_MAX_MESSAGE_MB
from cowvla.training.loop import pick_device

FLAGS = {"--host": (str, "a host name or address"), "--port": (int, "a port number 0..65535 (0: a free one)"),
         "--max-message-mb": (float, "the largest request in MiB, a number > 0")}


def usage() -> str:
    return ("usage: cowvla serve checkpoint=DIR [--host HOST] [--port PORT] [--max-message-mb MB] [OVERRIDES ...]\n\n"
            "Serve a finetune, pixel_bc or state_bc artifact over a websocket (loopback, port 8000 by default);\n"
            "evaluate it with `cowvla eval policy=remote eval.remote=ws://HOST:PORT`.")


def parse(args: list[str]) -> tuple[dict, list[str]]:
    """``(options, overrides)``; UserError naming the flag on bad input."""
    opts: dict = {"host": "127.0.0.1", "port": 8000, "max-message-mb": DEFAULT_MAX_MESSAGE_MB}
    overrides, i = [], 0
    while i < len(args):
        if args[i] in FLAGS:
            kind, meaning = FLAGS[args[i]]
            try:
                opts[args[i][2:]] = kind(args[i + 1])
            except (IndexError, ValueError):
                raise UserError(f"serve {args[i]}: expected {meaning} after it") from None
            i += 1
        else:
            overrides.append(args[i])
        i += 1
    if not 0 <= opts["port"] <= 65535:
        raise UserError(f"serve --port {opts['port']}: expected {FLAGS['--port'][1]}")
    if opts["max-message-mb"] <= 0:
        raise UserError(f"serve --max-message-mb {opts['max-message-mb']}: expected {FLAGS['--max-message-mb'][1]}")
    return opts, expand_shorthands(overrides)


def ready_line(served: ServedPolicy, url: str) -> str:
    """What the server prints once it listens (the address is the line's last word)."""
    seen = f"views {','.join(served.views)} at {served.image_size}px" if served.views else f"state of {served.state_dim}"
    return (f"cowvla serve: {served.kind} {served.artifact_key} ({seen}; chunks of {served.chunk_len} x "
            f"{served.action_dim} actions) on {url}")


async def _serve(served: ServedPolicy, opts: dict) -> None:
    server = PolicyServer(served, opts["host"], opts["port"], opts["max-message-mb"])
    await server.start()
    stop = asyncio.Event()
    for sig in (signal.SIGTERM, signal.SIGINT):
        asyncio.get_running_loop().add_signal_handler(sig, stop.set)
    print(ready_line(served, server.url), flush=True)
    await stop.wait()
    await server.stop()
    print("cowvla serve: stopped", flush=True)


def run(args: list[str]) -> int:
    opts, overrides = parse(args)
    cfg = compose(overrides)
    if cfg.eval.checkpoint is None:
        raise UserError("serve: expected checkpoint=DIR, a finetune, pixel_bc or state_bc artifact folder")
    if cfg.threads > 0:
        torch.set_num_threads(cfg.threads)
    served = load_served_policy(cfg.eval.checkpoint, pick_device(cfg.device), cfg.eval.temperature, cfg.seed)
    asyncio.run(_serve(served, opts))
    return 0
