"""The examples in the public entry points' docstrings (contract, continuum.closures,
analysis.estimators) run as tests: each module below that must show examples has some, and every
example in these packages gives what its docstring prints."""

import doctest
import importlib
import pkgutil

import numpy as np
import pytest

import analysis.estimators
import contract

# the modules whose public functions a user calls first; each must carry runnable examples
WITH_EXAMPLES = ("contract.bulk", "contract.physics", "contract.provenance", "contract.steady",
                 "analysis.estimators.blocks", "analysis.estimators.compare", "continuum.closures",
                 "analysis.studies.error_budget")


def package_modules(pkg) -> list[str]:
    return [f"{pkg.__name__}.{m.name}" for m in pkgutil.iter_modules(pkg.__path__)]


MODULES = sorted(set(package_modules(contract) + package_modules(analysis.estimators) + ["continuum.closures", "analysis.studies.error_budget"]))


def run_examples(name: str) -> doctest.TestResults:
    np.set_printoptions(legacy=False)
    return doctest.testmod(importlib.import_module(name), optionflags=doctest.NORMALIZE_WHITESPACE,
                           verbose=False, report=True)


@pytest.mark.parametrize("name", MODULES)
def test_examples_pass(name):
    res = run_examples(name)
    assert res.failed == 0, f"{name}: {res.failed} of {res.attempted} examples failed (printed above)"


@pytest.mark.parametrize("name", WITH_EXAMPLES)
def test_entry_points_have_examples(name):
    assert name in MODULES
    assert run_examples(name).attempted >= 1, f"{name} shows no example"


def test_a_wrong_example_fails():
    # the runner itself: an example whose printed answer is wrong is counted as failed
    import types
    mod = types.ModuleType("planted")
    mod.__doc__ = ">>> 1 + 1\n3\n"
    res = doctest.testmod(mod, verbose=False, report=False)
    assert (res.attempted, res.failed) == (1, 1)
