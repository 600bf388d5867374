"""hrcopt.core.generated: a function written from source lines computes what the loop it
replaces computes (numbers written with repr read back to the same floats)."""

from __future__ import annotations

import math

from hypothesis import given
from hypothesis import strategies as st

from hrcopt.core import generated


@given(st.lists(st.floats(allow_nan=False, allow_infinity=False, width=64), min_size=1, max_size=8), st.floats(0.5, 2.0))
def test_a_written_out_sum_is_the_loops_sum_to_the_last_bit(weights, x):
    """sum(w_m * x) written as one expression of repr'd weights equals the loop, bit for bit."""
    expression = "0.0"
    for w in weights:
        expression = f"({expression} + {w!r} * x)"
    f = generated.function("f", ["def f(x):", f"    return {expression}"], {})
    total = 0.0
    for w in weights:
        total = total + w * x
    assert f(x) == total or (math.isnan(f(x)) and math.isnan(total))


def test_the_function_keeps_its_source_and_reads_its_namespace_only():
    lines = ["def scaled(values):", "    return [SCALE * v for v in values]"]
    f = generated.function("scaled", lines, {"SCALE": 3.0})
    assert f([1.0, 2.0]) == [3.0, 6.0]
    assert f.__source__ == "\n".join(lines) + "\n"
    assert f.__code__.co_filename == "<hrcopt.generated scaled>"
