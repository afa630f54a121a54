"""The virtual test bench: closed-loop simulation of SEA candidates in batches (docs/bench.md).

Public API
----------
- :func:`verify` (the sizing study's entry point) and :func:`run_experiments`;
- experiments: :func:`force_response`, :func:`identify_pid_loop`, :func:`swing`, :func:`lift`,
  :func:`efficiency`, :func:`spec`; controller design :func:`design_controller`,
  :func:`controllers`, :class:`GainRule`;
- :func:`sizing.bench.simulate.simulate` (the batch stepper), :class:`PlantModel` (plant right-hand side),
  :class:`SolveIvpIntegrator` (tight-tolerance reference);
- :func:`fit_msd` (mass-spring-damper fit, also for measured data).
"""

from sizing.bench.control import ControllerParams, GainRule, design_controller
from sizing.bench.experiments import (controllers, efficiency, force_response, identify_pid_loop, lift,
                                      run_experiments, spec, swing, verify)
from sizing.bench.plant import PlantModel
from sizing.bench.reference import SolveIvpIntegrator
from sizing.bench.simulate import SimResult
from sizing.bench.sysid import MsdFit, fit_msd

__all__ = ["ControllerParams", "GainRule", "design_controller", "controllers", "efficiency", "force_response",
           "identify_pid_loop", "lift", "run_experiments", "spec", "swing", "verify", "PlantModel",
           "SolveIvpIntegrator", "SimResult", "MsdFit", "fit_msd"]
