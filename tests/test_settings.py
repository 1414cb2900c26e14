"""Every setting is defined once (psl_repro/config.py, psl_repro/trials/runner.py; docs/settings.md):
the command line, the sweep grid, --resume and the docs come from that definition."""

from __future__ import annotations

import ast
import json
import re
from pathlib import Path

import pytest

from psl_repro.cli import build_parser, main
from psl_repro.config import SETTINGS, RunConfig, find, settings_differences, settings_markdown
from psl_repro.errors import UsageError
from psl_repro.sweep.grid import GRID_KEYS, parse_grid

ROOT = Path(__file__).resolve().parents[1]
ALL = [s for group in SETTINGS.values() for s in group]
DEFINING = {"psl_repro/config.py", "psl_repro/trials/runner.py", "psl_repro/settings.py", "psl_repro/learner.py",
            "psl_repro/psl/params.py"}


def _python_files():
    for top in ("psl_repro", "analysis", "paper_figures"):
        yield from sorted((ROOT / top).rglob("*.py"))


def test_docs_settings_table_is_generated_from_the_definitions():
    assert (ROOT / "docs" / "settings.md").read_text(encoding="utf-8") == settings_markdown(), \
        "docs/settings.md is stale: python -m psl_repro.config > docs/settings.md"


#: flags spelled like a setting's that are not that setting: (file, flag)
NOT_A_SETTING = {("psl_repro/cli.py", "--profile")}  # bench --profile: refused, renamed --cprofile


def test_no_setting_option_is_defined_by_hand():
    """A setting's option comes from its definition (settings.add_option), never add_argument("--flag")."""
    flags = {s.cli for s in ALL if s.cli}
    bad = []
    allowed = {f: 0 for f in NOT_A_SETTING}
    for f in _python_files():
        for node in ast.walk(ast.parse(f.read_text(encoding="utf-8"))):
            if (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "add_argument"
                    and node.args and isinstance(node.args[0], ast.Constant) and node.args[0].value in flags):
                key = (str(f.relative_to(ROOT)), node.args[0].value)
                if key in allowed and allowed[key] == 0:
                    allowed[key] += 1
                    continue
                bad.append(f"{f.relative_to(ROOT)}:{node.lineno} {node.args[0].value}")
    assert not bad, bad


def test_no_choice_list_is_written_twice():
    """A tuple literal equal to a setting's choices lives only where the setting is defined."""
    choices = {s.choices: s.name for s in ALL if s.choices}
    bad = []
    for f in _python_files():
        rel = str(f.relative_to(ROOT))
        if rel in DEFINING:
            continue
        for node in ast.walk(ast.parse(f.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Tuple) and all(isinstance(e, ast.Constant) for e in node.elts):
                t = tuple(e.value for e in node.elts)
                if t in choices:
                    bad.append(f"{rel}:{node.lineno} {choices[t]} {t}")
    assert not bad, bad


def test_documented_choices_agree_with_the_definitions():
    """`--flag a|b` in the README and docs, and the grid table of docs/sweeps.md, list the defined choices."""
    texts = {p.name: p.read_text(encoding="utf-8") for p in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]}
    seen = 0
    for s in ALL:
        if not s.choices:
            continue
        for name, text in texts.items():
            if s.cli:
                for m in re.finditer(re.escape(s.cli) + r" ((?:[a-z_]+\\?\|)+[a-z_]+)", text):
                    seen += 1
                    assert tuple(m.group(1).replace("\\", "").split("|")) == s.choices, (name, m.group(0))
            for m in re.finditer(r"^\| `" + s.name + r"` \| ((?:`[a-z_]+`(?:, )?)+) \|", text, re.M):
                seen += 1
                assert tuple(re.findall(r"`([a-z_]+)`", m.group(1))) == s.choices, (name, m.group(0))
    assert seen >= 4  # the check looked at something


def test_grid_and_command_line_share_bounds():
    for key, bad in [("repetitions", 10_001), ("repetitions", 1e9), ("epochs", 10_001), ("seed", -1),
                     ("alpha_hat", 1.5), ("lam_other", -0.1)]:
        with pytest.raises(UsageError, match=f"grid {key}: must be"):
            parse_grid({"profile": "quick", "grid": {key: [bad]}})
    with pytest.raises(UsageError, match="max_steps"):
        parse_grid({"profile": "quick", "max_steps": 100_001, "grid": {"seed": [0]}})
    with pytest.raises(UsageError, match="--repetitions: must be <= 10000"):
        build_parser().parse_args(["run-all", "--repetitions", "10001"])
    assert parse_grid({"profile": "quick", "grid": {"repetitions": [10_000]}}).values["repetitions"] == [10_000]
    assert set(GRID_KEYS) == {s.name for s in ALL if s.grid == "list"}


def test_workers_bound_is_one_for_every_command(capsys):
    assert find("workers").hi == 1024
    for cmd in (["run-all", "--workers", "1025"], ["sweep", "--grid", "g.toml", "--out", "o", "--workers", "1025"]):
        assert main(cmd) == 2
        assert "--workers: must be <= 1024, got 1025" in capsys.readouterr().err
    assert "`--workers` <= 1024" in (ROOT / "docs" / "failure.md").read_text()


def test_resume_names_the_setting_and_ignores_how_the_map_was_named():
    a = RunConfig(profile="quick", map_path="maps/flat.toml").to_json("m1")
    b = RunConfig(profile="quick", map_path="/abs/maps/flat.toml", strict_verify=True).to_json("m1")
    assert settings_differences(a, b) == []
    c = json.loads(a)
    c["settings"]["max_steps"] = 400
    assert settings_differences(a, json.dumps(c)) == ["max_steps"]
    assert settings_differences(a, RunConfig(profile="quick", seed=3).to_json("m2")) == ["map_id", "seed"]


def test_resume_reads_a_setting_missing_from_an_old_log_as_its_legacy_value():
    new = RunConfig(profile="quick").to_json("m1")
    old = json.loads(new)
    for name in ("laser_dropout", "lambda_mode"):  # added later; their defaults are what old logs ran
        del old["settings"][name]
    del old["demos_per_behavior"]
    assert settings_differences(json.dumps(old), new) == []
    del old["settings"]["overt_history"]  # an old log ran the events history, today's default is sensors
    assert settings_differences(json.dumps(old), new) == ["overt_history"]


def test_trial_settings_check_every_field():
    from psl_repro.trials.runner import TrialSettings

    for bad in [{"max_steps": 0}, {"max_steps": 100_001}, {"rest_steps": 0}, {"sigma": 0.0}, {"lam_other": -1.0},
                {"fallback": "wander"}]:
        with pytest.raises(ValueError, match=next(iter(bad))):
            TrialSettings(**bad)
