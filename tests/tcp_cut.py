"""A TCP relay on loopback that the test can cut, as a weak Wi-Fi link or a boat's radio cuts.

The browser talks to the station through it. :meth:`CutRelay.cut` resets every connection it
carries (the peers see a reset, no WebSocket close frame) and resets new ones until the cut
ends, so what the page and the station live through is a real dropped network path.
"""

from __future__ import annotations

import asyncio
import contextlib
import threading
import time

from gcs.offline.bench.launch import free_port


class CutRelay:
    def __init__(self, target_port: int, host: str = "127.0.0.1") -> None:
        self.host, self.target_port = host, target_port
        self.port = free_port()
        self.cut_until = 0.0
        self.resets = 0  # connections reset by cuts (carried ones and refused ones)
        self._writers: set[asyncio.StreamWriter] = set()
        self._loop = asyncio.new_event_loop()
        self._ready = threading.Event()
        self._thread = threading.Thread(target=self._run, name="cut-relay", daemon=True)
        self._thread.start()
        self._ready.wait(5.0)

    @property
    def url(self) -> str:
        return f"http://{self.host}:{self.port}"

    def _run(self) -> None:
        asyncio.set_event_loop(self._loop)
        self._server = self._loop.run_until_complete(asyncio.start_server(self._serve, self.host, self.port))
        self._ready.set()
        self._loop.run_forever()

    @staticmethod
    def _reset(w: asyncio.StreamWriter) -> None:
        w.transport.abort()  # RST: no FIN, no close frame

    async def _serve(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        if time.monotonic() < self.cut_until:
            self.resets += 1
            self._reset(writer)
            return
        try:
            up_r, up_w = await asyncio.open_connection(self.host, self.target_port)
        except OSError:
            self._reset(writer)
            return
        self._writers.update((writer, up_w))

        async def pipe(r: asyncio.StreamReader, w: asyncio.StreamWriter) -> None:
            with contextlib.suppress(Exception):
                while data := await r.read(65536):
                    w.write(data)
                    await w.drain()
            with contextlib.suppress(Exception):
                w.close()

        try:
            await asyncio.gather(pipe(reader, up_w), pipe(up_r, writer))
        finally:
            self._writers.difference_update((writer, up_w))

    def cut(self, seconds: float) -> None:
        """Drop the path now, for ``seconds``: every carried connection is reset."""
        def go() -> None:
            self.cut_until = time.monotonic() + seconds
            for w in list(self._writers):
                self.resets += 1
                self._reset(w)
            self._writers.clear()

        self._loop.call_soon_threadsafe(go)

    def close(self) -> None:
        def stop() -> None:
            self._server.close()
            for w in list(self._writers):
                self._reset(w)
            self._loop.stop()

        self._loop.call_soon_threadsafe(stop)
        self._thread.join(5.0)
