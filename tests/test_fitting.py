"""The shared fit policy: its status, its fallbacks and its report, on a stand-in model."""

from __future__ import annotations

import json
import logging

import pytest
import torch

from glx.models.fitting import FitOutcome, FitStatus, fit_report, fit_with_fallback


@pytest.mark.parametrize("warnflag, message, status", [
    (0, "CONVERGENCE: NORM OF PROJECTED GRADIENT <= PGTOL", "converged"),
    (1, "STOP: TOTAL NO. OF ITERATIONS REACHED LIMIT", "maxiter"),
    (2, "ABNORMAL_TERMINATION_IN_LNSRCH", "line_search"),
    (2, "ERROR: ABNORMAL", "stopped"),
])
def test_status_from_lbfgsb(warnflag, message, status):
    got = FitStatus.from_lbfgsb(warnflag, message)
    assert got is FitStatus(status) and got == status and json.dumps(got) == f'"{status}"'


@pytest.mark.parametrize("statuses, overall", [
    (["converged", "converged"], "converged"),
    (["converged", "stopped"], "stopped"),
    (["stopped", "line_search", "converged"], "line_search"),
    (["line_search", "maxiter"], "maxiter"),
    (["maxiter", "failed"], "failed"),
    ([], "converged"),
])
def test_overall_status_is_the_most_serious(statuses, overall):
    assert FitStatus.overall(FitStatus(s) for s in statuses) is FitStatus(overall)


class _Model:
    """Records which hyperparameters it was asked to use; refuses those in ``bad``."""

    def __init__(self, bad=()):
        self.bad, self.used = bad, []

    def apply(self, hyper):
        self.used.append(hyper)
        if hyper in self.bad:
            raise torch.linalg.LinAlgError("not positive definite")


def _fit(result="fitted", outcome=None):
    return lambda: (result, outcome or FitOutcome(FitStatus.MAXITER, "STOP", 7,
                                                  {"best_start": [1]}))


def _raises():
    raise torch.linalg.LinAlgError("boom")


def _bug():
    raise TypeError("unsupported operand type(s) for +: 'Tensor' and 'str'")


def test_a_fit_that_works_is_used():
    model = _Model()
    outcome, fallback = fit_with_fallback(_fit(), model.apply, initial="initial",
                                          previous="previous", n_train=5)
    assert model.used == ["fitted"] and fallback is None
    assert outcome == FitOutcome(FitStatus.MAXITER, "STOP", 7, {"best_start": [1]})


@pytest.mark.parametrize("previous, used", [(None, "initial"), ("previous", "previous")])
def test_a_fit_that_raises_falls_back(caplog, previous, used):
    model = _Model()
    with caplog.at_level(logging.WARNING):
        outcome, fallback = fit_with_fallback(_raises, model.apply, initial="initial",
                                              previous=previous, n_train=5)
    assert model.used == [used] and fallback == used
    name = torch.linalg.LinAlgError.__name__  # torch's class is _LinAlgError
    assert outcome == FitOutcome(FitStatus.FAILED, f"{name}: boom", 0)
    assert f"fit on N=5 failed ({name}: boom); using the {used}" in caplog.text


@pytest.mark.parametrize("error", [
    "from gpytorch.utils.errors import NotPSDError; raise NotPSDError('not PSD')",
    "from botorch.exceptions.errors import ModelFittingError; raise ModelFittingError('all')",
    "from glx.errors import NumericalError; raise NumericalError('no finite start')",
    "raise FloatingPointError('overflow')"])
def test_every_numerical_failure_falls_back(error):
    def fails():
        exec(error)

    model = _Model()
    outcome, fallback = fit_with_fallback(fails, model.apply, initial="initial",
                                          previous=None, n_train=5)
    assert outcome.status == FitStatus.FAILED and fallback == "initial"


def test_a_bug_in_the_fit_is_no_fallback_but_raises():
    """A programming error must not pass for a numerical failure (a silently random run)."""
    model = _Model()
    with pytest.raises(TypeError, match="unsupported operand"):
        fit_with_fallback(_bug, model.apply, initial="initial", previous="previous", n_train=5)
    assert model.used == []


def test_no_factor_falls_back_to_the_previous_fit_keeping_the_fits_own_keys():
    model = _Model(bad=("fitted",))
    outcome, fallback = fit_with_fallback(_fit(), model.apply, initial="initial",
                                          previous="previous", n_train=5)
    assert model.used == ["fitted", "previous"] and fallback == "previous"
    assert outcome == FitOutcome(FitStatus.FAILED, "LinAlgError: not positive definite", 7,
                                 {"best_start": [1]})


@pytest.mark.parametrize("fit, previous, bad, used", [
    (_fit(), None, ("fitted",), ["fitted"]),  # the first fit: nothing to fall back to
    (_raises, "previous", ("previous",), ["previous"]),  # the fallback has no factor: no retry
    (_fit(), "previous", ("fitted", "previous"), ["fitted", "previous"]),
])
def test_no_factor_without_a_usable_previous_fit_raises(fit, previous, bad, used):
    model = _Model(bad=bad)
    with pytest.raises(torch.linalg.LinAlgError):
        fit_with_fallback(fit, model.apply, initial="initial", previous=previous, n_train=5)
    assert model.used == used


def test_report_keys_values_and_order():
    outcome = FitOutcome(FitStatus.LINE_SEARCH, "ABNORMAL_TERMINATION_IN_LNSRCH", 12,
                         {"best_start": [0, 2]})
    report = fit_report(outcome, None, mll=-3.5, jitter=0.0,
                        hyperparameters={"noise": [1e-4]})
    assert list(report) == ["status", "message", "iterations", "fallback", "best_start", "mll",
                            "jitter", "hyperparameters"]
    assert json.loads(json.dumps(report)) == {
        "status": "line_search", "message": "ABNORMAL_TERMINATION_IN_LNSRCH", "iterations": 12,
        "fallback": None, "best_start": [0, 2], "mll": -3.5, "jitter": 0.0,
        "hyperparameters": {"noise": [1e-4]}}
    assert type(report["status"]) is str  # a plain string in records, not the enum
    failed = fit_report(FitOutcome(FitStatus.FAILED, "RuntimeError: boom"), "initial", mll=1.0,
                        jitter=1e-9, hyperparameters={})
    assert list(failed) == ["status", "message", "iterations", "fallback", "mll", "jitter",
                            "hyperparameters"]
