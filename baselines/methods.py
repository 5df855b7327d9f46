"""The baselines as benchmark methods (:mod:`affenv.benchmark.methods`).

``register()`` is this package's ``affenv.methods`` entry point: PD, AFIC, AFFTCFIC,
AFFTCFIC-tuned and the Oracle, each built by ``from_env`` in the task's own environment
(the Cartesian force at 1 kHz, the protocol's physics rate), or in its native vector env:
every controller acts on batches, so a preset's seeds run as one batch.
"""

from __future__ import annotations

from functools import partial
from typing import Any

from affenv.benchmark.methods import Method
from affenv.benchmark.methods import register as register_method

DESCRIPTIONS = {
    "PD": "the paper's PD law on the impedance reference",
    "AFIC": "adaptive fuzzy impedance control (the paper's reference [17], reconstructed)",
    "AFFTCFIC": "the paper's adaptive fuzzy finite-time command-filtered impedance control",
    "AFFTCFIC-tuned": "AFFTCFIC with the faster command filter (R1 = 50, R2 = 5)",
    "Oracle": "computed torque with the nominal arm model (knows no scenario)",
    "Oracle-true-plant": "computed torque with the episode's true plant (privileged: the "
                         "top of protocol v2)",
    "PD-tuned": "PD on x_r with nominal gravity compensation and the contact force fed "
                "forward, gains tuned on training seeds",
    "CT-tuned": "computed torque with the nominal arm model, gains tuned on training seeds",
}


def _build(name: str, env: Any) -> Any:
    from baselines.evaluate import build_controller

    return build_controller(name, env)


def register() -> None:
    """Register every controller and variant of ``affenv-eval``."""
    from baselines.evaluate import VARIANTS, controller_names

    for name in controller_names():
        batched = VARIANTS[name].batched if name in VARIANTS else True
        register_method(Method(name, partial(_build, name), None, DESCRIPTIONS.get(name, ""),
                               batched=batched))
