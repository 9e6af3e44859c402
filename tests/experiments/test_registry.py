"""Experiment configs: the registry, the shipped TOML files, validation messages and the TOML round trip."""

from __future__ import annotations

import sys

import pytest

from armtune.errors import ConfigError
from armtune.experiments.ilc import ILCConfig
from armtune.experiments.registry import (
    EXPERIMENTS,
    describe,
    experiment_ids,
    get_experiment,
    load_config,
    parse_config,
    resolve,
    shipped_config,
    to_toml,
)
from armtune.experiments.table1 import EXPERIMENT_ID as T1_ID
from armtune.experiments.table1 import Table1Config
from armtune.experiments.table4 import EXPERIMENT_ID as T4_ID
from armtune.experiments.table4 import Table4Config

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


def test_registry_ids_match_the_experiment_modules():
    assert experiment_ids() == (
        T1_ID,
        T4_ID,
        "table4-v2",
        "table4-v3",
        "ilc-v1",
        "montecarlo-v1",
        "montecarlo-v2",
        "tuners-v1",
        "tuners-v2",
        "ablation-v1",
    )
    assert get_experiment("table4") is get_experiment("table4-v1") is EXPERIMENTS["table4"]
    with pytest.raises(ConfigError, match=r"table4 is at table4-v1"):
        get_experiment("table4-v7")


@pytest.mark.parametrize("name", list(EXPERIMENTS))
@pytest.mark.parametrize("budget", ["quick", "standard", "full"])
def test_shipped_configs_round_trip_through_toml(name, budget, tmp_path):
    cfg = shipped_config(name, budget)
    assert cfg.budget == budget
    text = to_toml(cfg)
    tomllib.loads(text)
    path = tmp_path / "c.toml"
    path.write_text(text)
    again = load_config(path)
    assert again == cfg


def test_a_file_without_a_standard_table_runs_its_quick_budget_at_standard():
    for name in ("table1", "table4", "ilc", "tuners"):
        quick, standard = shipped_config(name, "quick"), shipped_config(name, "standard")
        assert standard.budget == "standard"
        assert standard.model_copy(update={"budget": "quick"}) == quick
    with pytest.raises(ConfigError, match=r"budget must be one of quick, standard, full, got 'huge'"):
        shipped_config("table4", "huge")


def _has_its_own_standard(key):
    quick, standard = shipped_config(key, "quick"), shipped_config(key, "standard")
    return standard.model_copy(update={"budget": "quick"}) != quick


def test_a_bare_name_at_the_standard_budget_runs_its_newest_version_with_a_standard_budget():
    for name in {e.name for e in EXPERIMENTS.values()}:
        versions = [e for e in EXPERIMENTS.values() if e.name == name]
        own = [e for e in versions if _has_its_own_standard(e.slug)]
        expected = max(own, key=lambda e: e.version) if own else get_experiment(name)
        assert resolve(name, "standard") == expected, name
        assert resolve(name, "quick") == resolve(name, "full") == get_experiment(name)
    assert resolve("tuners", "standard").id == "tuners-v2"
    assert resolve("montecarlo", "standard").id == "montecarlo-v2"
    for key, exp in EXPERIMENTS.items():
        for budget in ("quick", "standard", "full"):
            assert resolve(exp.id, budget) is exp
            if key != exp.name:
                assert resolve(key, budget) is exp
    assert resolve("tuners-v1", "standard").id == "tuners-v1"
    assert resolve("table1-v2", "standard").version == 2


def test_describe_says_which_experiment_and_budget_runs():
    assert describe("tuners", "standard") == (
        "tuners-v2 at the standard budget ('tuners' at the standard budget: its newest version with one)"
    )
    assert describe("tuners", "quick") == "tuners-v1 at the quick budget"
    assert (
        describe("tuners-v1", "standard") == "tuners-v1 at the quick budget (no standard budget of its own)"
    )
    assert describe("ablation", "standard") == "ablation-v1 at the standard budget"
    with pytest.raises(ConfigError, match=r"budget must be one of quick, standard, full, got 'huge'"):
        resolve("tuners", "huge")
    with pytest.raises(ConfigError, match=r"unknown experiment 'tuners-v9'"):
        describe("tuners-v9", "standard")


def test_full_budgets_are_the_model_defaults_and_quick_is_smaller():
    assert shipped_config("table4", "full").identity() == Table4Config().identity()
    assert shipped_config("ilc", "full").identity() == ILCConfig().identity()
    assert shipped_config("table1", "full").to_config() == Table1Config()
    quick = shipped_config("table1", "quick").to_config()
    assert quick.runs * quick.evals < Table1Config().runs * Table1Config().evals
    q4 = shipped_config("table4", "quick")
    assert (q4.optimizer.population, q4.optimizer.iterations) == (30, 10)
    assert q4.robustness.seeds < Table4Config().robustness.seeds


