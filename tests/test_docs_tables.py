"""The keyword, reward and observation tables of docs/environments.md are the core's: a change on
either side without the other fails here."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import propfail
from propfail import OBS, OBS_DIM, OBS_LAYOUT, EnvConfig

ENVIRONMENTS_MD = Path(__file__).resolve().parents[1] / "docs" / "environments.md"


def _table(first_header: str) -> list[list[str]]:
    """The rows (cells stripped) of the Markdown table whose header starts with `first_header`."""
    lines = ENVIRONMENTS_MD.read_text().splitlines()
    start = next((i for i, l in enumerate(lines) if l.replace(" ", "").startswith(f"|{first_header}|")), None)
    if start is None:
        pytest.fail(f"docs/environments.md has no table headed '| {first_header} |'")
    rows = []
    for line in lines[start + 2:]:
        if not line.startswith("|"):
            break
        rows.append([c.strip() for c in line.strip().strip("|").split("|")])
    return rows


def _code(cell: str) -> str:
    assert cell.startswith("`") and cell.endswith("`"), f"expected a `code` cell, got {cell!r}"
    return cell[1:-1]


@pytest.mark.parametrize("header, rows", [("name|default", EnvConfig.parameters), ("weight|default", EnvConfig.reward_parameters)])
def test_keyword_tables_match_the_core(header, rows):
    doc, core = _table(header), rows()
    assert [_code(r[0]) for r in doc] == [c[0] for c in core], "names or order differ"
    for r, (name, default, unit, meaning) in zip(doc, core):
        assert ast.literal_eval(_code(r[1])) == default, f"{name}: documented default {r[1]} != core {default!r}"
        assert (r[2], r[3]) == (unit, meaning), f"{name}: documented unit/meaning differ from the core"


def test_every_documented_default_is_what_an_env_gets():
    # The defaults the table shows are what EnvConfig() resolves to, keyword by keyword.
    cfg = EnvConfig().kwargs()
    for name, default, _, _ in EnvConfig.parameters():
        if name == "vehicle":
            assert cfg[name] == propfail.Vehicle.preset(default)
        elif name == "reward":
            assert cfg[name] == dict(propfail.envs.DEFAULT_REWARD)
        else:
            assert cfg[name] == default, name


def test_observation_table_and_obs_mapping_match_the_core():
    doc = _table("name|index")
    assert [(_code(r[0]), r[1], r[2], r[3]) for r in doc] == [(n, f"{a}:{b}", u, m) for n, a, b, u, m in OBS_LAYOUT]
    covered = sorted(i for s in OBS.values() for i in range(OBS_DIM)[s])
    assert covered == list(range(OBS_DIM))
    with pytest.raises(TypeError):
        OBS["pos"] = slice(0, 1)  # type: ignore[index]


def test_config_round_trips_through_its_keywords():
    import copy
    import pickle

    cfg = EnvConfig(lost=(2, 3, 4), f_max=7.6, start_yaw_rate=(1.0, 2.0), reward={"pos": 0.004})
    assert EnvConfig(**cfg.kwargs()) == cfg
    assert pickle.loads(pickle.dumps(cfg)) == cfg and copy.deepcopy(cfg) == cfg
    assert cfg.vehicle.f_max == 7.6 and cfg.lost == (2, 3, 4) and cfg.reward["pos"] == 0.004
    assert "f_max=7.6" in repr(cfg)
