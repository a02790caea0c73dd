"""The README's case-file schema is the schema the parser checks (they cannot drift)."""

from __future__ import annotations

from aerosid.cases import schema as S
from aerosid.cases.methods.equation_error import _REGRESSION_KEYS
from conftest import ROOT


def _readme_block() -> str:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    start, end = "<!-- case-schema:start -->\n", "<!-- case-schema:end -->"
    assert start in text and end in text
    return text.split(start, 1)[1].split(end, 1)[0]


def test_readme_schema_is_generated_from_the_schema():
    assert _readme_block() == S.schema_markdown()


def test_schema_lists_exactly_the_keys_the_parser_accepts():
    keys = {t: list(k) for t, k in S.SCHEMA.items()}
    tables = [t.removesuffix("[]") for t in keys if t not in ("top level", "data.files[]",
                                                             "regression")]
    assert sorted(S._TOP) == sorted([*keys["top level"], *tables])
    assert keys["data"] == ["files", *S._DATA_DEFAULTS]
    assert keys["validation"] == list(S._VALIDATION_KEYS)
    assert keys["data.files[]"] == list(S._FILE_KEYS)
    assert keys["model"] == list(S._MODEL_KEYS)
    assert keys["parameters"] == ["<name>", *(f"<name>.{k}" for k in S._PARAMETER_KEYS)]
    assert keys["initial_state"] == list(S._X0_KEYS)
    assert keys["biases"] == list(S._BIAS_KEYS)
    assert keys["stage[]"] == list(S._STAGE_KEYS)
    assert sorted(keys["regression"]) == sorted(set().union(*_REGRESSION_KEYS.values()))