def test_partial_file_takes_the_paper_defaults():
    cfg = parse_config({"experiment": "table4", "optimizer": {"population": 12}}, "x.toml")
    assert cfg.experiment == T4_ID
    assert cfg == Table4Config().override({"optimizer": {"population": 12}})


def test_identity_ignores_output_and_budget_label():
    a = parse_config({"experiment": "table4", "output": {"svg": False}, "budget": "mine"}, "a")
    b = parse_config({"experiment": "table4"}, "b")
    assert a.identity() == b.identity()
    c = parse_config({"experiment": "table4", "optimizer": {"seed": 2}}, "c")
    assert c.identity() != b.identity()


def test_paths_resolve_against_the_config_folder(tmp_path):
    urdf = tmp_path / "arms" / "mine.urdf"
    urdf.parent.mkdir()
    urdf.write_text("<robot name='x'/>")
    rules = tmp_path / "my_rules.toml"
    rules.write_text("")
    path = tmp_path / "exp.toml"
    path.write_text(
        'experiment = "table4"\n[robot]\nname = "arms/mine.urdf"\n[fuzzy]\nrules = "my_rules.toml"\n'
    )
    cfg = load_config(path)
    assert isinstance(cfg, Table4Config)
    assert cfg.robot.name == str(urdf.resolve())
    assert cfg.fuzzy.rules == str(rules.resolve())


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"optimizer": {"population": 0}}, "optimizer.population = 0: must be an integer >= 4"),
        ({"optimizer": {"population": 30.0}}, "optimizer.population = 30.0: must be an integer"),
        ({"optimizer": {"kd_bounds": [0.0]}}, "optimizer.kd_bounds = [0.0]: must be [lower, upper]"),
        ({"optimizer": {"cost": "IAE2"}}, "optimizer.cost = \"IAE2\": must be one of 'IAE'"),
        ({"optimizer": {"name": "sgd"}}, 'optimizer.name = "sgd": must be one of'),
        (
            {"disturbance": {"preset": "storm"}},
            "disturbance.preset = \"storm\": must be one of 'none', 'paper'",
        ),
        ({"simulation": {"integrator": "euler"}}, 'simulation.integrator = "euler": must be one of'),
        ({"robustness": {"mass_spread": 1.0}}, "robustness.mass_spread = 1.0: must be a number < 1"),
        ({"fuzzy": {"alpha": 0.0}}, "fuzzy.alpha = 0.0: must be a number > 0"),
        ({"fuzzy": {"rules": "steep"}}, "fuzzy.rules = \"steep\": must be one of 'critical', 'overdamped'"),
        ({"motion": {"n_via": 2}}, "motion.n_via = 2: must be an integer >= 3"),
        ({"output": {"svg": "yes"}}, 'output.svg = "yes": must be true or false'),
        (
            {"robot": "xarm6"},
            'robot = "xarm6": must be a table ([robot] with keys name, armature, base_link, tip_link, '
            "locked, lenient_inertia, ready)",
        ),
        ({"robot": {"name": "ur5"}}, 'robot.name = "ur5": not a registered robot (xarm6)'),
        ({"plant": {"viscous": -1}}, "plant.viscous = -1: must be a number >= 0"),
        ({"optimizer": {"seed": 1, "sed": 2}}, "optimizer.sed = 2: unknown field; allowed: name, population"),
    ],
)
def test_messages_name_field_value_and_what_is_allowed(data, message):
    with pytest.raises(ConfigError) as info:
        parse_config({"experiment": "table4", **data}, "my.toml")
    text = str(info.value)
    assert text.startswith("config my.toml: ")
    assert message in text
    assert "\n" not in text


def test_table1_and_ilc_messages():
    with pytest.raises(ConfigError, match=r"benchmark\.algorithms = \[\"idbo\", \"adam\"\]: unknown 'adam'"):
        parse_config({"experiment": "table1", "benchmark": {"algorithms": ["idbo", "adam"]}}, "t1")
    with pytest.raises(ConfigError, match=r"benchmark\.handling = .*: has duplicates"):
        parse_config({"experiment": "table1", "benchmark": {"handling": ["deb", "deb"]}}, "t1")
    with pytest.raises(ConfigError, match=r"learning\.trials = 1: must be an integer >= 2"):
        parse_config({"experiment": "ilc", "learning": {"trials": 1}}, "ilc")
    with pytest.raises(ConfigError, match=r"learning\.initial = \"warm\": must be 'zero' or 'nominal'"):
        parse_config({"experiment": "ilc", "learning": {"initial": "warm"}}, "ilc")


def test_several_problems_are_counted_in_one_line():
    with pytest.raises(ConfigError, match=r"\(and 2 more problems\)$"):
        parse_config(
            {"experiment": "table4", "optimizer": {"population": 0, "iterations": 0, "seed": -1}}, "x"
        )


