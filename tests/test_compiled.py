"""Loops compiled ahead of time or just in time (hrcopt.compiled): the same functions, the same
arithmetic bit for bit; an extension built from another source is not used; a run of the
Bayes-adaptive robot does not import numba when the install compiled its loops. The install's
extension is required where HRCOPT_REQUIRE_AOT=1 (CI); elsewhere its tests say so and skip."""

from __future__ import annotations

import importlib
import importlib.util
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from hrcopt import compiled
from hrcopt.sim import bayes_kernels

KERNEL = textwrap.dedent('''
    import numpy as np

    from hrcopt.compiled import bind


    def _scale(x, f):
        return x / f


    def weighted(x, w):
        out = np.empty(x.shape[0])
        for i in range(x.shape[0]):
            out[i] = _scale(x[i], w[i])
        return out


    EXPORTS = {"weighted": "f8[::1](f8[::1], f8[::1])"}
    HELPERS = {"_scale": {"error_model": "numpy"}}
    bind(globals(), EXPORTS, HELPERS)
''')


def _load(name: str, path: Path):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _require_install_extension() -> None:
    if not compiled.ahead_of_time(bayes_kernels):
        reason = "the install did not compile hrcopt.sim.bayes_kernels ahead of time (no C compiler?)"
        if os.environ.get("HRCOPT_REQUIRE_AOT") == "1":
            pytest.fail(f"HRCOPT_REQUIRE_AOT=1 but {reason}")
        pytest.skip(reason)


def test_the_extension_name_sits_beside_its_kernel_module():
    assert compiled.extension_name("hrcopt.sim.bayes_kernels") == "hrcopt.sim._aot_bayes_kernels"
    assert compiled.extension_name("kernels") == "_aot_kernels"


@pytest.mark.slow
def test_a_kernel_module_compiled_ahead_of_time_and_then_edited(tmp_path, monkeypatch):
    """compile_ahead makes the extension; bind uses it for the types it was compiled for, and only
    while the source is the one it was built from: the edited module falls back to numba's
    dispatchers, which give the same values (a helper's options, numpy's division by zero, hold
    in both)."""
    if shutil.which(os.environ.get("CC", "cc")) is None and os.environ.get("HRCOPT_REQUIRE_AOT") != "1":
        pytest.skip("no C compiler (cc) to link an extension")
    package = tmp_path / "kernels_pkg"
    package.mkdir()
    (package / "__init__.py").write_text("")
    source = package / "loops.py"
    source.write_text(KERNEL)
    compiled.compile_ahead(source, "kernels_pkg.loops", package / "_aot_loops.so")
    assert sorted(p.name for p in package.iterdir() if p.name != "__pycache__") == ["__init__.py", "_aot_loops.so", "loops.py"]
    monkeypatch.syspath_prepend(str(tmp_path))
    x, w = np.array([1.0, 2.0, 3.0]), np.array([2.0, 0.0, 4.0])
    aot = importlib.import_module("kernels_pkg.loops")
    assert compiled.ahead_of_time(aot)
    assert aot.weighted(x, w).tolist() == [0.5, np.inf, 0.75]
    # other types than the compiled ones go to numba's JIT (pycc's wrapper would misread them)
    assert aot.weighted(x.astype(np.float32), w).tolist() == [0.5, np.inf, 0.75]
    assert aot.weighted(np.array([1.0, 9.0, 2.0, 9.0, 3.0])[::2], w).tolist() == [0.5, np.inf, 0.75]

    source.write_text(KERNEL + "# edited\n")
    jit = _load("kernels_pkg.loops", source)
    assert not compiled.ahead_of_time(jit)
    assert jit.weighted(x, w).tobytes() == aot.weighted(x, w).tobytes()


def test_a_failed_build_leaves_no_extension(tmp_path):
    """A source that numba cannot compile raises, and nothing is written where the extension goes."""
    source = tmp_path / "broken.py"
    source.write_text(KERNEL.replace("out[i] = _scale(x[i], w[i])", "out[i] = _scale(x[i], 'w')"))
    with pytest.raises(Exception, match="(?i)typing|resolution|invalid"):
        compiled.compile_ahead(source, "broken", tmp_path / "_aot_broken.so")
    assert sorted(p.name for p in tmp_path.iterdir() if p.name != "__pycache__") == ["broken.py"]


def test_the_install_compiled_the_bayes_adaptive_loops_from_this_source():
    _require_install_extension()
    extension = importlib.import_module(compiled.extension_name(bayes_kernels.__name__))
    assert extension.source_digest() == compiled.source_digest(bayes_kernels.__file__)


def test_a_bayes_adaptive_process_does_not_import_numba():
    _require_install_extension()
    code = ("import sys; from hrcopt.sim.bayes_adaptive import BayesAdaptiveRobot; "
            "print(sorted(m for m in ('numba', 'llvmlite', 'scipy') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


@pytest.mark.slow
def test_the_bayes_adaptive_loops_ahead_of_time_equal_numbas_bit_for_bit(monkeypatch):
    """The extension's loops against numba's dispatchers of the same source (the module loaded
    again with the extension's digest made to differ): on random plans and humans, a singular one
    among them, and a whole Bayes-adaptive run (its --json output, byte for byte)."""
    _require_install_extension()
    monkeypatch.setattr(compiled, "source_digest", lambda path: -1)
    jit = _load("hrcopt.sim.bayes_kernels", Path(bayes_kernels.__file__))
    assert not compiled.ahead_of_time(jit)
    rng = np.random.default_rng(11)
    K, S, M = 3, 4, 300
    P = rng.uniform(0, 1, (K, S, S + 1))
    P[0, :, :S] = np.eye(S)  # a human who only plays action 0 never completes the task
    P[1:] /= P[1:].sum(axis=2, keepdims=True)
    C, P0, C0 = rng.uniform(0, 30, (K, S)), np.zeros((S, S + 1)), rng.uniform(0, 1, S)
    mask = np.ones((S, K), dtype=bool)
    mask[S - 1, 2] = False
    theta = rng.dirichlet((2.0, 2.0, 2.0), M)
    theta[5] = (1.0, 0.0, 0.0)
    aot_values = bayes_kernels.plan_values(P, C, P0, C0, mask, theta)
    assert np.isinf(aot_values[5]).all()
    assert aot_values.tobytes() == jit.plan_values(P, C, P0, C0, mask, theta).tobytes()
    xs, ws = rng.uniform(0.05, 0.95, (2, K - 1, 5)), rng.uniform(0, 1, (2, K - 1, 5))
    (a, fa), (b, fb) = (f(P, C, P0, C0, mask, xs, ws) for f in (bayes_kernels.expected_plan_values, jit.expected_plan_values))
    assert a.tobytes() == b.tobytes() and fa == fb

    run = ("import sys, hrcopt.compiled as c{}; from hrcopt.cli.main import run_app; "
           "run_app(['bayes', '--prior', '2,2,2', '--cubes', '3', '--ratios', '3', '--json'])")
    outputs = [subprocess.run([sys.executable, "-c", run.format(patch)], capture_output=True, text=True, check=True).stdout
               for patch in ("", "; c.source_digest = lambda path: -1")]  # the belief DP, then with numba's dispatchers
    assert outputs[0] == outputs[1] and '"bayes-adaptive"' in outputs[0]
