"""uvicorn's h11 protocol with the two timeouts it lacks: a request must arrive whole (headers and
body) within ``timeout_request`` seconds of its first byte, and a new connection that sends
nothing is closed after the keep-alive timeout, as an idle one between requests already is.

Without them a client holds a connection slot for ever by sending nothing, or one header byte a
second (slowloris), and a few hundred such clients fill ``limit_concurrency``.
"""

from __future__ import annotations

import asyncio

import h11
from uvicorn.protocols.http.h11_impl import H11Protocol

#: States of the client's side of the connection while a request is still arriving.
_RECEIVING = (h11.IDLE, h11.SEND_BODY)


class GuardedH11Protocol(H11Protocol):
    """``H11Protocol`` closing a connection whose request is not whole ``timeout_request`` s after
    its first byte, and a fresh connection idle for ``timeout_keep_alive`` s."""

    timeout_request: float = 10.0

    def connection_made(self, transport: asyncio.Transport) -> None:  # type: ignore[override]
        super().connection_made(transport)
        self._request_timer: asyncio.TimerHandle | None = None
        self.timeout_keep_alive_task = self.loop.call_later(self.timeout_keep_alive, self.timeout_keep_alive_handler)

    def data_received(self, data: bytes) -> None:
        if self._request_timer is None and self.conn.their_state in _RECEIVING:
            self._request_timer = self.loop.call_later(self.timeout_request, self._request_timed_out)
        super().data_received(data)
        if self.conn.their_state not in _RECEIVING:  # the request is whole (or the connection failed)
            self._cancel_request_timer()

    def on_response_complete(self) -> None:
        self._cancel_request_timer()
        super().on_response_complete()

    def connection_lost(self, exc: Exception | None) -> None:
        self._cancel_request_timer()
        super().connection_lost(exc)

    def _cancel_request_timer(self) -> None:
        if self._request_timer is not None:
            self._request_timer.cancel()
            self._request_timer = None

    def _request_timed_out(self) -> None:
        self._request_timer = None
        if self.conn.their_state in _RECEIVING and not self.transport.is_closing():
            self.logger.info("closing a connection whose request did not arrive in %.1f s", self.timeout_request)
            self.transport.close()


def guarded_protocol(timeout_request: float) -> type[GuardedH11Protocol]:
    """The protocol class for uvicorn's ``http=`` with this request timeout."""
    return type("GuardedH11Protocol", (GuardedH11Protocol,), {"timeout_request": float(timeout_request)})
