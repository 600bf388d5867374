"""A package's names imported from their modules when first asked for (hrcopt.lazy)."""

from __future__ import annotations

import subprocess
import sys

import pytest

from hrcopt.lazy import lazy_attributes


def test_a_name_is_imported_from_its_module_once_and_kept_in_the_package():
    namespace: dict = {}
    getattr_ = lazy_attributes("pkg", {"sqrt": "math", "OrderedDict": "collections"}, namespace)
    import math

    assert getattr_("sqrt") is math.sqrt
    assert namespace == {"sqrt": math.sqrt}  # later look-ups are plain attribute reads


def test_an_unknown_name_raises_the_attribute_error_naming_the_package():
    getattr_ = lazy_attributes("hrcopt.x", {"sqrt": "math"}, {})
    with pytest.raises(AttributeError, match=r"module 'hrcopt.x' has no attribute 'cos'"):
        getattr_("cos")


def test_hrcopt_packages_load_only_the_module_of_the_name_asked_for():
    """``hrcopt.sim.evaluate`` loads the exact evaluator and not the Monte Carlo engine; a
    strategy's class loads its own module and not the other strategies'."""
    probe = ("import sys, hrcopt.sim, hrcopt.strategies; hrcopt.sim.evaluate; hrcopt.strategies.Pareto; "
             "print(*(m in sys.modules for m in ('hrcopt.sim.exact', 'hrcopt.sim.engine', 'hrcopt.strategies.pareto', "
             "'hrcopt.strategies.stackelberg')))")
    run = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=60)
    assert run.stdout.split() == ["True", "False", "True", "False"], run.stderr
    import hrcopt.sim

    with pytest.raises(AttributeError, match="module 'hrcopt.sim' has no attribute 'nothing'"):
        hrcopt.sim.nothing  # noqa: B018
