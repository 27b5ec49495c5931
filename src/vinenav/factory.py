"""The one place a :class:`~vinenav.core.planner.Planner` and its classifier are put together.

``create_planner(config, model, on_missing_model)`` resolves the CNN model (``"default"``,
a path to ``NAME.onnx``, ``"none"``, or a loaded :class:`~vinenav.core.types.Classifier`)
unless the planner runs depth-only, and decides what a missing or broken model means:

* ``"stop"`` (the default): the robot stays stopped; every command is zero velocity with
  the reason (a deployed robot must not quietly lose its backup layer);
* ``"depth"``: the planner drives depth-only and says so (a logged warning and
  :attr:`Planner.model_problem`), for experiments such as ``vinenav sim``;
* ``"raise"``: :class:`~vinenav.cnn.sidecar.ModelError` with the reason.

``model: none`` in dual mode is a choice, not a problem: the depth layer drives and the
backup is a stop. In cnn mode "none" leaves nothing to drive with, so it is a problem.
It sits above ``core`` and ``cnn`` so that the core never imports the runtime.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Literal

import numpy as np

from vinenav.core.camera import Intrinsics
from vinenav.core.planner import Planner
from vinenav.core.settings import VinenavConfig
from vinenav.core.types import Classifier, Command

log = logging.getLogger(__name__)

MissingModel = Literal["stop", "depth", "raise"]
POLICIES: tuple[MissingModel, ...] = ("stop", "depth", "raise")
Loader = Callable[[str], Classifier | None]


class StoppedPlanner(Planner):
    """A planner that cannot run as configured: every command is a stop with ``reason``."""

    def __init__(self, config: VinenavConfig, reason: str) -> None:
        super().__init__(config, None)
        self.model_problem = reason

    def plan(
        self,
        depth: np.ndarray,
        rgb: np.ndarray | None = None,
        stamp_s: object = None,
        intrinsics: Intrinsics | None = None,
    ) -> Command:
        return Command.stop(str(self.model_problem))


def _loader_for(config: VinenavConfig) -> Loader:
    """load_classifier with the configuration's execution providers, threads and cache."""

    def load(spec: str) -> Classifier | None:
        from vinenav.cnn.runtime import load_classifier

        p = config.planner
        return load_classifier(spec, p.providers, p.threads, p.trt_cache_dir or None)

    return load


def create_planner(
    config: VinenavConfig,
    model: str | Path | Classifier | None = None,
    on_missing_model: MissingModel = "stop",
    loader: Loader | None = None,
) -> Planner:
    """The planner for ``config`` with its classifier.

    ``model`` overrides ``config.planner.model`` (a spec), or is the classifier itself;
    ``loader`` turns a spec into a classifier (default :func:`vinenav.cnn.runtime.load_classifier`).
    """
    if on_missing_model not in POLICIES:
        raise ValueError(f"on_missing_model {on_missing_model!r} is not one of {POLICIES}")
    if isinstance(model, (str, Path)):
        config = replace(config, planner=replace(config.planner, model=str(model)))
    mode, spec = config.planner.mode, config.planner.model
    if mode == "depth":
        return Planner(config)  # the CNN is never asked: a missing model must not matter
    problem = None
    classifier: Classifier | None = None
    if model is not None and not isinstance(model, (str, Path)):
        classifier = model
    else:
        try:
            classifier = (loader or _loader_for(config))(spec)
        except Exception as exc:  # noqa: BLE001 - any load failure falls to the policy
            problem = f"model '{spec}' unavailable: {exc}"
        if problem is None and classifier is None and mode == "cnn":
            problem = f"mode cnn needs a CNN model, and the model is '{spec}'"
    if problem is None:
        try:
            return Planner(config, classifier)
        except ValueError as exc:  # e.g. a model trained on other labels
            problem = f"model '{spec}' refused: {exc}"
    if on_missing_model == "raise":
        from vinenav.cnn.sidecar import ModelError

        raise ModelError(problem)
    if on_missing_model == "depth":
        log.warning("%s: the planner drives DEPTH-ONLY", problem)
        planner = Planner(replace(config, planner=replace(config.planner, mode="depth")))
        planner.model_problem = problem
        return planner
    log.error("%s: the robot stays stopped", problem)
    return StoppedPlanner(config, problem)
