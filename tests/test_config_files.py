"""Config files: a section model read from TOML with one-line errors and written back as commented TOML."""

from __future__ import annotations

from dataclasses import dataclass

import pytest
import tomllib
from pydantic import Field

from armtune.config_files import BUDGETS, at_budget, merge, one_budget, read_toml, to_toml, validate
from armtune.errors import ConfigError
from armtune.sections import PositiveInt, Section


@dataclass(frozen=True)
class Bundle:
    delay: int = 1
    tau: float = 0.002


class Inner(Section):
    """The inner table.

    More prose that stays out of the file."""

    count: PositiveInt = Field(3, description="how many")
    name: str | None = Field(None, description="optional name")
    joints: dict[str, float] = Field(default_factory=dict, description="per joint [rad]")
    bundle: Bundle = Field(default_factory=Bundle, description="an options bundle")


class Output(Section):
    """What is written."""

    svg: bool = True


class File(Section):
    label: str = Field("x", description="a label")
    output: Output
    inner: Inner

    def check(self) -> None:
        if self.label == "forbidden":
            raise ConfigError("label = 'forbidden': not allowed with these counts")


class Early(Section):
    later: Later


class Later(Section):
    size: int = 4


def test_a_field_typed_as_a_section_takes_its_defaults():
    assert File().inner == Inner() and File().output == Output()
    assert not File.model_fields["inner"].is_required()
    assert File(inner={"count": 5}).inner.count == 5
    assert Early().later == Later(size=4) and Early(later={"size": 1}).later.size == 1


def test_to_toml_writes_comments_sections_last_and_reads_back():
    cfg = File(inner={"joints": {"j1": 0.5}, "bundle": Bundle(2, 0.004)}, label="y")
    text = to_toml(cfg, ["title line", "", "second"], last=("output",))
    assert text == (
        "# title line\n#\n# second\n\n"
        'label = "y"  # a label\n\n'
        "# The inner table.\n[inner]\n"
        "count = 3  # how many\n"
        "# name =  # optional name\n"
        'joints = {"j1" = 0.5}  # per joint [rad]\n\n'
        "[inner.bundle]  # an options bundle\ndelay = 2\ntau = 0.004\n\n"
        "# What is written.\n[output]\nsvg = true\n"
    )
    data = tomllib.loads(text)
    data["inner"]["bundle"] = Bundle(**data["inner"]["bundle"])
    assert validate(File, data, "t.toml", None) == cfg


def test_validate_names_the_file_field_value_and_rule_in_one_line():
    with pytest.raises(ConfigError) as err:
        validate(File, {"inner": {"count": 0, "name": 3}}, "my.toml", None)
    assert str(err.value) == "config my.toml: inner.count = 0: must be an integer >= 1 (and 1 more problem)"
    unknown = r"^config my\.toml: inner\.size = 2: unknown field; allowed: count, name, joints, bundle$"
    with pytest.raises(ConfigError, match=unknown):
        validate(File, {"inner": {"size": 2}}, "my.toml", None)
    with pytest.raises(ConfigError, match=r"^config my\.toml: label = 'forbidden': not allowed"):
        validate(File, {"label": "forbidden"}, "my.toml", None)
    moved = r"^config old\.toml: motion\.dt = 0\.01: moved to \[simulation\] dt$"
    with pytest.raises(ConfigError, match=moved):
        validate(File, {"motion": {"dt": 0.01}}, "old.toml", None)


def test_read_toml_errors_are_one_line(tmp_path):
    with pytest.raises(ConfigError, match=r"^config a\.toml: no such file$"):
        read_toml(tmp_path / "a.toml", "a.toml")
    with pytest.raises(ConfigError, match=r"^config d: is a folder, not a TOML file$"):
        read_toml(tmp_path, "d")
    bad = tmp_path / "bad.toml"
    bad.write_text("[inner\ncount = 2\n")
    with pytest.raises(ConfigError, match=r"^config bad\.toml: not valid TOML: .*line 1"):
        read_toml(bad, "bad.toml")
    good = tmp_path / "good.toml"
    good.write_text('label = "z"\n[inner]\ncount = 4\n')
    assert read_toml(good, "good.toml") == {"label": "z", "inner": {"count": 4}}


def test_merge_overrides_key_by_key_and_replaces_a_table_of_another_kind():
    base = {"a": 1, "t": {"x": 1, "y": 2}, "m": {"kind": "circle", "r": 0.1}}
    over = {"t": {"y": 3}, "m": {"kind": "sinusoid", "f": 0.5}, "b": 2}
    assert merge(base, over) == {"a": 1, "t": {"x": 1, "y": 3}, "m": {"kind": "sinusoid", "f": 0.5}, "b": 2}
    assert merge(base, {"m": {"r": 0.2}})["m"] == {"kind": "circle", "r": 0.2}
    assert base["t"] == {"x": 1, "y": 2}


def test_a_shipped_file_at_each_budget():
    data = {"a": 1, "t": {"x": 1, "y": 2}, "quick": {"t": {"x": 5}}, "standard": {"a": 3}}
    assert at_budget(data, "full") == {"a": 1, "t": {"x": 1, "y": 2}, "budget": "full"}
    assert at_budget(data, "quick") == {"a": 1, "t": {"x": 5, "y": 2}, "budget": "quick"}
    assert at_budget(data, "standard") == {"a": 3, "t": {"x": 1, "y": 2}, "budget": "standard"}
    no_standard = {k: v for k, v in data.items() if k != "standard"}
    assert at_budget(no_standard, "standard") == {"a": 1, "t": {"x": 5, "y": 2}, "budget": "standard"}
    assert "quick" in data and "budget" not in data and BUDGETS == ("quick", "standard", "full")
    with pytest.raises(ConfigError, match=r"^budget must be one of quick, standard, full, got 'huge'$"):
        at_budget(data, "huge")


def test_a_users_file_holds_one_budget():
    one_budget({"a": 1, "quick": 3}, "mine.toml")
    refused = r"^config mine\.toml: standard = a table: the \[standard\] overrides belong to the shipped"
    with pytest.raises(ConfigError, match=refused):
        one_budget({"standard": {"a": 2}}, "mine.toml")
