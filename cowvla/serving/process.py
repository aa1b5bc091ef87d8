"""``cowvla serve`` as a child process: started, its address read from its ready line, stopped by SIGTERM.

    with ServeProcess(["checkpoint=artifacts/finetune/KEY", "device=cpu"]) as server:
        client = PolicyClient(server.url)
"""

from __future__ import annotations

import queue
import signal
import subprocess
import sys
import threading
from collections.abc import Sequence

READY = "cowvla serve: "  # the ready line's prefix; its last word is the address


class ServeProcess:
    """Start ``cowvla serve --port 0 ARGS`` and wait (up to ``timeout`` seconds) until it listens.

    Parameters:
        args: the command's arguments (``checkpoint=DIR`` and overrides; ``--port`` to pin one).
        timeout: seconds to wait for the ready line.
    """

    def __init__(self, args: Sequence[str], timeout: float = 300.0):
        self.process = subprocess.Popen([sys.executable, "-m", "cowvla.cli", "serve", "--port", "0", *args],
                                        stdout=subprocess.PIPE, text=True)
        self.output: list[str] = []
        self._stopped = False
        self._lines: queue.Queue[str | None] = queue.Queue()
        threading.Thread(target=self._read, daemon=True).start()
        try:
            self.url = self._ready_url(timeout)
        except BaseException:
            self.process.kill()
            self.process.wait()
            raise

    def _read(self) -> None:
        for line in self.process.stdout:
            self._lines.put(line.rstrip("\n"))
        self._lines.put(None)  # the process closed its stdout

    def _ready_url(self, timeout: float) -> str:
        while True:
            try:
                line = self._lines.get(timeout=timeout)
            except queue.Empty:
                raise TimeoutError(f"cowvla serve printed no address within {timeout:.0f}s") from None
            if line is None:
                raise RuntimeError(f"cowvla serve exited with code {self.process.wait()} before listening")
            self.output.append(line)
            if line.startswith(READY) and " on ws://" in line:
                return line.split()[-1]

    def stop(self, timeout: float = 60.0) -> int:
        """SIGTERM (unless it already exited) and its exit code; killed if it outlives ``timeout``."""
        if not self._stopped:
            self._stopped = True
            if self.process.poll() is None:
                self.process.send_signal(signal.SIGTERM)
            try:
                self.process.wait(timeout)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
            while (line := self._lines.get(timeout=5)) is not None:
                self.output.append(line)
        return self.process.returncode

    def __enter__(self) -> "ServeProcess":
        return self

    def __exit__(self, *exc) -> None:
        self.stop()
