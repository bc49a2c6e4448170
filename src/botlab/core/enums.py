"""The names of the C value tables in botlab's one spelling (botlab.names):
what the command line offers as choices and a profile accepts.

Light on purpose: only the extension and botlab.names, so the command line
can list every choice without loading numpy, the dataclasses or the rest.

    >>> DRIVE_MODES
    ('pwm', 'open-loop', 'wheel-pid', 'frame-simple', 'frame-advanced')
"""

from __future__ import annotations

from botlab import _core
from botlab.names import spelled

DRIVE_MODES: tuple[str, ...] = spelled(_core.DriveMode.__members__)
GAINS_PRESETS: tuple[str, ...] = spelled(_core.GainsPreset.__members__)
ODOMETRY_INTEGRATORS: tuple[str, ...] = spelled(_core.OdometryIntegrator.__members__)
HEADING_SOURCES: tuple[str, ...] = spelled(_core.HeadingSource.__members__)
PATH_CONTROLLERS: tuple[str, ...] = spelled(_core.PathController.__members__)
PATH_SPEEDS: tuple[str, ...] = spelled(_core.PathSpeed.__members__)
# the CLI's short names of the path controllers (their C names are accepted too)
PATH_CONTROLLER_SHORT_NAMES: dict[str, str] = {"turn-drive": "turn-then-drive", "pursuit": "pure-pursuit"}
TERRAINS: tuple[str, ...] = spelled(_core.SIM_TERRAINS)
IMU_FAULTS: tuple[str, ...] = spelled(_core.SIM_IMU_FAULTS)
