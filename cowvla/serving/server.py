"""The websocket server of ``cowvla serve``: one served policy, many clients, each its own episodes.

Every connection gets the policy's metadata, then a fresh policy instance (`PolicySession`) that
lives as long as the connection: a client that vanishes mid-episode takes its state with it.
Decisions run one at a time on one worker thread, so the event loop keeps accepting clients and
answering bad requests while a policy decides, and each decision is the same arithmetic as in
process. A request the server cannot take (not msgpack, too large, the wrong image size or view
count, an unknown type) gets a one-line error reply and the connection stays usable.

    async with PolicyServer(load_served_policy("artifacts/finetune/KEY"), port=8000) as server:
        await server.wait_closed()
"""

from __future__ import annotations

import asyncio
import errno
import logging
from concurrent.futures import ThreadPoolExecutor

from websockets.asyncio.server import Server, ServerConnection, serve
from websockets.exceptions import ConnectionClosed

from cowvla.errors import UserError
from cowvla.serving.protocol import ProtocolError, pack, unpack
from cowvla.serving.served import PolicySession, ServedPolicy

log = logging.getLogger(__name__)

DEFAULT_MAX_MESSAGE_MB = 64.0
# A message over the server's limit is read and answered with an error; one this many times
# larger is refused by the websocket layer itself (it closes the connection, code 1009), so no
# client can make the server buffer an unbounded message.
HARD_LIMIT_FACTOR = 4


class PolicyServer:
    """Serve ``served`` on ``ws://host:port`` (port 0: a free one, see `port`).

    Parameters:
        served: the loaded policy.
        host, port: where to listen (loopback by default).
        max_message_mb: the largest request answered; a larger one gets an error reply.
    """

    def __init__(self, served: ServedPolicy, host: str = "127.0.0.1", port: int = 0,
                 max_message_mb: float = DEFAULT_MAX_MESSAGE_MB):
        self.served, self.host, self.requested_port = served, host, port
        self.max_message_bytes = int(max_message_mb * 2**20)
        self._metadata = pack(served.metadata())
        self._sessions: set[PolicySession] = set()
        self._worker = ThreadPoolExecutor(max_workers=1, thread_name_prefix="cowvla-policy")
        self._server: Server | None = None

    async def start(self) -> None:
        """Listen; UserError (one line) when the port is taken."""
        try:
            self._server = await serve(self._handle, self.host, self.requested_port, compression=None,
                                       max_size=HARD_LIMIT_FACTOR * self.max_message_bytes)
        except OSError as exc:
            if exc.errno == errno.EADDRINUSE:
                raise UserError(f"--port {self.requested_port}: {self.host}:{self.requested_port} is in use; "
                                "stop what listens there or pick another port (--port 0 picks a free one)") from None
            raise UserError(f"--host {self.host} --port {self.requested_port}: cannot listen ({exc.strerror or exc})") from None

    async def stop(self) -> None:
        """Close every connection, stop listening and free the port."""
        if self._server is not None:
            self._server.close()
            await self._server.wait_closed()
        self._worker.shutdown(wait=True)

    async def wait_closed(self) -> None:
        await self._server.wait_closed()

    async def __aenter__(self) -> "PolicyServer":
        await self.start()
        return self

    async def __aexit__(self, *exc) -> None:
        await self.stop()

    @property
    def port(self) -> int:
        return self._server.sockets[0].getsockname()[1]

    @property
    def url(self) -> str:
        return f"ws://{self.host}:{self.port}"

    @property
    def sessions(self) -> int:
        """Clients connected now (each holds one policy instance)."""
        return len(self._sessions)

    async def _handle(self, connection: ServerConnection) -> None:
        session = PolicySession(self.served)
        self._sessions.add(session)
        try:
            await connection.send(self._metadata)
            async for message in connection:
                await connection.send(pack(await self._answer(session, message)))
        except ConnectionClosed:
            pass  # the client went away, mid-episode or not: its session goes with it
        finally:
            self._sessions.discard(session)

    async def _answer(self, session: PolicySession, message: bytes | str) -> dict:
        try:
            if isinstance(message, str):
                raise ProtocolError("got a text message; expected binary msgpack")
            if len(message) > self.max_message_bytes:
                raise ProtocolError(f"message of {len(message)} bytes; this server takes at most "
                                    f"{self.max_message_bytes} (--max-message-mb)")
            request = unpack(message)
            return await asyncio.get_running_loop().run_in_executor(self._worker, session.handle, request)
        except ProtocolError as exc:
            return {"type": "error", "message": str(exc)}
        except Exception as exc:  # a policy that fails on one request must not take the server down
            log.exception("request failed")
            return {"type": "error", "message": f"the policy failed on this request ({type(exc).__name__}: {exc})"}
