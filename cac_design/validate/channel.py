"""The network between the two controllers: packets stamped at sending, delivered after the scenario's delay.

MuJoCo delays an actuator by one constant; a time-varying network channel is ours.  A packet
``(t_send, q, q̇)`` sent at t_send is deliverable at every t with t − T(t) ≥ t_send, T the channel's
delay profile (:mod:`cac_design.spec.delays`: sinusoids, constants, recorded traces), which is the
continuous-time simulator's x(t − T(t)) sampled at the sender's instants.  Under Assumption 1
(|Ṫ| < 1) t − T(t) increases, so packets arrive in the order sent and a queue suffices; the receiver
holds the newest packet delivered (:meth:`DelayChannel.receive`).
"""

from __future__ import annotations

from collections import deque

import numpy as np

Packet = tuple[float, np.ndarray, np.ndarray]


class DelayChannel:
    """One direction of the network, with the delay profile ``profile`` (``profile.value(t)`` = T(t)).

    Examples
    --------
    >>> import numpy as np
    >>> from cac_design.spec.delays import SinusoidDelay
    >>> ch = DelayChannel(SinusoidDelay(offset=0.25))
    >>> ch.send(0.0, np.zeros(2), np.zeros(2)); ch.send(0.1, np.ones(2), np.ones(2))
    >>> ch.receive(0.2) is None, ch.receive(0.3)[0], ch.receive(0.35)[0]
    (True, 0.0, 0.1)
    """

    def __init__(self, profile, rest=None):
        """``rest``: the sender's state before t = 0 (its position, at rest), which the simulator assumes; then a
        receiver asking before the first real packet arrives gets ``(t − T(t), rest, 0)``, else nothing (``None``)."""
        self.profile = profile
        self.rest = None if rest is None else np.array(rest, float)
        self._queue: deque[Packet] = deque()
        self._last: Packet | None = None
        self.sent = 0
        self.delivered = 0

    def send(self, t_send: float, q, dq) -> None:
        """Queue a packet stamped ``t_send`` (its values are copied)."""
        self._queue.append((float(t_send), np.array(q, float), np.array(dq, float)))
        self.sent += 1

    def receive(self, t: float) -> Packet | None:
        """The newest packet delivered by time ``t`` (``None`` before the first arrives)."""
        return self.receive_sent_by(t - float(self.profile.value(t)))

    def receive_sent_by(self, horizon: float) -> Packet | None:
        """:meth:`receive` with t − T(t) = ``horizon`` given (the loop evaluates T on its whole time grid at once)."""
        while self._queue and self._queue[0][0] <= horizon + 1e-12:
            self._last = self._queue.popleft()
            self.delivered += 1
        if self._last is None and self.rest is not None and horizon < 0:
            return (float(horizon), self.rest.copy(), np.zeros_like(self.rest))
        return self._last

    def reset(self) -> None:
        self._queue.clear()
        self._last = None
        self.sent = self.delivered = 0