def test_experiment_key_is_required_and_checked(tmp_path):
    with pytest.raises(ConfigError, match=r"experiment: missing"):
        parse_config({}, "x")
    with pytest.raises(
        ConfigError, match=r"experiment = \"table9\": unknown experiment; registered: table1-v3"
    ):
        parse_config({"experiment": "table9"}, "x")
    with pytest.raises(ConfigError, match=r"experiment = 4: must be a string"):
        parse_config({"experiment": 4}, "x")


def test_shipped_quick_overrides_are_refused_in_a_user_file(tmp_path):
    path = tmp_path / "q.toml"
    path.write_text('experiment = "table4"\n[quick.robustness]\nseeds = 1\n')
    with pytest.raises(ConfigError, match=r"\[quick\] overrides belong to the shipped files"):
        load_config(path)


def test_file_errors(tmp_path):
    with pytest.raises(ConfigError, match=r"config .*nope\.toml: no such file"):
        load_config(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text('experiment = "table4"\n[optimizer\npopulation = 4\n')
    with pytest.raises(ConfigError, match=r"not valid TOML: .*line 2"):
        load_config(bad)
    with pytest.raises(ConfigError, match=r"is a folder"):
        load_config(tmp_path)


def test_an_earlier_table1_version_is_still_accepted(tmp_path):

    v2 = get_experiment("table1-v2")
    assert (v2.id, v2.version, v2.slug, v2.schema) == (
        "table1-v2",
        2,
        "table1",
        get_experiment("table1").schema,
    )
    assert get_experiment("table1").id == "table1-v3" and "table1-v2" not in experiment_ids()
    cfg = parse_config({"experiment": "table1-v2", "benchmark": {"runs": 2}}, "x")
    assert cfg.experiment == "table1-v2" and cfg.to_config().params_for("cmaes") == {"step_size": "cmaes"}
    assert parse_config({"experiment": "table1"}, "x").to_config().params_for("cmaes") == {}
    path = tmp_path / "v2.toml"
    path.write_text(to_toml(cfg))
    assert load_config(path) == cfg and path.read_text().startswith("# table1-v2: ")
    with pytest.raises(ConfigError, match=r"table1 is at table1-v3; table1-v2 is still accepted"):
        get_experiment("table1-v1")


@pytest.mark.parametrize("key", list(EXPERIMENTS))
def test_each_schema_declares_its_id_once(key):
    from pydantic import ValidationError

    exp = EXPERIMENTS[key]
    assert exp.schema().experiment == exp.id == exp.schema.EXPERIMENT
    assert (exp.title, exp.outputs) == (exp.schema.TITLE, exp.schema.OUTPUTS)
    with pytest.raises(ValidationError, match=f"must be '{exp.id}' for this schema"):
        exp.schema(experiment="other-v9")


def test_an_earlier_version_is_accepted_by_its_schema_only():
    from armtune.experiments.schema import Table1ConfigFile

    assert Table1ConfigFile(experiment="table1-v2").experiment == "table1-v2"
    assert get_experiment("table1-v2").version == 2


def test_an_override_of_another_motion_kind_replaces_the_table():
    from armtune.config_files import merge

    base = {"motion": {"kind": "circle", "radius": 0.1}, "optimizer": {"population": 30, "seed": 1}}
    over = {"motion": {"kind": "sinusoid", "amplitude": 0.2}, "optimizer": {"population": 6}}
    assert merge(base, over) == {
        "motion": {"kind": "sinusoid", "amplitude": 0.2},
        "optimizer": {"population": 6, "seed": 1},
    }


def test_a_registry_of_its_own_keys_later_versions_by_id_and_reads_its_own_folder(tmp_path):
    from armtune.campaign.registry import Registry
    from armtune.experiments.table4_v2 import Table4V2Config

    (tmp_path / "table4-v1.toml").write_text('experiment = "table4-v1"\n[quick.optimizer]\niterations = 3\n')
    reg = Registry(tmp_path, runners="armtune.results.runner", summaries="armtune.results.summary")
    assert reg.register(Table4V2Config).slug == "table4"
    assert reg.register(Table4Config).slug == "table4-v1"
    assert reg.names() == ("table4", "table4-v1") and reg.ids() == ("table4-v2", "table4-v1")
    assert reg.get("table4") is reg.experiments["table4"] and reg.get("table4-v1").version == 1
    with pytest.raises(ConfigError, match=r"unknown experiment 'ilc'; registered: table4-v2, table4-v1"):
        reg.get("ilc")
    quick = reg.shipped("table4-v1", "quick")
    assert (quick.budget, quick.optimizer.iterations) == ("quick", 3)
    assert reg.shipped("table4-v1", "full").identity() == Table4Config().identity()
    assert (
        reg.describe("table4-v1", "standard")
        == "table4-v1 at the quick budget (no standard budget of its own)"
    )
