"""Malformed scenario files: an edit that no scenario file may contain is refused, naming the file
and the place (every place of every shipped file, exhaustively); whatever a random edit makes
of a file (property tests), it is either read faithfully (the scenario says what the document
says) or refused with a one-line ScenarioError naming the file: nothing else is ever raised,
neither when reading nor when deciding."""

from __future__ import annotations

import copy
import dataclasses
import json
import shutil
import tomllib

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hrcopt.errors import ScenarioError
from hrcopt.scenario import SCENARIO_DIR, load_scenario, parse_scenario, read_document, run_document, shipped_scenarios

SOURCE = "fuzz.toml"
DOCS = {name: read_document(path) for name, path in shipped_scenarios().items()}

scalars = st.one_of(
    st.none(), st.booleans(), st.integers(-10**6, 10**6), st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12), st.sampled_from(["G(self)", "t(other)", "a(previous)", "quantity(t_C1)", "G(nobody)",
                                           "eval('1')", "<", "==", "g", "w", "b", "c", "C1", "pief", "spe",
                                           "normal-form", "mixed-nash", "human", "robot", "simultaneous"]),
)
values = st.recursive(scalars, lambda children: st.one_of(
    st.lists(children, max_size=4), st.dictionaries(st.text(max_size=8), children, max_size=4)), max_leaves=10)


def paths(node, prefix=()):
    """Every path to a value in a nested document."""
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from paths(v, prefix + (i,))


def mutate(doc, path, how, value):
    """Delete, replace or add at ``path`` (in place); "add" puts a key ``unexpected_key`` in a
    table, an item at the end of an array, and makes a value an array of it and the new one."""
    if not path:
        if how == "add" and isinstance(doc, dict):
            doc["unexpected_key"] = value
        return value if how == "replace" else doc
    parent = doc
    for step in path[:-1]:
        parent = parent[step]
    last = path[-1]
    if how == "delete":
        del parent[last]
    elif how == "replace":
        parent[last] = value
    elif isinstance(parent[last], dict):
        parent[last]["unexpected_key"] = value
    elif isinstance(parent[last], list):
        parent[last].append(value)
    else:
        parent[last] = [parent[last], value]
    return doc


def refused_clearly(exc: ScenarioError) -> str:
    message = str(exc)
    assert message.startswith(f"{SOURCE}: "), message
    assert "expected" in message, message
    assert "\n" not in message.strip(), message
    return message


def read_faithfully(scenario, document) -> None:
    """The scenario read from ``document`` is what the document says (checked against the
    document itself, not against the reader): agents, actions and their durations, G and
    units, behaviour, metric sets, the chosen one, the task's units and flags."""
    agents = document["agents"]
    assert [a.name for a in scenario.agents] == [a["name"] for a in agents]
    assert [a.kind for a in scenario.agents] == [a["kind"] for a in agents]
    for agent, raw in zip(scenario.agents, agents):
        assert agent.action_names == tuple(x["name"] for x in raw["actions"])
        for action, x in zip(agent.actions, raw["actions"]):
            assert action.duration == x["duration"] and action.units == x.get("units", 0)
            assert scenario.constraint.progress[(agent.name, action.name)] == x["progress"]
    assert dict(scenario.behaviour) == {a: {k: float(v) for k, v in p.items()} for a, p in document.get("behaviour", {}).items()}
    assert list(scenario.metric_sets) == list(document["metric_sets"])
    assert scenario.metrics == document["scenario"]["metrics"]
    if "task" in document:
        assert scenario.task.units == document["task"]["units"]
        assert scenario.task.spec.flags == tuple(document["task"].get("flags", []))
    else:
        assert not scenario.multi_turn


def check(document) -> None:
    """Reading and deciding either work, and the scenario is the document's, or raise a
    ScenarioError naming the file on one line."""
    try:
        scenario = parse_scenario(document, SOURCE)
        document_out = run_document(dataclasses.replace(scenario, simulation=None))
        json.dumps(document_out, allow_nan=False)  # what `hrcopt run --json` prints
    except ScenarioError as exc:
        refused_clearly(exc)
        return
    read_faithfully(scenario, document)


#: No key of a scenario file is called ``unexpected_key`` and no value anywhere may be this
#: table: put in place of any value, or as a new key or array item, it makes the file invalid.
SENTINEL = {"unexpected_key": True}


def dotted(path) -> str:
    """A path as the error messages write it: ``agents[0].actions[1].name``."""
    out = ""
    for step in path:
        out += f"[{step}]" if isinstance(step, int) else ("." if out else "") + str(step)
    return out


