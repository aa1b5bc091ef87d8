"""A trained policy behind a websocket (``cowvla serve``) and the client that drives it.

    cowvla serve checkpoint=artifacts/finetune/KEY --port 8000     # the server
    cowvla eval policy=remote eval.remote=ws://127.0.0.1:8000       # evaluate it like a local one

`protocol`: the wire format (msgpack, numpy arrays as raw bytes); `served`: what is served and
the checks every request passes; `server`: the websocket server; `client`: `PolicyClient`;
`process`: ``cowvla serve`` as a child process; `loading`: an artifact into a `ServedPolicy`
(it reads the stages' loaders, so it sits a layer above the rest and is imported on its own).
"""

from cowvla.serving.client import PolicyClient, ServerError
from cowvla.serving.served import ServedPolicy
from cowvla.serving.server import PolicyServer

__all__ = ["PolicyClient", "PolicyServer", "ServedPolicy", "ServerError"]
