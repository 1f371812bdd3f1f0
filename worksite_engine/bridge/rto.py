"""A retransmission timer that follows the measured round trip: RFC 6298's estimator, pure and clocked by the caller.

RFC 6298, section 2: the first sample R gives SRTT = R and RTTVAR = R / 2; each later sample R' gives
RTTVAR = (1 - beta) RTTVAR + beta |SRTT - R'| (with the old SRTT), then SRTT = (1 - alpha) SRTT + alpha R';
RTO = SRTT + max(G, K RTTVAR), bounded below and above. Section 5.5: each expiry doubles the RTO (backoff),
kept until the next valid sample. Karn's rule (section 3) is the caller's: an exchange that was
retransmitted gives no sample, since its answer cannot be told from the first try's.

The bounds differ from the RFC's Internet defaults (1 s minimum, 1 s initial), which are sized for
Internet paths and would make a lost frame on a CAN link cost a second; they are set for this link
below, each with its reason.
"""

from __future__ import annotations

from dataclasses import dataclass

ALPHA = 1 / 8  # RFC 6298's gains
BETA = 1 / 4
K = 4
# The first timeout, before any sample: the report's wireless gateway is bounded at 100 ms one way
# (section 2.1.4.4), so a round trip over it is at most 0.2 s; 0.25 s leaves a frame burst's room beside it.
INITIAL_RTO_S = 0.25
# The floor: this host's scheduler alone was measured 5-7 ms late at p99 and 38 ms at worst (can-bridge.md,
# "Measured"); a timer below that fires on a frame that is only late. RFC 6298 allows a smaller floor than 1 s.
MIN_RTO_S = 0.05
MAX_RTO_S = 4.0  # a longer silence than this is a lost link, which the sender's attempt count ends
# G, the clock granularity: the bridge's loops poll their bus every 1-2 ms (delivery.py, vehicle_process.py).
GRANULARITY_S = 0.002
# The least allowance for a frame that is late but not lost, for the overdue test (RttEstimator.allowance_s):
# 3x this host's p99 scheduling lateness.
MIN_ALLOWANCE_S = 0.02


@dataclass
class RttEstimator:
    initial_rto_s: float = INITIAL_RTO_S
    min_rto_s: float = MIN_RTO_S
    max_rto_s: float = MAX_RTO_S
    granularity_s: float = GRANULARITY_S
    srtt_s: float | None = None
    rttvar_s: float = 0.0
    rto_s: float = INITIAL_RTO_S
    samples: int = 0
    min_rtt_s: float | None = None  # the least sample: the link's round trip without queueing or host delays

    def __post_init__(self) -> None:
        self.rto_s = self.initial_rto_s

    def sample(self, rtt_s: float) -> None:
        """One round-trip measurement from an exchange that was not retransmitted (Karn's rule)."""
        rtt_s = max(rtt_s, 0.0)
        if self.srtt_s is None:
            self.srtt_s, self.rttvar_s = rtt_s, rtt_s / 2
        else:
            self.rttvar_s = (1 - BETA) * self.rttvar_s + BETA * abs(self.srtt_s - rtt_s)
            self.srtt_s = (1 - ALPHA) * self.srtt_s + ALPHA * rtt_s
        self.samples += 1
        self.min_rtt_s = rtt_s if self.min_rtt_s is None else min(self.min_rtt_s, rtt_s)
        rto_s = self.srtt_s + max(self.granularity_s, K * self.rttvar_s)
        self.rto_s = min(max(rto_s, self.min_rto_s), self.max_rto_s)

    def backoff(self) -> None:
        """The timer expired: double the RTO (RFC 6298 section 5.5) until a valid sample resets it."""
        self.rto_s = min(2 * self.rto_s, self.max_rto_s)

    @property
    def allowance_s(self) -> float:
        """How late a frame may be before it counts as lost: the RTO's variation term, max(G, K RTTVAR)."""
        return max(self.granularity_s, K * self.rttvar_s, MIN_ALLOWANCE_S)

    @property
    def rtt_s(self) -> float:
        """The smoothed round trip, or the initial RTO's share of it before any sample."""
        return self.srtt_s if self.srtt_s is not None else self.initial_rto_s / 2
