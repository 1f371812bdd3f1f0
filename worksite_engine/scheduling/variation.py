"""How much a simulated shift's times scatter around the plan's figures (decision #108)."""

from __future__ import annotations

import math

import numpy as np

# Coefficients of variation of a cycle's, a move's and a truck trip's time. Judgement: repeated
# short loading cycles by one operator spread by roughly a tenth around their mean, and the
# optimizer's figure is taken as that mean. Zero plays every figure exactly as planned.
CYCLE_TIME_CV = 0.10
TRAVEL_TIME_CV = 0.10
TRUCK_TRIP_CV = 0.10


def sample_time_s(rng: np.random.Generator, mean_s: float, cv: float) -> float:
    """A lognormal time with mean ``mean_s`` and coefficient of variation ``cv`` (exactly the mean at cv 0).

    Lognormal because times are positive and skewed long: a hitch lengthens a cycle more than a
    good pass shortens it. The log-mean is shifted by -sigma^2/2 so that the mean stays the plan's.
    """
    if cv <= 0.0 or mean_s <= 0.0:
        return mean_s
    sigma2 = math.log1p(cv * cv)
    return float(rng.lognormal(math.log(mean_s) - 0.5 * sigma2, math.sqrt(sigma2)))
