"""UMBmark's procedure parameters that its callers offer (the CLI's defaults):
plain data, so the command line can show them without loading the experiment."""

from __future__ import annotations

import math

DEFAULT_SIDE_M = 4.0
DEFAULT_RUNS = 5
SPEED_M_S = 0.2                 # "slowly": Borenstein's test
TURN_RATE_RAD_S = math.pi / 4   # turns in place
