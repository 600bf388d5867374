"""Cube colours (WCAG 2.1): the label colour on every colour reaches 4.5:1, the contrast ratio is
WCAG's (checked against its published values), and a puzzle with a colour that is not #rrggbb is
refused with a message naming the cube."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from hrcopt.errors import ScenarioError
from hrcopt.study import Cube, load_puzzles
from hrcopt.study.colours import MIN_CONTRAST, contrast_ratio, label_colour


def test_contrast_ratio_is_wcags():
    assert contrast_ratio("#000000", "#ffffff") == pytest.approx(21.0)
    assert contrast_ratio("#777777", "#ffffff") == pytest.approx(4.48, abs=0.01)  # the classic just-fails grey
    assert contrast_ratio("#767676", "#ffffff") == pytest.approx(4.54, abs=0.01)  # and the one that passes
    assert contrast_ratio("#ffffff", "#ffffff") == 1.0


def test_white_labels_on_the_light_cubes_would_fail_and_the_chosen_labels_pass():
    puzzles = load_puzzles()
    colours = {c.colour for p in puzzles.values() for c in p.cubes}
    assert {"#e6b800", "#ff7f0e", "#2ca02c"} <= colours
    for light in ("#e6b800", "#ff7f0e", "#2ca02c"):  # yellow, orange, green: 1.9 to 3.4:1 with white
        assert contrast_ratio(light, "#ffffff") < MIN_CONTRAST
        assert label_colour(light) == "#000000"
    for colour in colours:
        assert contrast_ratio(colour, label_colour(colour)) >= MIN_CONTRAST, colour


@given(st.integers(0, 0xFFFFFF))
def test_every_colour_gets_a_legible_label(value):
    colour = f"#{value:06x}"
    assert contrast_ratio(colour, label_colour(colour)) >= MIN_CONTRAST


@pytest.mark.parametrize("colour", ["red", "#12345", "#ggg000", "1f77b4", "", "#1f77b4 ", None])
def test_a_colour_that_is_not_hexadecimal_is_refused(colour):
    with pytest.raises(ScenarioError, match=r"cube 'red': colour must be '#rrggbb' \(hexadecimal\), got"):
        Cube("red", "A", colour)


def test_short_and_upper_case_colours_are_normalised():
    assert Cube("red", "A", "#F00").colour == "#ff0000" and Cube("red", "A", "#D62728").colour == "#d62728"
