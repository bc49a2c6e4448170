"""botlab.tune: a drive loop's gains by measurement (docs/tuning.md).

    >>> from botlab.tune import tune
    >>> result = tune("mbot-105", "wheel", max_evaluations=10)      # doctest: +SKIP
    >>> result.itae_after < result.itae_before                       # doctest: +SKIP
    True

identify.py (the FOPDT fit), simc.py (the rule), objective.py (the cost and
the margin), plants.py (the nominal plant and the Monte Carlo set), pool.py
(serial, process pool, Ray), tuner.py (the pipeline).  ``evaluate_gains``
scores given gain sets on given plants, with the step responses, for plots.
"""

from botlab.tune.identify import Fopdt, NoResponse, WheelModels, fit_fopdt, identify
from botlab.tune.objective import (EvalContext, PlantScore, StepResponse, evaluate_plant, loop_margins)
from botlab.tune.plants import DEFAULT_MC_SIZE, PlantSpec, monte_carlo_plants, nominal_plant
from botlab.tune.pool import Evaluator
from botlab.tune.simc import SimcGains, simc_gains, simc_pi
from botlab.tune.tuner import TuneFailed, TuneResult, evaluate_gains, profile_ref, tune

__all__ = [
    "DEFAULT_MC_SIZE", "EvalContext", "Evaluator", "Fopdt", "NoResponse", "PlantScore", "PlantSpec", "SimcGains",
    "StepResponse", "TuneFailed", "TuneResult", "WheelModels", "evaluate_gains", "evaluate_plant", "fit_fopdt",
    "identify", "loop_margins", "monte_carlo_plants", "nominal_plant", "profile_ref", "simc_gains", "simc_pi", "tune",
]
