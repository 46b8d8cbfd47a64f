"""Property: load_study either returns a Study or raises StudyError -- never anything else.

Documents are generated three ways: arbitrary nested YAML data (with the study's own key names
mixed in), random mutations of a valid study, and arbitrary text/bytes.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from test_study_helpers import FULL_STUDY
from tippe_bif.study import Study, StudyError, load_study, load_study_text
from tippe_bif.study.schema import SECTIONS

KNOWN_KEYS = sorted(
    {"name", "description", *Study.model_fields} | {k for m in SECTIONS.values() for k in m.model_fields}
)
WORDS = [
    "viscous",
    "dry",
    "contensou",
    "paper",
    "theta",
    "png",
    "pdf",
    "results",
    "1.5",
    "nan",
    "phase_portraits",
    "",
    "x" * 100,
    "../up",
    "yes",
    "~",
]

scalars = (
    st.none()
    | st.booleans()
    | st.integers(min_value=-(10**30), max_value=10**30)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=12)
    | st.sampled_from(WORDS)
)
keys = st.sampled_from(KNOWN_KEYS) | st.text(max_size=10) | st.integers(-3, 3) | st.booleans()
data_tree = st.recursive(
    scalars,
    lambda children: st.lists(children, max_size=5) | st.dictionaries(keys, children, max_size=6),
    max_leaves=30,
)
VALID = yaml.safe_load(FULL_STUDY)


def _check(text: str):
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "gen.yaml"
        path.write_text(text, encoding="utf-8")
        try:
            result = load_study(path)
        except StudyError as exc:
            msg = str(exc)
            assert "\n" not in msg and msg.startswith(str(path))
            return None
    assert isinstance(result, Study)
    return result


def _check_bytes(raw: bytes):
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "gen.yaml"
        path.write_bytes(raw)
        try:
            assert isinstance(load_study(path), Study)
        except StudyError as exc:
            assert "\n" not in str(exc)


SETTINGS = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@SETTINGS
@given(data_tree)
def test_arbitrary_yaml_documents(doc):
    _check(yaml.safe_dump(doc, allow_unicode=True))


@SETTINGS
@given(st.dictionaries(st.sampled_from(KNOWN_KEYS), data_tree, max_size=8))
def test_documents_with_known_top_level_keys(doc):
    _check(yaml.safe_dump(doc, allow_unicode=True))


@st.composite
def mutated_study(draw):
    import copy

    doc = copy.deepcopy(VALID)
    for _ in range(draw(st.integers(1, 4))):
        # walk to a random container inside the document
        node = doc
        for _ in range(draw(st.integers(0, 2))):
            children = list(node.values()) if isinstance(node, dict) else node
            children = [c for c in children if isinstance(c, (dict, list)) and c]
            if not children:
                break
            node = draw(st.sampled_from(children))
        op = draw(st.sampled_from(["set", "delete", "insert"]))
        if isinstance(node, dict):
            if op == "insert" or not node:
                node[draw(keys)] = draw(data_tree)
            else:
                k = draw(st.sampled_from(sorted(node, key=repr)))
                if op == "delete":
                    del node[k]
                else:
                    node[k] = draw(data_tree)
        elif isinstance(node, list):
            if op == "insert" or not node:
                node.insert(draw(st.integers(0, len(node))), draw(data_tree))
            else:
                i = draw(st.integers(0, len(node) - 1))
                if op == "delete":
                    node.pop(i)
                else:
                    node[i] = draw(data_tree)
    return doc


@SETTINGS
@given(mutated_study())
def test_mutations_of_a_valid_study(doc):
    _check(yaml.safe_dump(doc, allow_unicode=True))


@SETTINGS
@given(st.text(max_size=200))
def test_arbitrary_text(text):
    try:
        load_study_text(text, "gen.yaml")
    except StudyError as exc:
        assert "\n" not in str(exc)


@settings(max_examples=150, deadline=None)
@given(st.binary(max_size=200))
def test_arbitrary_bytes(raw):
    _check_bytes(raw)


@settings(max_examples=150, deadline=None)
@given(
    st.lists(st.sampled_from(FULL_STUDY.splitlines()), max_size=25),
    st.sampled_from(["", "  ", "- ", "? ", "&a ", "*a ", "!!str ", "{", "["]),
)
def test_shuffled_and_broken_lines(lines, prefix):
    text = "\n".join(prefix + ln if i % 3 == 0 else ln for i, ln in enumerate(lines))
    try:
        load_study_text(text, "gen.yaml")
    except StudyError as exc:
        assert "\n" not in str(exc)


def test_recursive_and_exotic_yaml():
    for text in [
        "a: &x [*x]\n",
        "name: &n t\nlambdas: [1]\ndescription: *n\n",
        "!!set {a, b}",
        "!!binary 'zz'",
        "name: !!python/object:os.system x\n",
        "[" * 3000,
        "name: t\nlambdas: !!int x\n",
        "? [1, 2]\n: 3\n",
        "name: t\nlambdas: [1]\n<<: {top: {alpha: 0.3}}\n",
    ]:
        try:
            load_study_text(text, "gen.yaml")
        except StudyError as exc:
            assert "\n" not in str(exc)