@pytest.mark.parametrize("name", sorted(DOCS))
def test_every_invalid_edit_of_a_shipped_file_is_refused_naming_the_place(name):
    """The oracle is the edit itself: a sentinel that is valid nowhere, put at every place of the
    file (replacing the value, or added to it), must be refused, and the message must name the
    place (or the sentinel's own key)."""
    edits = 0
    for path in paths(DOCS[name]):
        for how in ("replace", "add"):
            doc = mutate(copy.deepcopy(DOCS[name]), path, how, copy.deepcopy(SENTINEL))
            with pytest.raises(ScenarioError) as info:
                check_raw(doc)
            message = refused_clearly(info.value)
            assert (path and dotted(path) in message) or "unexpected_key" in message, (how, dotted(path), message)
            edits += 1
    assert edits >= 2 * 40  # every value of the file, twice


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(sorted(DOCS)), st.data(), st.lists(st.sampled_from(["delete", "replace", "add"]), min_size=1, max_size=3))
def test_randomly_edited_files_are_read_faithfully_or_refused_clearly(name, data, hows):
    doc = copy.deepcopy(DOCS[name])
    for how in hows:
        candidates = list(paths(doc))
        path = data.draw(st.sampled_from(candidates))
        doc = mutate(doc, path, how, data.draw(values))
    check(doc)


def test_overflowing_utilities_are_refused():
    doc = copy.deepcopy(DOCS["assembly_c1"])
    doc["metric_sets"]["C1"]["terms"] = [{"metrics": ["time_to_completion"], "rule": "constant", "parameters": {"value": 1e308}}]
    doc["scenario"]["iteration_time"] = 1e6  # durations are bounded (0.001 to 1e6 s): the overflow comes from the reward
    with pytest.raises(ScenarioError, match="fuzz.toml: .*finite"):
        check_raw(doc)


def test_a_human_who_only_errs_gives_infinite_eq15_written_as_text():
    doc = copy.deepcopy(DOCS["assembly_c3"])
    doc["behaviour"]["human"] = {"g": 0.0, "w": 0.0, "b": 1.0}
    out = json.loads(check_raw(doc))
    assert out["quantities"] == {"t_C1": "inf", "t_C2": "inf"}
    assert [d["profile"]["robot"] for d in out["decisions"]] == ["g", "g", "c"]  # a tie goes to C1


def test_a_key_with_a_newline_is_quoted_on_one_line():
    doc = copy.deepcopy(DOCS["assembly_c1"])
    doc["\n"] = None
    with pytest.raises(ScenarioError) as info:
        parse_scenario(doc, SOURCE)
    assert str(info.value).startswith("fuzz.toml: '\\n': expected one of the keys") and "\n" not in str(info.value)


def check_raw(document):
    scenario = parse_scenario(document, SOURCE)
    return json.dumps(run_document(dataclasses.replace(scenario, simulation=None)), allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(values)
def test_arbitrary_documents_are_refused(document):
    """A random value is never a scenario (it has no [scenario] table with its required keys)."""
    with pytest.raises(ScenarioError):
        parse_scenario(document, SOURCE)


@settings(max_examples=100, deadline=None)
@given(st.binary(max_size=200))
def test_arbitrary_bytes_are_refused(tmp_path_factory, blob):
    path = tmp_path_factory.mktemp("fuzz") / "fuzz.toml"
    path.write_bytes(blob)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert str(info.value).startswith(f"{path}: ")


def files_read(path):
    """A scenario file and the files it extends, in the order read."""
    files = [path]
    while "extends" in (doc := tomllib.loads(files[-1].read_text())):
        files.append(files[-1].parent / doc["extends"])
    return files


@settings(max_examples=150, deadline=None)
@given(st.sampled_from(sorted(DOCS)), st.data())
def test_truncated_files_are_read_faithfully_or_refused_clearly(tmp_path_factory, name, data):
    """A copy of the shipped files with the scenario file, or a file it extends, cut short."""
    folder = tmp_path_factory.mktemp("cut")
    shutil.copytree(SCENARIO_DIR, folder, dirs_exist_ok=True)
    cut_file = folder / data.draw(st.sampled_from(files_read(shipped_scenarios()[name]))).relative_to(SCENARIO_DIR)
    text = cut_file.read_text()
    cut_file.write_text(text[:data.draw(st.integers(0, len(text)))])
    path = folder / f"{name}.toml"
    try:
        scenario = load_scenario(path)
        json.dumps(run_document(dataclasses.replace(scenario, simulation=None)), allow_nan=False)
    except ScenarioError as exc:
        message = str(exc)
        assert message.startswith((f"{path}: ", f"{cut_file}: ")) and "expected" in message, message
        assert "\n" not in message.strip(), message
        return
    read_faithfully(scenario, read_document(path))
