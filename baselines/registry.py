"""The one registry of the baseline controllers: every name with its law, its configuration,
its description, its colour and how it is scored.

A :class:`ControllerSpec` is either a controller (a class of :mod:`baselines` with its
default configuration) or a named *variant* of one (``base`` and ``config``), which
``affenv-eval``, the benchmark (``baselines.methods``) and the figures treat alike.
:data:`REGISTRY` holds them all; :data:`baselines.CONTROLLERS` (name -> class),
:data:`VARIANTS`, :func:`controller_names` and :func:`build_controller` are views of it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from baselines.afftcfic import AFFTCFIC, AFFTCFICConfig
from baselines.afic import AFIC
from baselines.common import Controller
from baselines.oracle import Oracle, OracleConfig
from baselines.pd import PD, PDConfig


@dataclass(frozen=True)
class ControllerSpec:
    """A named controller configuration.

    Attributes:
        name: the name in commands, scores and figures.
        controller: the law's class (``from_env(env, config)``).
        description: one line for the scorecard.
        color: its colour in the figures (``None``: matplotlib's cycle).
        base: for a variant, the name of the controller it varies (``None``: a controller).
        config: the configuration it is built with (``None``: the class's default).
        note: for a variant, metrics.md's sentence on why it differs from its base: a
            format string filled with the run's numbers (``{base_impacts}``,
            ``{base_contact}``, ``{base_peak}`` and the same for ``variant_``);
            ``note_without_base`` is the sentence when the base was not run.
        batched: it acts on batches (a preset's seeds run side by side); ``False``: one
            env each.
    """

    name: str
    controller: type[Controller]
    description: str
    color: str | None = None
    base: str | None = None
    config: Any = None
    note: str = ""
    note_without_base: str = ""
    batched: bool = True


_PD_TUNED = ("PD-tuned is the paper's PD law with the nominal model's gravity compensated "
             "and the contact force fed forward, its gains tuned on training seeds under "
             "protocol v2.")
_CT_TUNED = ("CT-tuned is the Oracle's computed-torque law on the nominal arm model with its "
             "gains tuned on training seeds under protocol v2")
_SPECS = (
    ControllerSpec("PD", PD, "the paper's PD law on the impedance reference", "tab:red"),
    ControllerSpec("AFIC", AFIC, "adaptive fuzzy impedance control (the paper's reference "
                   "[17], reconstructed)", "tab:orange"),
    ControllerSpec("AFFTCFIC", AFFTCFIC, "the paper's adaptive fuzzy finite-time "
                   "command-filtered impedance control", "tab:blue"),
    ControllerSpec("Oracle", Oracle, "computed torque with the nominal arm model (knows no "
                   "scenario)", "tab:green"),
    ControllerSpec(
        "AFFTCFIC-tuned", AFFTCFIC, "AFFTCFIC with the faster command filter (R1 = 50, "
        "R2 = 5)", "tab:purple", base="AFFTCFIC", config=AFFTCFICConfig(r1=50.0, r2=5.0),
        note=("AFFTCFIC-tuned is AFFTCFIC with the command filter's Levant gains raised from "
              "the paper's R1 = 20, R2 = 0.6 to R1 = 50, R2 = 5, the fix documented in "
              "docs/reproduction.md ('The differentiator gains'): with the paper's gains x_1c "
              "lags alpha through the contact transients and the arm bounces off the wall "
              "(here {base_impacts} impacts, {base_contact} s in contact, peak force "
              "{base_peak} N), with the faster filter it mostly stays on it "
              "({variant_impacts} impacts, {variant_contact} s, {variant_peak} N)."),
        note_without_base=(
            "AFFTCFIC-tuned is AFFTCFIC with the command filter's Levant gains raised from "
            "the paper's R1 = 20, R2 = 0.6 to R1 = 50, R2 = 5, the fix documented in "
            "docs/reproduction.md ('The differentiator gains'): with the paper's gains x_1c "
            "lags alpha through the contact transients and the arm bounces off the wall.")),
    # The tuned variants: `python studies/tune_baselines.py` (40 optuna trials each on
    # seeds 0-11 of both tasks' train preset under protocol v2; every trial in
    # docs/tuning/baselines_v2*.json), gains rounded to three significant digits.
    ControllerSpec(
        "PD-tuned", PD, "PD on x_r with nominal gravity compensation and the contact force "
        "fed forward, gains tuned on training seeds", base="PD",
        config=PDConfig(k1=(1870.0, 2590.0), k2=(171.0, 87.4), gravity_compensation=True,
                        force_feedforward=True),
        note=_PD_TUNED, note_without_base=_PD_TUNED),
    ControllerSpec(
        "CT-tuned", Oracle, "computed torque with the nominal arm model, gains tuned on "
        "training seeds", base="Oracle", config=OracleConfig(wn=78.0, zeta=0.787),
        note=_CT_TUNED + " (wn = 78 rad/s, zeta = 0.787).",
        note_without_base=_CT_TUNED + "."),
    ControllerSpec(
        "Oracle-true-plant", Oracle, "computed torque with the episode's true plant "
        "(privileged: the top of protocol v2)", base="Oracle",
        config=OracleConfig(wn=50.1, zeta=0.633, model="true"),
        note=("Oracle-true-plant is the Oracle's computed-torque law on the episode's true "
              "plant (payload, masses, inertias and viscous friction as the scenario drew "
              "them), where the Oracle knows the nominal arm only, with gains tuned as "
              "CT-tuned's (wn = 50.1 rad/s, zeta = 0.633): a privileged reference, the top of "
              "protocol v2's headline."),
        note_without_base=("Oracle-true-plant is the Oracle's computed-torque law on the "
                           "episode's true plant: a privileged reference, the top of "
                           "protocol v2's headline.")),
)
#: every controller and variant by name
REGISTRY: dict[str, ControllerSpec] = {spec.name: spec for spec in _SPECS}
#: the named variants (a ``base`` and its ``config``)
VARIANTS: dict[str, ControllerSpec] = {n: s for n, s in REGISTRY.items() if s.base is not None}


def controller_names() -> list[str]:
    """Every name the registry knows: the controllers, then the variants."""
    return list(REGISTRY)


def build_controller(name: str, env: Any) -> Controller:
    """The controller or variant ``name`` with the period and force bound of ``env``."""
    if name not in REGISTRY:
        raise ValueError(f"unknown controller {name!r}; choose from {controller_names()}")
    spec = REGISTRY[name]
    return spec.controller.from_env(env, spec.config)


def controller_color(name: str) -> str | None:
    """The colour of ``name`` in the figures (``None``: not registered, or none set)."""
    spec = REGISTRY.get(name)
    return spec.color if spec is not None else None
