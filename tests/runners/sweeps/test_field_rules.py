"""Every ruled episode field is checked alike wherever it is given: the grid
(`normalize_value`), the `raqmdp run` flag (argparse and `run_config`), the dataclass
behind it (`__post_init__`) and, for the sensor, the scenario file's [sensor] table.

The values are generated from the declarations: each bound, the nearest floats on both
sides of it, the integers beyond it, inf, -inf, nan, every allowed choice and one that is
not. All places must agree with each other and with the rule (`Rule.allows`).
"""

from __future__ import annotations

import math

import pytest

from raqmdp.cosim.episode_config import EpisodeConfig
from raqmdp.cosim.merger_intention import IntentionConfig
from raqmdp.cosim.scenario import ScenarioError, validate_sensor
from raqmdp.params import CostWeights, PlannerConfig
from raqmdp.perception.sensor_params import TABLE_FIELDS, SensorParams
from raqmdp.rules import Rule
from runners import cli
from runners.run_command import UsageError, run_config
from runners.sweeps import grid_file
from runners.sweeps.fields import DECLARATIONS, Field
from runners.sweeps.grid_file import GridError, normalize_value
from runners.sweeps.inputs import InputError

RULED = [f for f in DECLARATIONS if f.rule is not None]
OWNERS = {
    "PlannerConfig": lambda attr, v: PlannerConfig(**{attr: v}),
    "CostWeights": lambda attr, v: CostWeights(**{attr: v}),
    "SensorParams": lambda attr, v: SensorParams(**{"range_m": 60.0, attr: v}),
    "EpisodeConfig": lambda attr, v: EpisodeConfig(None, **{attr: v}),  # type: ignore[arg-type]
    "IntentionConfig": lambda attr, v: IntentionConfig(**{attr: v}),
}
PARSER = cli.build_parser()


def probes(rule: Rule) -> list:
    """Values at and beyond each bound of a rule, and its choices and one more."""
    if rule.kind == "choice":
        return [*rule.choices, "no-such-value"]
    values: list = []
    for bound in (rule.low, rule.high):
        if bound is None:
            continue
        if rule.kind == "int":
            values += [int(bound) - 1, int(bound), int(bound) + 1]
        else:
            values += [
                float(bound),
                math.nextafter(float(bound), -math.inf),
                math.nextafter(float(bound), math.inf),
            ]
    if rule.kind == "float":
        values += [0.0, 1.0, -1.0, math.inf, -math.inf, math.nan]
    else:
        values += [0, 1, -1]
    return values


def accepted(call) -> bool:
    try:
        call()
    except (ValueError, GridError, InputError, UsageError):
        return False
    return True


def by_flag(field: Field, value) -> bool:
    text = repr(value) if isinstance(value, float) else str(value)
    argv = ["run", "stationary-object", field.flag, text]
    return accepted(
        lambda: run_config(PARSER.parse_args(cli.values_joined(argv, cli._number_flags())))
    )


def verdicts(field: Field, value) -> dict[str, bool]:
    """Accepted (True) or refused by each place that checks the field."""
    out = {
        "rule": field.rule.allows(value),  # type: ignore[union-attr]
        "grid": accepted(lambda: normalize_value(field.name, value)),
        "flag": by_flag(field, value),
    }
    owner, _, attr = field.target.partition(".")
    if owner in OWNERS:
        out["dataclass"] = accepted(lambda: OWNERS[owner](attr, value))
    if owner == "SensorParams" and attr in TABLE_FIELDS:
        out["scenario"] = accepted(lambda: validate_sensor("s.toml", {"range_m": 60, attr: value}))
    return out


def disagreements(fields=RULED) -> list[str]:
    found = []
    for field in fields:
        for value in probes(field.rule):  # type: ignore[arg-type]
            seen = verdicts(field, value)
            if len(set(seen.values())) != 1:
                found.append(f"{field.name} = {value!r}: {seen}")
    return found


def test_every_field_is_accepted_or_refused_alike_by_flag_grid_and_dataclass():
    assert disagreements() == []


@pytest.mark.parametrize("field", RULED, ids=lambda f: f.name)
def test_each_ruled_field_has_a_dataclass_or_is_declared_in_fields_py(field):
    owner = field.target.partition(".")[0]
    own = {"ego_start_offset_m", "traffic_density", "cost_profile"}  # no dataclass behind
    assert owner in OWNERS or field.name in own, field.target
    values = probes(field.rule)
    assert any(map(field.rule.allows, values)) and not all(map(field.rule.allows, values))


def test_a_disagreement_is_found(monkeypatch):
    """The check can fail: a grid whose alpha bound drifted from PlannerConfig's."""
    alpha = next(f for f in RULED if f.name == "alpha")
    monkeypatch.setitem(grid_file.FIELD_RULES, "alpha", Rule("float", 0, 2e6))
    found = disagreements([alpha])
    assert found and all("'grid': True" in line for line in found), found


def test_sensor_range_inf_is_an_unlimited_range_everywhere():
    field = next(f for f in RULED if f.name == "sensor_range_m")
    assert verdicts(field, math.inf) == dict.fromkeys(
        ("rule", "grid", "flag", "dataclass", "scenario"), True
    )
    assert validate_sensor("s.toml", {"range_m": "inf"})["range_m"] == math.inf
    for beyond in (1e4 + 1, -math.inf, 0.0):
        assert not any(verdicts(field, beyond).values()), beyond
    with pytest.raises(ScenarioError, match=r"sensor\.range_m.*\(0, 10000\], or inf"):
        validate_sensor("s.toml", {"range_m": 2e4})
