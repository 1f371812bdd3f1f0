"""A radio between two buses: every frame heard on one is sent on the other a fixed one-way delay later.

The report's gateway link (a Danfoss CS10 over the air, section 2.1.4) is bounded at 100 ms one way;
this relay stands in for it in tests and benchmarks, as the independent check's delay relay did. Each
direction runs in its own thread and keeps the frames' order and spacing (a frame leaves ``delay_s``
after it arrived), so the link's bandwidth is the buses' and only the delay is added.
"""

from __future__ import annotations

import heapq
import itertools
import threading
import time

import can


class DelayRelay:
    def __init__(self, side_a: can.BusABC, side_b: can.BusABC, delay_s: float):
        self.delay_s = delay_s
        self.frames_relayed = 0
        self._stop = threading.Event()
        self._threads = [
            threading.Thread(target=self._run, args=(side_a, side_b), daemon=True, name="relay a->b"),
            threading.Thread(target=self._run, args=(side_b, side_a), daemon=True, name="relay b->a"),
        ]
        self._buses = (side_a, side_b)

    def start(self) -> DelayRelay:
        for thread in self._threads:
            thread.start()
        return self

    def _run(self, source: can.BusABC, target: can.BusABC) -> None:
        queue: list[tuple[float, int, can.Message]] = []
        order = itertools.count()
        while not self._stop.is_set():
            now_s = time.monotonic()
            while queue and queue[0][0] <= now_s:
                target.send(heapq.heappop(queue)[2])
                self.frames_relayed += 1
            wait_s = 0.001 if not queue else min(max(queue[0][0] - now_s, 0.0), 0.001)
            message = source.recv(wait_s)
            if message is not None:
                heapq.heappush(queue, (time.monotonic() + self.delay_s, next(order), message))

    def close(self) -> None:
        self._stop.set()
        for thread in self._threads:
            thread.join(2)
        for bus in self._buses:
            bus.shutdown()

    def __enter__(self) -> DelayRelay:
        return self.start()

    def __exit__(self, *_exc: object) -> None:
        self.close()
